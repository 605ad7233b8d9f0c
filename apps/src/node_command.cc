// `corral node`: one robot on a DDS network. Its camera (a recorded dataset
// played at its own timestamps, a camera simulated from the world's truth
// that `corral world` publishes, or a live V4L2 camera) goes through its own
// eyes; its detections
// are published on corral/observations, its neighbours' are received and
// checked there, and its own estimator and controller run on both, as the
// robot would on board; its estimate, status (mode, margins, closure) and
// velocity command go out on corral/team_estimate, corral/status and
// corral/cmd_vel, and its frames on corral/camera while someone records.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <set>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "corral/estimation/goal_tracker.h"
#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/liveness.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/net/world_truth.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/eyes.h"
#include "corral/pipeline/replay.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "json_writer.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using WallClock = std::chrono::system_clock;
using Steady = std::chrono::steady_clock;

Nanoseconds WallNow() {
  return std::chrono::duration_cast<Nanoseconds>(WallClock::now().time_since_epoch());
}

double Milliseconds(Steady::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// One camera frame and, when the source knows it, the truth at its stamp.
struct NodeFrame {
  Nanoseconds stamp{0};
  cv::Mat image;
  std::optional<Pose2> self;    // the robot in the world
  std::optional<Pose2> object;  // the object in the world
};

// Where a node's frames come from.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame into *frame, calling idle() while it waits. False at the
  // end (with *error empty) or on a failure (*error says why).
  virtual bool Next(const std::function<void()>& idle, NodeFrame* frame, std::string* error) = 0;
  // The clock the frames' stamps are on, now.
  virtual Nanoseconds Now() const = 0;
};

// A robot's recording, frame k due at start + (stamp_k - stamp_0) / speed,
// as are the neighbours' frames, whose nodes share the start.
class DatasetSource : public FrameSource {
 public:
  DatasetSource(const Dataset& dataset, int id, Nanoseconds start, double speed)
      : dataset_(dataset),
        frames_(dataset.Frames(id)),
        self_("robot" + std::to_string(id)),
        t0_(frames_.empty() ? Nanoseconds(0) : frames_.front().stamp),
        start_(start),
        speed_(speed) {}

  bool Next(const std::function<void()>& idle, NodeFrame* frame, std::string* error) override {
    error->clear();
    if (next_ == frames_.size()) return false;
    const CameraFrame& f = frames_[next_++];
    const Nanoseconds due =
        start_ + Nanoseconds(static_cast<int64_t>((f.stamp - t0_).count() / speed_));
    while (!g_stop && WallNow() < due) {
      idle();
      std::this_thread::sleep_for(
          std::min<Nanoseconds>(due - WallNow(), std::chrono::milliseconds(5)));
    }
    if (g_stop) return false;
    frame->stamp = f.stamp;
    frame->image = cv::imread(f.image.string(), cv::IMREAD_COLOR);
    if (frame->image.empty()) {
      *error = f.image.string() + ": cannot be read as an image";
      return false;
    }
    frame->self = dataset_.GroundTruthAt(self_, f.stamp);
    frame->object = dataset_.GroundTruthAt("object", f.stamp);
    return true;
  }

  Nanoseconds Now() const override {
    return t0_ + Nanoseconds(static_cast<int64_t>((WallNow() - start_).count() * speed_));
  }

 private:
  const Dataset& dataset_;
  const std::vector<CameraFrame>& frames_;
  const std::string self_;
  const Nanoseconds t0_, start_;
  const double speed_;
  size_t next_ = 0;
};

// The robot's camera rendered from each new WorldTruth the world publishes
// (one per control step; the world waits for this robot's command before it
// steps, so simulated time runs as fast as the team computes). Ends when the
// world says the run is over, or after `timeout` without a new truth.
class SimSource : public FrameSource {
 public:
  SimSource(SimCamera camera, const net::Reader<corral_WorldTruth>& reader, std::vector<int> team,
            int id, std::chrono::milliseconds timeout)
      : camera_(std::move(camera)),
        reader_(reader),
        team_(std::move(team)),
        id_(id),
        timeout_(timeout) {}

