// `corral node`: one robot on a DDS network. Its camera (a recorded dataset
// played at its own timestamps, a camera simulated from the world's truth
// that `corral world` publishes, or a live V4L2 camera) goes through its own
// eyes; its detections
// are published on corral/observations, its neighbours' are received and
// checked there, and its own estimator and controller run on both, as the
// robot would on board; its estimate, status (mode, margins, closure) and
// velocity command go out on corral/team_estimate, corral/status and
// corral/cmd_vel, and its frames on corral/camera while someone records.
// With --ros2 it also speaks ROS 2 (node_ros2.h); its camera may be a ROS 2
// image topic and its odometry a ROS 2 Odometry topic.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <functional>
#include <memory>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/base/blocking_queue.h"
#include "corral/base/statistics.h"
#include "corral/datasets/dataset.h"
#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/liveness.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/net/world_truth.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/frame_source.h"
#include "corral/pipeline/robot_pipeline.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "json_writer.h"
#include "node_ros2.h"
#include "node_trace.h"
#include "security_option.h"
#include "tag_flags.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Steady = std::chrono::steady_clock;

double Milliseconds(Steady::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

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
    queue_.Close();
    if (thread_.joinable()) thread_.join();
  }
  void Send(Nanoseconds stamp, const cv::Mat& image) {
    queue_.PushDroppingOldest({stamp, image.clone()});
  }
  int sent() const { return sent_; }
  int skipped() const { return static_cast<int>(queue_.dropped()); }

 private:
  static constexpr size_t kQueue = 8;
  void Run() {
    net::ImageMessage message;
    std::vector<uint8_t> png;
    std::string error;
    while (std::optional<std::pair<Nanoseconds, cv::Mat>> frame = queue_.Pop()) {
      // Level 1: several times faster than 9 for some 20% more bytes.
      if (!cv::imencode(".png", frame->second, png, {cv::IMWRITE_PNG_COMPRESSION, 1}) ||
          !message.Assign(robot_, frame->first, static_cast<uint32_t>(sent_), sensor_, png,
                          &error) ||
          !writer_.Write(message.sample(), &error)) {
        err_ << "robot " << robot_ << ": sending frame " << frame->first.count() << ": " << error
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
  BlockingQueue<std::pair<Nanoseconds, cv::Mat>> queue_{kQueue};
  std::atomic<int> sent_{0};
  std::thread thread_;
};

}  // namespace

int RunNode(const NodeCommand& command, std::ostream& out, std::ostream& err) {
  std::string error;
  const std::optional<CameraSpec> spec = ParseCameraSpec(command.camera, &error);
  if (!spec) {
    err << error << "\n";
    return kExitRefused;
  }
  const bool simulated = spec->kind == CameraSpec::Kind::kSim;
  const bool live = spec->kind == CameraSpec::Kind::kV4l2;
  const bool ros2_camera = spec->kind == CameraSpec::Kind::kRos2;
  const std::string ros_namespace =
      command.ros_namespace.value_or("/robot" + std::to_string(command.id));
  if (!net::ros2::IsValidName(ros_namespace, &error, true)) {
    err << "--ros-namespace: " << error << "\n";
    return kExitRefused;
  }
  for (const std::string* topic :
       {ros2_camera ? &spec->path : nullptr, command.odom ? &*command.odom : nullptr}) {
    if (topic && !net::ros2::IsValidName(*topic, &error)) {
      err << (topic == &spec->path ? "--camera: " : "--odom: ") << error << "\n";
      return kExitRefused;
    }
  }
  std::optional<NodeTrace> trace;
  if (command.trace && !(trace = NodeTrace::Open(*command.trace, &error))) {
    err << error << "\n";
    return kExitRefused;
  }
  std::optional<Dataset> dataset;
  std::filesystem::path dir;
  if (spec->kind == CameraSpec::Kind::kDataset) {
    dir = spec->path;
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
  if ((live || ros2_camera) && !command.sensor) {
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
  RobotPipelineOptions robot;
  robot.id = command.id;
  robot.team = team;
  robot.share_delay = command.share_delay;
  // This node's commands drive its robot, except a recording's.
  robot.commanded_motion = !dataset;
  // A scenario's controller settings when the team file is one; dT's period
  // is the camera's (eq. 14: a frame's estimate stands until the next).
  double sim_rate_hz = 10.0;
  if (const auto scenarios = LoadScenarios(team_file);
      scenarios.size() == 1 && scenarios[0].scenario) {
    const Scenario& scenario = *scenarios[0].scenario;
    robot.controller = scenario.controller;
    sim_rate_hz = scenario.control_rate;
    for (size_t k = 0; k < scenario.scene.robots.size(); ++k) {
      if (scenario.models[k].kind != RobotModel::Kind::kUnicycle) continue;
      const UnicycleLimits& limits = scenario.models[k].limits;
      if (scenario.scene.robots[k].id == command.id) {
        robot.unicycle = limits;
        robot.controller = ForUnicycle(robot.controller, limits);
      }
      robot.estimator = ForUnicycles(robot.estimator, limits, 1.0 / scenario.control_rate);
    }
  }
  std::optional<SimCamera> sim_camera;
  CameraSensor sensor;  // this robot's, for the frames it shares with a recorder
  std::filesystem::path sensor_file = team_file;  // where the camera and mounts come from
  if (!simulated) {
    sensor_file =
        live || ros2_camera ? *command.sensor : CameraFolder(dir, command.id) / "sensor.yaml";
    std::vector<NamedCamera> cameras;
    if (!LoadCamchain(sensor_file, &cameras, &error)) {
      err << error << "\n";
      return kExitRefused;
    }
    robot.camera = cameras.front().camera;
    if (dataset) {
      sensor = dataset->Sensor(command.id);
      for (int id : ids) robot.mounts[id] = dataset->Sensor(id).RobotFromCamera();
    } else {
      std::vector<DatasetProblem> problems;
      const std::optional<CameraSensor> s = LoadSensor(sensor_file, &problems);
      if (!s) {
        for (const DatasetProblem& p : problems) err << p.Message() << "\n";
        return kExitRefused;
      }
      sensor = *s;
      robot.mounts[command.id] = sensor.RobotFromCamera();
    }
    if (sensor.rate_hz > 0) robot.controller.control_period = 1.0 / sensor.rate_hz;
  } else {
    sim_camera = SimCamera::Create(team, command.id, spec->width, spec->height,
                                   SimCameraOptions(team), &error);
    if (!sim_camera) {
      err << team_file.string() << ": " << error << "\n";
      return kExitRefused;
    }
    robot.camera = sim_camera->camera();
    sensor = sim_camera->Sensor(sim_rate_hz);
    robot.mounts[command.id] = sim_camera->robot_from_camera();
  }
  std::unique_ptr<FrameSource> source;
  robot.eyes.tag_search_lag = command.tag_search_lag;
  ApplyTagFlags(command.tags, &robot.eyes.tags);
  // The files the robot's model comes from, named with its reasons.
  const std::filesystem::path model_from = simulated ? team_file : dataset ? dir : sensor_file;
  if (!robot.IsValid(&error)) {
    err << model_from.string() << ": " << error << "\n";
    return kExitRefused;
  }
  std::optional<RobotPipeline> pipeline = RobotPipeline::Create(robot, &error);
  if (!pipeline) {  // its detectors refuse its own camera or mount
    err << sensor_file.string() << ": " << error << "\n";
    return kExitRefused;
  }
  // The camera opens only once its files have passed.
  if (live) {
    source = OpenV4l2Source(spec->path, sensor, &error);
    if (!source) {
      err << "--camera " << command.camera << ": " << error << "\n";
      return kExitRefused;
    }
  }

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
  std::unique_ptr<NodeRos2> ros2;
  if (command.ros2 || command.odom || ros2_camera) {
    NodeRos2Options o;
    o.id = command.id;
    o.team = ids;
    o.ros_namespace = ros_namespace;
    o.publish = command.ros2;
    o.unicycle = robot.unicycle;
    o.control_period = robot.controller.control_period;
    o.odom = command.odom;
    ros2 = NodeRos2::Create(*participant, o, &error);
    if (!ros2) {
      err << "ROS 2: " << error << "\n";
      return kExitFailure;
    }
  }
  if (ros2_camera) {
    source = ros2->OpenCamera(
        *participant, spec->path, sensor.width, sensor.height,
        std::chrono::milliseconds(static_cast<int64_t>(1000 * command.world_timeout)), &error);
    if (!source) {
      err << "--camera " << command.camera << ": " << error << "\n";
      return kExitFailure;
    }
  }
  StatusMessage status;
  EstimateMessage estimate_message;
  std::optional<ImageSender> images;
  // Status and command of this frame: mode STOPPED and zero velocity until
  // the object has been estimated.
  auto report = [&](Nanoseconds stamp, uint32_t seq, const ControllerOutput* u, bool goal_known) {
    status.Assign(command.id, stamp, seq, u, goal_known);
    if (!status_writer->Write(status.sample(), &error) ||
        !command_writer->Write(MakeCommand(command.id, stamp, seq, u), &error)) {
      err << "publishing the status: " << error << "\n";
    }
  };

  int truth_refused = 0;  // world truths that failed their checks
  if (dataset) {
    const Nanoseconds start = command.start_ns ? Nanoseconds(*command.start_ns) : WallClockNow();
    FrameReader::Options reader;
    reader.prefetch = 1;  // the next frame decoded while this one is worked on
    source = MakeDatasetSource(*dataset, command.id, start, command.speed, reader);
  } else if (simulated) {
    Nanoseconds last{-1};
    TruthPoll poll = [&truth_reader, &ids, &truth_refused, last]() mutable {
      std::optional<TruthInstant> newest;
      truth_reader->Take([&](const corral_WorldTruth& s, const dds_sample_info_t& info) {
        if (!info.valid_data) return;
        std::string why;
        std::optional<net::TruthView> v = net::ReadTruth(s, ids, &why);
        if (!v) {
          ++truth_refused;
          return;
        }
        if (v->stamp > last && (!newest || v->stamp > newest->stamp)) {
          newest = TruthInstant{v->stamp, v->object, std::move(v->robots), v->done};
        }
      });
      if (newest) last = newest->stamp;
      return newest;
    };
    source = MakeSimSource(
        std::move(*sim_camera), std::move(poll),
        std::chrono::milliseconds(static_cast<int64_t>(1000 * command.world_timeout)));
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
  std::set<int> lost, ever_lost;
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
        pipeline->Receive(*f);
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
  // The neighbours closure was withheld for (RobotStep::unheard).
  std::set<int> unheard;
  std::vector<double> object_cm, object_deg, latency_ms;
  // Per frame, the stages between the frame and its command [ms].
  // With tag_search_lag, how long a frame waited for a late whole search.
  const std::vector<std::string> stage_names = {"tags",     "tag_search_wait", "collars", "receive",
                                                "estimate", "control",         "publish"};
  std::map<std::string, std::vector<double>> stage_ms;
  int whole_tag_searches = 0;
  std::map<std::string, int> modes, goals;
  int frames_done = 0, object_frames = 0, caged = 0, blocked = 0, stopped_for_lost = 0,
      stopped_for_unheard = 0;
  SourceFrame f;
  std::string source_error;
  const auto idle = [&] {
    receive();
    return !g_stop;
  };
  // Simulated time starts once the team has met. The world steps as soon as
  // every robot answers it, so a robot that answers before its teammates'
  // observation readers and writers match its own loses its first frames to
  // them (discovery under DDS Security takes seconds on a loaded machine).
  // Counts include this node's own reader and writer. Bounded by
  // --world-timeout: a teammate never started is the world's to report.
  if (simulated) {
    const auto until = Steady::now() + std::chrono::milliseconds(
                                           static_cast<int64_t>(1000 * command.world_timeout));
    const int team = static_cast<int>(ids.size());
    while (!g_stop && Steady::now() < until &&
           (writer->MatchedReaders() < team || reader->MatchedWriters() < team)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (writer->MatchedReaders() < team || reader->MatchedWriters() < team) {
      err << "robot " << command.id << ": went on after " << command.world_timeout
          << " s with observations matched to " << writer->MatchedReaders() - 1 << " and from "
          << reader->MatchedWriters() - 1 << " of " << team - 1 << " teammates\n";
    }
  }
  const auto started = Steady::now();
  while (source->Next(idle, &f, &source_error)) {
    const auto captured = Steady::now();
    FrameDetections own;
    Eyes::SeeTimes see;
    if (!pipeline->See(f.image, f.stamp, &own, &error, &see)) {
      err << "frame " << f.stamp.count() << ": " << error << "\n";
      return kExitFailure;
    }
    stage_ms["tags"].push_back(see.tags_ms);
    stage_ms["collars"].push_back(see.collars_ms);
    if (const AsyncTagDetector* async = pipeline->eyes().async_tag_detector()) {
      whole_tag_searches += async->last_frame().started;
      stage_ms["tag_search_wait"].push_back(async->last_frame().waited_ms);
    } else {
      whole_tag_searches += pipeline->eyes().tag_detector().last_frame().full_scan;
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
    pipeline->SetLost(lost);
    const RobotStep step = pipeline->Step(f.stamp, own, ros2 ? ros2->Odometry(err) : std::nullopt);
    if (trace) trace->Write(f, step);
    const TeamEstimate& estimate = step.estimate;
    const std::optional<ControllerOutput>& u = step.control;
    stage_ms["estimate"].push_back(step.times.estimate_ms);
    stage_ms["control"].push_back(step.times.control_ms);
    estimate_message.Assign(command.id, static_cast<uint32_t>(frames_done), estimate);
    if (!estimate_writer->Write(estimate_message.sample(), &error)) {
      err << "publishing the estimate: " << error << "\n";
    }
    ++frames_done;
    ++goals[ToString(step.goal_source)];
    stopped_for_lost += step.stopped_for_lost;
    stopped_for_unheard += step.stopped_for_unheard;
    unheard.insert(step.unheard.begin(), step.unheard.end());
    lap = Steady::now();
    report(f.stamp, static_cast<uint32_t>(frames_done), u ? &*u : nullptr,
           step.goal_source != GoalSource::kNone);
    if (ros2) ros2->Publish(step, err);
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
  if (simulated && source_error.rfind("no new world truth", 0) == 0) {
    source_error += std::string(" on ") + net::TopicTraits<corral_WorldTruth>::kName +
                    " (is `corral world` running on this domain?)";
  }
  if (!source_error.empty()) err << "robot " << command.id << ": " << source_error << "\n";
  const double seconds = std::chrono::duration<double>(Steady::now() - started).count();
  // Neighbours heard: those whose frames reached the estimator, never the
  // ones only seen.
  const std::set<int>& heard = pipeline->heard();
  for (int id : heard) unheard.erase(id);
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
    if (simulated) j.Key("truth_refused").Int(truth_refused);
    if (command.odom) {
      j.Key("odometry_used").Int(ros2->odometry_used());
      j.Key("odometry_refused").Int(ros2->odometry_refused());
    }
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
    j.EndArray().Key("blocked").Int(blocked).Key("stopped_for_lost").Int(stopped_for_lost);
    // Closure is claimed only on neighbours heard from: the frames stopped
    // because the ring held robots never heard, and those still unheard.
    j.Key("stopped_for_unheard").Int(stopped_for_unheard).Key("unheard").BeginArray();
    for (int id : unheard) j.Int(id);
    j.EndArray();
    // Frames by where their goal came from ("none": closure held, not carried).
    j.Key("goal").BeginObject();
    for (const auto& [source, n] : goals) j.Key(source).Int(n);
    j.EndObject();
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
    if (goals.count("none")) out << ", no goal known in " << goals["none"];
    if (stopped_for_unheard) {
      out << ", stopped in " << stopped_for_unheard << " with closure found but never heard from";
      for (int id : unheard) out << " robot " << id;
      out << " (closure is claimed only on neighbours heard from)";
    }
    out << ", frame to command " << latency.median << " ms median"
        << (g_stop ? ", stopped by a signal" : "") << "\n";
  }
  return source_error.empty() ? kExitOk : kExitFailure;
}

}  // namespace corral