  bool Next(const std::function<void()>& idle, NodeFrame* frame, std::string* error) override {
    error->clear();
    const auto waiting_since = Steady::now();
    while (!g_stop && !done_) {
      std::optional<net::TruthView> newest;
      reader_.Take([&](const corral_WorldTruth& s, const dds_sample_info_t& info) {
        if (!info.valid_data) return;
        std::string why;
        std::optional<net::TruthView> v = net::ReadTruth(s, team_, &why);
        if (!v) {
          ++refused_;
          return;
        }
        if (v->stamp > last_ && (!newest || v->stamp > newest->stamp)) newest = std::move(v);
      });
      if (newest) {
        last_ = newest->stamp;
        done_ = newest->done;
        if (done_) return false;
        if (!camera_.Render(newest->stamp, newest->object, newest->robots, &frame->image, error)) {
          return false;
        }
        frame->stamp = newest->stamp;
        frame->self = newest->robots.at(id_);
        frame->object = newest->object;
        return true;
      }
      if (Steady::now() - waiting_since > timeout_) {
        *error = "no new world truth on " +
                 std::string(net::TopicTraits<corral_WorldTruth>::kName) + " for " +
                 std::to_string(timeout_.count() / 1000) +
                 " s (is `corral world` running on this domain?)";
        return false;
      }
      idle();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }

  Nanoseconds Now() const override { return last_; }
  int refused() const { return refused_; }

 private:
  SimCamera camera_;
  const net::Reader<corral_WorldTruth>& reader_;
  const std::vector<int> team_;
  const int id_;
  const std::chrono::milliseconds timeout_;
  Nanoseconds last_{-1};
  bool done_ = false;
  int refused_ = 0;
};

// A live camera through Video4Linux2 (OpenCV's V4L2 backend), at the size
// and rate of its sensor.yaml. A frame's stamp is the wall-clock time the
// driver stamped its buffer (the neighbours' clocks must agree: NTP or PTP).
class V4l2Source : public FrameSource {
 public:
  static std::unique_ptr<V4l2Source> Open(const std::string& device, const CameraSensor& sensor,
                                          std::string* error) {
    auto source = std::unique_ptr<V4l2Source>(new V4l2Source(device));
    cv::VideoCapture& c = source->capture_;
    if (!c.open(device, cv::CAP_V4L2) || !c.isOpened()) {
      *error = device +
               ": cannot be opened as a V4L2 camera (is it there, and may this user "
               "read it?)";
      return nullptr;
    }
    c.set(cv::CAP_PROP_FRAME_WIDTH, sensor.width);
    c.set(cv::CAP_PROP_FRAME_HEIGHT, sensor.height);
    if (sensor.rate_hz > 0) c.set(cv::CAP_PROP_FPS, sensor.rate_hz);
    const int width = static_cast<int>(c.get(cv::CAP_PROP_FRAME_WIDTH));
    const int height = static_cast<int>(c.get(cv::CAP_PROP_FRAME_HEIGHT));
    if (width != sensor.width || height != sensor.height) {
      *error = device + ": delivers " + std::to_string(width) + "x" + std::to_string(height) +
               ", its sensor.yaml says " + std::to_string(sensor.width) + "x" +
               std::to_string(sensor.height) + " (calibrate at the size the camera streams)";
      return nullptr;
    }
    return source;
  }

  bool Next(const std::function<void()>& idle, NodeFrame* frame, std::string* error) override {
    error->clear();
    idle();
    if (g_stop) return false;
    if (!capture_.read(frame->image) || frame->image.empty()) {
      *error = device_ + ": no frame (disconnected?)";
      return false;
    }
    // V4L2 stamps buffers on the monotonic clock (steady_clock here) [ms]; a
    // stamp that is not recent is not trusted and the frame is stamped now.
    const Nanoseconds now = WallNow();
    const double age_ms =
        std::chrono::duration<double, std::milli>(Steady::now().time_since_epoch()).count() -
        capture_.get(cv::CAP_PROP_POS_MSEC);
    frame->stamp =
        age_ms >= 0 && age_ms < 1000 ? now - Nanoseconds(static_cast<int64_t>(age_ms * 1e6)) : now;
    return true;
  }
  Nanoseconds Now() const override { return WallNow(); }

 private:
  explicit V4l2Source(std::string device) : device_(std::move(device)) {}
  const std::string device_;
  cv::VideoCapture capture_;
};

// Sends the robot's frames to a recorder on a thread of its own (PNG
// encoding takes longer than the rest of a frame's work at 1024x768), so
// recording never delays the loop: at most kQueue frames wait, and beyond
// that the oldest is skipped and counted.
class ImageSender {
 public:
  ImageSender(const net::Writer<corral_CameraImage>& writer, int robot, CameraSensor sensor,
              std::ostream& err)
      : writer_(writer), robot_(robot), sensor_(std::move(sensor)), err_(err) {
    thread_ = std::thread([this] { Run(); });
  }
  ~ImageSender() { Close(); }
  // Sends what waits, then stops.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      ready_.notify_one();
    }
    if (thread_.joinable()) thread_.join();
  }
  void Send(Nanoseconds stamp, const cv::Mat& image) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.size() == kQueue) {
      queue_.pop_front();
      ++skipped_;
    }
    queue_.emplace_back(stamp, image.clone());
    ready_.notify_one();
  }
  int sent() const { return sent_; }
  int skipped() const { return skipped_; }

 private:
  static constexpr size_t kQueue = 8;
  void Run() {
    net::ImageMessage message;
    std::vector<uint8_t> png;
    std::string error;
    for (;;) {
      std::pair<Nanoseconds, cv::Mat> frame;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [&] { return closed_ || !queue_.empty(); });
        if (queue_.empty()) return;
        frame = std::move(queue_.front());
        queue_.pop_front();
      }
      // Level 1: several times faster than 9 for some 20% more bytes.
      if (!cv::imencode(".png", frame.second, png, {cv::IMWRITE_PNG_COMPRESSION, 1}) ||
          !message.Assign(robot_, frame.first, static_cast<uint32_t>(sent_), sensor_, png,
                          &error) ||
          !writer_.Write(message.sample(), &error)) {
        std::lock_guard<std::mutex> lock(mutex_);
        err_ << "robot " << robot_ << ": sending frame " << frame.first.count() << ": " << error
             << "\n";
        continue;
      }
      ++sent_;
    }
  }

  const net::Writer<corral_CameraImage>& writer_;
  const int robot_;
  const CameraSensor sensor_;
  std::ostream& err_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::pair<Nanoseconds, cv::Mat>> queue_;
  bool closed_ = false;
  std::atomic<int> sent_{0};
  int skipped_ = 0;
  std::thread thread_;
};

}  // namespace

int RunNode(const NodeCommand& command, std::ostream& out, std::ostream& err) {
  const std::string dataset_prefix = "dataset:", v4l2_prefix = "v4l2:";
  const bool simulated = command.camera.rfind("sim", 0) == 0;
  const bool live = command.camera.rfind(v4l2_prefix, 0) == 0;
  const std::optional<std::pair<int, int>> sim_size = SimCameraSize(command.camera);
  if (simulated && !sim_size) {
    err << "--camera " << command.camera
        << ": the size is not WIDTHxHEIGHT of at least 16x16, e.g. sim:1024x768\n";
    return kExitRefused;
  }
  if (!simulated && !live && command.camera.rfind(dataset_prefix, 0) != 0) {
    err << "--camera " << command.camera
        << ": not dataset:DIR, sim, sim:WIDTHxHEIGHT or v4l2:DEVICE\n";
    return kExitRefused;
  }
  std::optional<Dataset> dataset;
  std::filesystem::path dir;
  if (!simulated && !live) {
    dir = command.camera.substr(dataset_prefix.size());
    std::vector<DatasetProblem> problems;
    dataset = Dataset::Open(dir, &problems);
    if (!dataset) {
      for (const DatasetProblem& p : problems) err << p.Message() << "\n";
      err << dir.string() << ": cannot be opened; `corral dataset check` lists every problem\n";
      return kExitRefused;
    }
  } else if (!command.team) {
    err << "--camera " << command.camera
        << ": needs --team (the team file, or the scenario `corral world` runs)\n";
    return kExitRefused;
  }
  if (live && !command.sensor) {
    err << "--camera " << command.camera
        << ": needs --sensor (the camera's sensor.yaml: calibration, T_BS, rate)\n";
    return kExitRefused;
  }
  const std::filesystem::path team_file = command.team.value_or(dir / "team.yaml");
  std::vector<TeamDocument> teams = LoadTeams(team_file);
  if (teams.empty() || !teams[0].team) {
    err << (teams.empty() ? team_file.string() + ": no team document" : teams[0].error->Message())
        << "\n";
    return kExitRefused;
  }
  const Team& team = *teams[0].team;
  std::vector<int> ids;
  for (const RobotLook& look : team.robots) ids.push_back(look.id);
  if (dataset) ids = dataset->Robots();
  if (!team.Robot(command.id) || !std::count(ids.begin(), ids.end(), command.id)) {
    err << "--id " << command.id << ": no such robot in " << team_file.string()
        << (dataset ? " and " + dir.string() : "") << "\n";
    return kExitRefused;
  }
  // A scenario's controller settings when the team file is one; dT's period
  // is the camera's (eq. 14: a frame's estimate stands until the next).
  ControllerOptions controller_options;
  double sim_rate_hz = 10.0;
  if (const auto scenarios = LoadScenarios(team_file);
      scenarios.size() == 1 && scenarios[0].scenario) {
    controller_options = scenarios[0].scenario->controller;
    sim_rate_hz = scenarios[0].scenario->control_rate;
  }
  std::string error;
  std::optional<Camera> camera;
  std::optional<SimCamera> sim_camera;
  CameraSensor sensor;  // this robot's, for the frames it shares with a recorder
  std::map<int, Eigen::Isometry3d> mounts;  // the others' from the team file when simulated
  if (!simulated) {
    const std::filesystem::path sensor_file =
        live ? *command.sensor : CameraFolder(dir, command.id) / "sensor.yaml";
    std::vector<NamedCamera> cameras;
    if (!LoadCamchain(sensor_file, &cameras, &error)) {
      err << error << "\n";
      return kExitRefused;
    }
    camera = cameras.front().camera;
    if (dataset) {
      sensor = dataset->Sensor(command.id);
      for (int id : ids) mounts[id] = dataset->Sensor(id).RobotFromCamera();
    } else {
      std::vector<DatasetProblem> problems;
      const std::optional<CameraSensor> s = LoadSensor(sensor_file, &problems);
      if (!s) {
        for (const DatasetProblem& p : problems) err << p.Message() << "\n";
        return kExitRefused;
      }
      sensor = *s;
      mounts[command.id] = sensor.RobotFromCamera();
    }
  } else {
    sim_camera = SimCamera::Create(team, command.id, sim_size->first, sim_size->second,
                                   SimCameraOptions(team), &error);
    if (!sim_camera) {
      err << team_file.string() << ": " << error << "\n";
      return kExitRefused;
    }
    camera = sim_camera->camera();
    sensor = sim_camera->Sensor(sim_rate_hz);
    mounts[command.id] = sim_camera->robot_from_camera();
  }
  std::unique_ptr<FrameSource> live_source;
  if (live) {
    live_source = V4l2Source::Open(command.camera.substr(v4l2_prefix.size()), sensor, &error);
    if (!live_source) {
      err << "--camera " << command.camera << ": " << error << "\n";
      return kExitRefused;
    }
  }
  EyesOptions eyes_options;
  eyes_options.tag_search_lag = command.tag_search_lag;
  if (command.tag_keep_lost) eyes_options.tags.tracking.keep_lost = *command.tag_keep_lost;
  eyes_options.tags.view_threads = command.tag_threads;
  eyes_options.tags.relative_white_black_diff = command.tag_contrast;
  const std::optional<Eyes> eyes =
      Eyes::Create(*camera, mounts.at(command.id), &team, command.id, eyes_options, &error);
  if (!eyes) {
    err << error << "\n";
    return kExitRefused;
  }
  TeamEstimator estimator(command.id, MakeTeamModel(team, mounts));
  GoalTracker goal_tracker(command.id, estimator.model());
  if (!simulated && sensor.rate_hz > 0) controller_options.control_period = 1.0 / sensor.rate_hz;
  ClosureController controller(ObjectModel(team.scene.object), controller_options);

  // The network.
  using namespace corral::net;
  std::optional<Credentials> credentials;
  if (!LoadCredentials(command.security, RobotIdentity(command.id), command.domain, &credentials,
                       err)) {
    return kExitRefused;
  }
  std::optional<Domain> domain;
  auto participant = JoinDomain(command.domain, command.loopback_tag, &domain, &error,
                                credentials ? &*credentials : nullptr);
  auto topic =
      participant ? Topic<corral_Observations>::Create(*participant, &error) : std::nullopt;
  auto writer =
      topic ? Writer<corral_Observations>::Create(*participant, *topic, &error) : std::nullopt;
  auto reader =
      writer ? Reader<corral_Observations>::Create(*participant, *topic, &error) : std::nullopt;
  auto status_topic =
      reader ? Topic<corral_RobotStatus>::Create(*participant, &error) : std::nullopt;
  auto status_writer = status_topic
                           ? Writer<corral_RobotStatus>::Create(*participant, *status_topic, &error)
                           : std::nullopt;
  auto command_topic =
      status_writer ? Topic<corral_VelocityCommand>::Create(*participant, &error) : std::nullopt;
  auto command_writer =
      command_topic ? Writer<corral_VelocityCommand>::Create(*participant, *command_topic, &error)
                    : std::nullopt;
  auto estimate_topic =
      command_writer ? Topic<corral_TeamEstimate>::Create(*participant, &error) : std::nullopt;
  auto estimate_writer =
      estimate_topic ? Writer<corral_TeamEstimate>::Create(*participant, *estimate_topic, &error)
                     : std::nullopt;
  auto truth_topic = estimate_writer && simulated
                         ? Topic<corral_WorldTruth>::Create(*participant, &error)
                         : std::nullopt;
  auto truth_reader = truth_topic
                          ? Reader<corral_WorldTruth>::Create(*participant, *truth_topic, &error)
                          : std::nullopt;
  auto image_topic =
      estimate_writer ? Topic<corral_CameraImage>::Create(*participant, &error) : std::nullopt;
  auto image_writer = image_topic
                          ? Writer<corral_CameraImage>::Create(*participant, *image_topic, &error)
                          : std::nullopt;
  if (!image_writer || (simulated && !truth_reader)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }
  StatusMessage status;
  EstimateMessage estimate_message;
  std::optional<ImageSender> images;
  // Status and command of this frame: mode STOPPED and zero velocity until
  // the object has been estimated.
  auto report = [&](Nanoseconds stamp, uint32_t seq, const ControllerOutput* u) {
    status.Assign(command.id, stamp, seq, u);
    if (!status_writer->Write(status.sample(), &error) ||
        !command_writer->Write(MakeCommand(command.id, stamp, seq, u), &error)) {
      err << "publishing the status: " << error << "\n";
    }
  };

  std::unique_ptr<FrameSource> source;
  SimSource* sim_source = nullptr;
  if (dataset) {
    const Nanoseconds start = command.start_ns ? Nanoseconds(*command.start_ns) : WallNow();
    source = std::make_unique<DatasetSource>(*dataset, command.id, start, command.speed);
  } else if (live) {
    source = std::move(live_source);
  } else {
    auto s = std::make_unique<SimSource>(
        std::move(*sim_camera), *truth_reader, ids, command.id,
        std::chrono::milliseconds(static_cast<int64_t>(1000 * command.world_timeout)));
    sim_source = s.get();
    source = std::move(s);
  }
  ObservationFilter::Options filter_options;
  filter_options.team = ids;
  // Simulated time is lockstep: a neighbour may be a control step ahead of
  // this node's last frame, never more.
  if (simulated) filter_options.future_tolerance = std::chrono::seconds(1);
  ObservationFilter filter(filter_options);
  // Neighbours whose node is gone (liveliness lost): they no longer act, so
  // the team carries on only while closure holds without them.
  RobotLiveness liveness;
  std::set<int> lost, ever_lost, controller_lost;
  // Own observations on their way out: fault injection drops a fraction and
  // holds the rest back (loss and delay where netem is not available).
  std::mt19937_64 rng(static_cast<uint64_t>(command.id));
  std::bernoulli_distribution drop(command.fault_drop);
  std::deque<std::pair<Steady::time_point, FrameDetections>> outgoing;
  ObservationsMessage message;
  int published = 0, injected_drops = 0;
  uint32_t sent = 0;
  auto send = [&] {
    while (!outgoing.empty() && outgoing.front().first <= Steady::now()) {
      if (!message.Assign(outgoing.front().second, sent++, &error) ||
          !writer->Write(message.sample(), &error)) {
        err << "publishing frame " << outgoing.front().second.stamp.count() << ": " << error
            << "\n";
      } else {
        ++published;
      }
      outgoing.pop_front();
    }
  };
  auto receive = [&] {
    send();
    reader->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      liveness.Observe(s.robot_id, info);
      if (!info.valid_data || s.robot_id == static_cast<uint32_t>(command.id)) return;
      if (std::optional<FrameDetections> f = filter.Accept(s, source->Now())) {
        lost.erase(f->observer);  // a restarted node is back
        goal_tracker.Add(*f);
        estimator.Add(*f);
      }
    });
    for (uint32_t id : liveness.Poll(reader->get())) {
      if (static_cast<int>(id) == command.id) continue;
      lost.insert(static_cast<int>(id));
      ever_lost.insert(static_cast<int>(id));
    }
  };

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::set<int> heard;
  std::vector<double> object_cm, object_deg, latency_ms;
  // Per frame, the stages between the frame and its command [ms].
  // With tag_search_lag, how long a frame waited for a late whole search.
  const std::vector<std::string> stage_names = {"tags",     "tag_search_wait", "collars", "receive",
                                                "estimate", "control",         "publish"};
  std::map<std::string, std::vector<double>> stage_ms;
  int whole_tag_searches = 0;
  std::map<std::string, int> modes;
  int frames_done = 0, object_frames = 0, caged = 0, blocked = 0;
  // The velocity this robot last commanded, in its own frame: the motion its
  // goal estimate is carried through between sightings.
  std::optional<BodyVelocity> commanded;
  NodeFrame f;
  std::string source_error;
  const auto started = Steady::now();
  while (source->Next(receive, &f, &source_error)) {
    const auto captured = Steady::now();
    FrameDetections own;
    Eyes::SeeTimes see;
    if (!eyes->See(f.image, f.stamp, &own, &error, nullptr, &see)) {
      err << "frame " << f.stamp.count() << ": " << error << "\n";
      return kExitFailure;
    }
    stage_ms["tags"].push_back(see.tags_ms);
    stage_ms["collars"].push_back(see.collars_ms);
    if (const AsyncTagDetector* async = eyes->async_tag_detector()) {
      whole_tag_searches += async->last_frame().started;
      stage_ms["tag_search_wait"].push_back(async->last_frame().waited_ms);
    } else {
      whole_tag_searches += eyes->tag_detector().last_frame().full_scan;
    }
    auto lap = Steady::now();
    auto stage = [&](const std::string& name) {
      const auto now = Steady::now();
      stage_ms[name].push_back(Milliseconds(now - lap));
      lap = now;
    };
    if (drop(rng)) {
      ++injected_drops;
    } else {
      outgoing.emplace_back(
          captured + std::chrono::microseconds(static_cast<int64_t>(1000 * command.fault_delay_ms)),
          own);
    }
    receive();
    stage("receive");
    estimator.Add(own);
    goal_tracker.Add(own);
    const TeamEstimate estimate = estimator.Solve(f.stamp);
    const std::optional<GoalEstimate>& goal =
        goal_tracker.Update(estimate, commanded ? &*commanded : nullptr);
    estimate_message.Assign(command.id, static_cast<uint32_t>(frames_done), estimate);
    if (!estimate_writer->Write(estimate_message.sample(), &error)) {
      err << "publishing the estimate: " << error << "\n";
    }
    for (const NeighbourEstimate& n : estimate.neighbours) heard.insert(n.estimate.robot.id);
    ++frames_done;
    stage("estimate");
    std::optional<ControllerOutput> u;
    if (estimate.object) {
      ControllerInput in;
      in.now = f.stamp;
      in.self.robot = {command.id, Pose2(), estimator.model().robots.at(command.id).footprint};
      in.self.stamp = f.stamp;
      // A lost robot's body stays where it stopped (its neighbours still see
      // it): no longer part of the cage, an obstacle in its way.
      for (const RobotEstimate& other : estimate.Others()) {
        (lost.count(other.robot.id) ? in.obstacles : in.others).push_back(other);
      }
      in.object = *estimate.object;
      in.goal = goal ? goal->position : in.object.position;
      if (lost != controller_lost) {
        // The team changed: back to Enclose, whose ring check (Figure 8)
        // decides afresh whether the robots left still cage the object.
        controller = ClosureController(ObjectModel(team.scene.object), controller_options);
        controller_lost = lost;
      }
      u = controller.Step(in);
      if (!lost.empty() && !u->closure_achieved) u.reset();  // stop: the cage needs the lost
    }
    if (u) {
      commanded.emplace();
      commanded->twist << u->u.x(), u->u.y(), 0.0;
    } else {
      commanded.reset();
    }
    stage("control");
    report(f.stamp, static_cast<uint32_t>(frames_done), u ? &*u : nullptr);
    stage("publish");
    latency_ms.push_back(Milliseconds(Steady::now() - captured));
    if (image_writer->MatchedReaders() > 0) {  // someone records
      if (!images) images.emplace(*image_writer, command.id, sensor, err);
      images->Send(f.stamp, f.image);
    }
    ++modes[u ? ToString(u->mode) : "Stopped"];
    blocked += u && u->blocked_by >= 0;
    caged += u && u->closure_achieved;
    if (!estimate.object || !estimate.object_fresh) continue;
    ++object_frames;
    if (f.self && f.object) {
      const Pose2 t = f.self->Inverse() * *f.object;
      object_cm.push_back(100 * (estimate.object->position - t.t).norm());
      object_deg.push_back(std::abs(WrapAngle(estimate.object->theta - t.theta)) * 180 /
                           std::numbers::pi);
    }
  }
  while (!outgoing.empty() && !g_stop) {
    receive();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (images) images->Close();
  if (!source_error.empty()) err << "robot " << command.id << ": " << source_error << "\n";
  const double seconds = std::chrono::duration<double>(Steady::now() - started).count();
  const Percentiles cm = ComputePercentiles(object_cm), deg = ComputePercentiles(object_deg);
  const Percentiles latency = ComputePercentiles(latency_ms);
  if (command.json) {
    JsonWriter j;
    j.BeginObject().Key("robot").Int(command.id).Key("frames").Int(frames_done);
    j.Key("published")
        .Int(published)
        .Key("received")
        .Int(static_cast<long long>(filter.accepted()));
    j.Key("dropped").Int(static_cast<long long>(filter.dropped().Total()));
    j.Key("dropped_by").BeginObject();
    for (int r = 0; r < kNumDropReasons; ++r) {
      if (const uint64_t n = filter.dropped().by_reason[r]) {
        j.Key(ToString(static_cast<DropReason>(r))).Int(static_cast<long long>(n));
      }
    }
    j.EndObject();
    if (sim_source) j.Key("truth_refused").Int(sim_source->refused());
    if (images) {
      j.Key("images_sent").Int(images->sent()).Key("images_skipped").Int(images->skipped());
    }
    j.Key("neighbours").BeginArray();
    for (int id : heard) j.Int(id);
    j.EndArray().Key("object_frames").Int(object_frames).Key("caged_frames").Int(caged);
    j.Key("object_position_err_cm").BeginObject().Key("median").Number(cm.median);
    j.Key("p95").Number(cm.p95).EndObject();
    j.Key("object_orientation_err_deg").BeginObject().Key("median").Number(deg.median);
    j.Key("p95").Number(deg.p95).EndObject();
    j.Key("frame_to_command_ms").BeginObject().Key("median").Number(latency.median);
    j.Key("p95").Number(latency.p95).EndObject();
    j.Key("stages_ms").BeginObject();
    for (const std::string& name : stage_names) {
      const Percentiles p = ComputePercentiles(stage_ms[name]);
      j.Key(name).BeginObject().Key("median").Number(p.median).Key("p95").Number(p.p95);
      j.EndObject();
    }
    j.EndObject().Key("whole_tag_searches").Int(whole_tag_searches);
    j.Key("lost").BeginArray();
    for (int id : ever_lost) j.Int(id);
    j.EndArray().Key("blocked").Int(blocked);
    if (command.fault_drop > 0) j.Key("injected_drops").Int(injected_drops);
    j.Key("modes").BeginObject();
    for (const auto& [mode, n] : modes) j.Key(mode).Int(n);
    j.EndObject().Key("stopped").Bool(g_stop.load()).Key("seconds").Number(seconds).EndObject();
    out << j.str() << "\n";
  } else {
    out << "robot " << command.id << ": " << frames_done << " frames, " << published
        << " published, " << filter.accepted() << " received (" << filter.dropped().BriefReport()
        << "), heard " << heard.size() << " neighbour(s), object in " << object_frames
        << " frames (median error " << cm.median << " cm, " << deg.median << " deg), closure in "
        << caged;
    if (blocked) out << ", held before an obstacle in " << blocked;
    out << ", frame to command " << latency.median << " ms median"
        << (g_stop ? ", stopped by a signal" : "") << "\n";
  }
  return source_error.empty() ? kExitOk : kExitFailure;
}

}  // namespace corral
