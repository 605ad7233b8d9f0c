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

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/base/blocking_queue.h"
#include "corral/base/statistics.h"
#include "corral/datasets/dataset.h"
#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/lockstep.h"
#include "corral/net/loopback.h"
#include "corral/net/observation_share.h"
#include "corral/net/robot_endpoints.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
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

// How long the node waits for the world or a ROS 2 camera (--world-timeout).
std::chrono::milliseconds WorldTimeout(const NodeCommand& command) {
  return std::chrono::milliseconds(static_cast<int64_t>(1000 * command.world_timeout));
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

// What the node runs, as its flags and files describe it. The dataset
// source holds a reference to `dataset`: the setup stays where it is.
struct NodeSetup {
  CameraSpec spec;
  bool simulated = false, live = false, ros2_camera = false;
  std::string ros_namespace;
  std::optional<NodeTrace> trace;
  std::optional<Dataset> dataset;
  std::filesystem::path dir;  // the dataset's folder
  std::filesystem::path team_file;
  std::filesystem::path sensor_file;  // where the camera and mounts come from
  std::vector<int> ids;               // the team's robots
  RobotPipelineOptions robot;
  double sim_rate_hz = 10.0;
  std::optional<SimCamera> sim_camera;
  CameraSensor sensor;  // this robot's, for the frames it shares with a recorder
};

// The camera spec, the ROS 2 names and the trace file; false (the reason on
// err) when one is refused.
bool ParseNodeFlags(const NodeCommand& command, NodeSetup* s, std::ostream& err) {
  std::string error;
  const std::optional<CameraSpec> spec = ParseCameraSpec(command.camera, &error);
  if (!spec) {
    err << error << "\n";
    return false;
  }
  s->spec = *spec;
  s->simulated = spec->kind == CameraSpec::Kind::kSim;
  s->live = spec->kind == CameraSpec::Kind::kV4l2;
  s->ros2_camera = spec->kind == CameraSpec::Kind::kRos2;
  s->ros_namespace = command.ros_namespace.value_or("/robot" + std::to_string(command.id));
  if (!net::ros2::IsValidName(s->ros_namespace, &error, true)) {
    err << "--ros-namespace: " << error << "\n";
    return false;
  }
  const std::string* camera_topic = s->ros2_camera ? &s->spec.path : nullptr;
  for (const std::string* topic : {camera_topic, command.odom ? &*command.odom : nullptr}) {
    if (topic && !net::ros2::IsValidName(*topic, &error)) {
      err << (topic == camera_topic ? "--camera: " : "--odom: ") << error << "\n";
      return false;
    }
  }
  if (command.trace && !(s->trace = NodeTrace::Open(*command.trace, &error))) {
    err << error << "\n";
    return false;
  }
  return true;
}

// The dataset (with --camera dataset:), the team file and the robot's place
// in it; false (the reason on err) when one is refused.
bool LoadNodeTeam(const NodeCommand& command, NodeSetup* s, std::ostream& err) {
  if (s->spec.kind == CameraSpec::Kind::kDataset) {
    s->dir = s->spec.path;
    std::vector<DatasetProblem> problems;
    s->dataset = Dataset::Open(s->dir, &problems);
    if (!s->dataset) {
      for (const DatasetProblem& p : problems) err << p.Message() << "\n";
      err << s->dir.string() << ": cannot be opened; `corral dataset check` lists every problem\n";
      return false;
    }
  } else if (!command.team) {
    err << "--camera " << command.camera
        << ": needs --team (the team file, or the scenario `corral world` runs)\n";
    return false;
  }
  if ((s->live || s->ros2_camera) && !command.sensor) {
    err << "--camera " << command.camera
        << ": needs --sensor (the camera's sensor.yaml: calibration, T_BS, rate)\n";
    return false;
  }
  s->team_file = command.team.value_or(s->dir / "team.yaml");
  std::vector<TeamDocument> teams = LoadTeams(s->team_file);
  if (teams.empty() || !teams[0].team) {
    err << (teams.empty() ? s->team_file.string() + ": no team document"
                          : teams[0].error->Message())
        << "\n";
    return false;
  }
  for (const SceneError& w : teams[0].warnings) err << "warning: " << w.Message() << "\n";
  const Team& team = *teams[0].team;
  for (const RobotLook& look : team.robots) s->ids.push_back(look.id);
  if (s->dataset) s->ids = s->dataset->Robots();
  if (!team.Robot(command.id) || !std::count(s->ids.begin(), s->ids.end(), command.id)) {
    err << "--id " << command.id << ": no such robot in " << s->team_file.string()
        << (s->dataset ? " and " + s->dir.string() : "") << "\n";
    return false;
  }
  s->robot.id = command.id;
  s->robot.team = team;
  s->robot.share_delay = command.share_delay;
  s->robot.estimator.skip_search_when_warm_agrees = command.warm_seed;
  // This node's commands drive its robot, except a recording's.
  s->robot.commanded_motion = !s->dataset;
  return true;
}

// A scenario's controller settings when the team file is one; dT's period
// is the camera's (eq. 14: a frame's estimate stands until the next).
void ApplyScenario(int id, NodeSetup* s) {
  const auto scenarios = LoadScenarios(s->team_file);
  if (scenarios.size() != 1 || !scenarios[0].scenario) return;
  const Scenario& scenario = *scenarios[0].scenario;
  RobotPipelineOptions& robot = s->robot;
  robot.controller = scenario.controller;
  s->sim_rate_hz = scenario.control_rate;
  for (size_t k = 0; k < scenario.scene.robots.size(); ++k) {
    if (scenario.models[k].kind != RobotModel::Kind::kUnicycle) continue;
    const UnicycleLimits& limits = scenario.models[k].limits;
    if (scenario.scene.robots[k].id == id) {
      robot.unicycle = limits;
      robot.controller = ForUnicycle(robot.controller, limits);
    }
    robot.estimator = ForUnicycles(robot.estimator, limits, 1.0 / scenario.control_rate);
  }
}

// The robot's camera, its mount and the neighbours' (a dataset's sensors,
// a sensor.yaml, or the simulated camera from the team file); false (the
// reason on err) when refused.
bool LoadNodeCamera(const NodeCommand& command, NodeSetup* s, std::ostream& err) {
  std::string error;
  RobotPipelineOptions& robot = s->robot;
  s->sensor_file = s->team_file;
  if (s->simulated) {
    s->sim_camera = SimCamera::Create(robot.team, command.id, s->spec.width, s->spec.height,
                                      SimCameraOptions(robot.team), &error);
    if (!s->sim_camera) {
      err << s->team_file.string() << ": " << error << "\n";
      return false;
    }
    robot.camera = s->sim_camera->camera();
    s->sensor = s->sim_camera->Sensor(s->sim_rate_hz);
    robot.mounts[command.id] = s->sim_camera->robot_from_camera();
    return true;
  }
  s->sensor_file = s->live || s->ros2_camera ? *command.sensor
                                             : CameraFolder(s->dir, command.id) / "sensor.yaml";
  std::vector<NamedCamera> cameras;
  if (!LoadCamchain(s->sensor_file, &cameras, &error)) {
    err << error << "\n";
    return false;
  }
  robot.camera = cameras.front().camera;
  if (s->dataset) {
    s->sensor = s->dataset->Sensor(command.id);
    for (int id : s->ids) robot.mounts[id] = s->dataset->Sensor(id).RobotFromCamera();
  } else {
    std::vector<DatasetProblem> problems;
    const std::optional<CameraSensor> sensor = LoadSensor(s->sensor_file, &problems);
    if (!sensor) {
      for (const DatasetProblem& p : problems) err << p.Message() << "\n";
      return false;
    }
    s->sensor = *sensor;
    robot.mounts[command.id] = s->sensor.RobotFromCamera();
  }
  if (s->sensor.rate_hz > 0) robot.controller.control_period = 1.0 / s->sensor.rate_hz;
  return true;
}

// The robot's pipeline from its checked options; nothing (the reason on
// err, naming the files its model comes from) when refused.
std::optional<RobotPipeline> CreateNodePipeline(const NodeCommand& command, NodeSetup* s,
                                                std::ostream& err) {
  s->robot.eyes.tag_search_lag = command.tag_search_lag;
  ApplyTagFlags(command.tags, &s->robot.eyes.tags);
  s->robot.eyes.expect_tags = command.expect_tags;
  std::string error;
  const std::filesystem::path model_from = s->simulated ? s->team_file
                                           : s->dataset ? s->dir
                                                        : s->sensor_file;
  if (!s->robot.IsValid(&error)) {
    err << model_from.string() << ": " << error << "\n";
    return std::nullopt;
  }
  std::optional<RobotPipeline> pipeline = RobotPipeline::Create(s->robot, &error);
  if (!pipeline) {  // its detectors refuse its own camera or mount
    err << s->sensor_file.string() << ": " << error << "\n";
  }
  return pipeline;
}

// The node's DDS side. Members are destroyed in the reverse of their
// creation.
struct NodeNetwork {
  std::optional<net::Credentials> credentials;
  std::optional<net::Domain> domain;
  std::optional<net::Participant> participant;
  std::optional<net::RobotEndpoints> endpoints;
  std::unique_ptr<NodeRos2> ros2;
  std::optional<net::LockstepRobot> lockstep;  // with a simulated camera
};

// Joins the domain, opens the robot's endpoints and, when asked for, its
// ROS 2 side and ROS 2 camera (into *source). kExitOk, or the exit status
// with the reason on err.
int ConnectNode(const NodeCommand& command, const NodeSetup& s, NodeNetwork* n,
                std::unique_ptr<FrameSource>* source, std::ostream& err) {
  if (!LoadCredentials(command.security, net::RobotIdentity(command.id), command.domain,
                       &n->credentials, err)) {
    return kExitRefused;
  }
  std::string error;
  n->participant = net::JoinDomain(command.domain, command.loopback_tag, &n->domain, &error,
                                   n->credentials ? &*n->credentials : nullptr);
  if (n->participant)
    n->endpoints = net::RobotEndpoints::Open(*n->participant, s.simulated, &error);
  if (!n->endpoints) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }
  if (s.simulated) n->lockstep.emplace(*n->endpoints, s.ids);
  if (command.ros2 || command.odom || s.ros2_camera) {
    NodeRos2Options o;
    o.id = command.id;
    o.team = s.ids;
    o.ros_namespace = s.ros_namespace;
    o.publish = command.ros2;
    o.unicycle = s.robot.unicycle;
    o.control_period = s.robot.controller.control_period;
    o.odom = command.odom;
    n->ros2 = NodeRos2::Create(*n->participant, o, &error);
    if (!n->ros2) {
      err << "ROS 2: " << error << "\n";
      return kExitFailure;
    }
  }
  if (s.ros2_camera) {
    *source = n->ros2->OpenCamera(*n->participant, s.spec.path, s.sensor.width, s.sensor.height,
                                  WorldTimeout(command), &error);
    if (!*source) {
      err << "--camera " << command.camera << ": " << error << "\n";
      return kExitFailure;
    }
  }
  return kExitOk;
}

// The node's share of the observations (its flags' faults; simulated time
// is lockstep: a neighbour may be a control step ahead of this node's last
// frame, never more).
net::ObservationShare::Options ShareOptions(const NodeCommand& command, const NodeSetup& s) {
  net::ObservationShare::Options o;
  o.id = command.id;
  o.filter.team = s.ids;
  if (s.simulated) o.filter.future_tolerance = std::chrono::seconds(1);
  o.fault_drop = command.fault_drop;
  o.fault_delay = std::chrono::microseconds(static_cast<int64_t>(1000 * command.fault_delay_ms));
  return o;
}

// The stages between a frame and its command, in the summary's order [ms].
// With tag_search_lag, tag_search_wait is how long a frame waited for a
// late whole search.
const std::vector<std::string> kStageNames = {"tags",     "tag_search_wait", "collars", "receive",
                                              "estimate", "control",         "publish"};

// What the node counts over its frames, for the summary.
struct NodeTally {
  std::set<int> unheard;  // the neighbours closure was withheld for (RobotStep::unheard)
  std::vector<double> object_cm, object_deg, latency_ms;
  std::map<std::string, std::vector<double>> stage_ms;
  int whole_tag_searches = 0;
  int seed_searches = 0;  // steps whose estimate searched its seed (EstimatorSummary::searched)
  std::map<std::string, int> modes, goals;
  int frames = 0, object_frames = 0, caged = 0, blocked = 0, stopped_for_lost = 0,
      stopped_for_unheard = 0;

  // Frame f's step: its decisions and, when the source knows the truth, its
  // object estimate's error.
  void Count(const SourceFrame& f, const RobotStep& step) {
    const std::optional<ControllerOutput>& u = step.control;
    ++modes[u ? ToString(u->mode) : "Stopped"];
    seed_searches += step.estimate.summary.searched;
    blocked += u && u->blocked_by >= 0;
    caged += u && u->closure_achieved;
    const TeamEstimate& estimate = step.estimate;
    if (!estimate.object || !estimate.object_fresh) return;
    ++object_frames;
    if (f.self && f.object) {
      const Pose2 t = f.self->Inverse() * *f.object;
      object_cm.push_back(100 * (estimate.object->position - t.t).norm());
      object_deg.push_back(std::abs(WrapAngle(estimate.object->theta - t.theta)) * 180 /
                           std::numbers::pi);
    }
  }
};

// One robot's run: frames from its source through its pipeline, its
// detections shared, its estimate, status and command published.
class NodeRun {
 public:
  NodeRun(const NodeCommand& command, NodeSetup& setup, NodeNetwork& network,
          RobotPipeline& pipeline, FrameSource& source, std::ostream& err)
      : command_(command),
        setup_(setup),
        network_(network),
        endpoints_(*network.endpoints),
        pipeline_(pipeline),
        source_(source),
        err_(err),
        share_(ShareOptions(command, setup), endpoints_.observations(), err) {}

  // Until the source ends or a signal; false (the reason on err) when a
  // frame cannot be seen. Then the frames still held back go out.
  bool Run() {
    SourceFrame f;
    const auto idle = [&] {
      share_.Exchange(source_.Now(), receive_);
      return !g_stop;
    };
    started_ = Steady::now();
    while (source_.Next(idle, &f, &source_error_)) {
      if (!Frame(f)) return false;
    }
    while (share_.Pending() && !g_stop) {
      share_.Exchange(source_.Now(), receive_);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (images_) images_->Close();
    if (setup_.simulated && source_error_.rfind("no new world truth", 0) == 0) {
      source_error_ += std::string(" on ") + net::TopicTraits<corral_WorldTruth>::kName +
                       " (is `corral world` running on this domain?)";
    }
    if (!source_error_.empty()) err_ << "robot " << command_.id << ": " << source_error_ << "\n";
    seconds_ = std::chrono::duration<double>(Steady::now() - started_).count();
    return true;
  }
  bool failed() const { return !source_error_.empty(); }
  // The summary: a JSON object (--json) or one line.
  void Summarize(std::ostream& out);

 private:
  bool Frame(const SourceFrame& f);
  void TakeStatuses(Nanoseconds now);
  void Publish(const SourceFrame& f, const RobotStep& step);
  void WriteJson(const std::set<int>& heard, std::ostream& out);
  void WriteLine(const std::set<int>& heard, std::ostream& out);

  const NodeCommand& command_;
  NodeSetup& setup_;  // its trace is written
  NodeNetwork& network_;
  const net::RobotEndpoints& endpoints_;
  RobotPipeline& pipeline_;
  FrameSource& source_;
  std::ostream& err_;
  net::ObservationShare share_;
  TeammateModes modes_;
  // A neighbour's frame that passed the filter, into the pipeline.
  const std::function<void(const FrameDetections&)> receive_ = [this](const FrameDetections& f) {
    pipeline_.Receive(f);
  };
  net::EstimateMessage estimate_message_;
  std::optional<ImageSender> images_;  // once someone records
  NodeTally tally_;
  std::string source_error_;
  Steady::time_point started_;
  double seconds_ = 0.0;
};

// Frame f through the pipeline: seen, shared, neighbours' frames received,
// stepped, published and counted; false (the reason on err) when it cannot
// be seen.
bool NodeRun::Frame(const SourceFrame& f) {
  const auto captured = Steady::now();
  FrameDetections own;
  Eyes::SeeTimes see;
  std::string error;
  if (!pipeline_.See(f.image, f.stamp, &own, &error, &see)) {
    err_ << "frame " << f.stamp.count() << ": " << error << "\n";
    return false;
  }
  std::map<std::string, std::vector<double>>& stage_ms = tally_.stage_ms;
  stage_ms["tags"].push_back(see.tags_ms);
  stage_ms["collars"].push_back(see.collars_ms);
  if (const AsyncTagDetector* async = pipeline_.eyes().async_tag_detector()) {
    tally_.whole_tag_searches += async->last_frame().started;
    stage_ms["tag_search_wait"].push_back(async->last_frame().waited_ms);
  } else {
    tally_.whole_tag_searches += pipeline_.eyes().tag_detector().last_frame().full_scan;
  }
  const auto received = Steady::now();
  share_.Queue(captured, own);
  share_.Exchange(source_.Now(), receive_);
  stage_ms["receive"].push_back(Milliseconds(Steady::now() - received));
  pipeline_.SetLost(share_.lost());
  TakeStatuses(f.stamp);
  NodeRos2* ros2 = network_.ros2.get();
  const RobotStep step = pipeline_.Step(f.stamp, own, ros2 ? ros2->Odometry(err_) : std::nullopt);
  if (setup_.trace) setup_.trace->Write(f, step);
  stage_ms["estimate"].push_back(step.times.estimate_ms);
  stage_ms["control"].push_back(step.times.control_ms);
  Publish(f, step);
  tally_.latency_ms.push_back(Milliseconds(Steady::now() - captured));
  if (endpoints_.images().writer().MatchedReaders() > 0) {  // someone records
    if (!images_) images_.emplace(endpoints_.images().writer(), command_.id, setup_.sensor, err_);
    images_->Send(f.stamp, f.image);
  }
  tally_.Count(f, step);
  return true;
}

// The teammates' statuses that arrived into the pipeline: who said Enclose
// before `now`. A status that does not pass ReadStatus is dropped.
void NodeRun::TakeStatuses(Nanoseconds now) {
  const std::vector<int>& team = setup_.ids;
  endpoints_.status().reader().Take(
      [&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
        if (!info.valid_data) return;
        std::string why;
        if (const std::optional<net::StatusView> v = net::ReadStatus(s, team, &why)) {
          modes_.Observe(v->robot, v->stamp, v->controller_mode == Mode::kEnclose);
        }
      },
      4 * static_cast<int>(team.size()));
  pipeline_.SetEnclosing(modes_.Enclosing(now, command_.id));
}

// The step's estimate, status and command (and ROS 2 messages) out.
void NodeRun::Publish(const SourceFrame& f, const RobotStep& step) {
  std::string error;
  estimate_message_.Assign(command_.id, static_cast<uint32_t>(tally_.frames), step.estimate);
  if (!endpoints_.estimates().writer().Write(estimate_message_.sample(), &error)) {
    err_ << "publishing the estimate: " << error << "\n";
  }
  ++tally_.frames;
  ++tally_.goals[ToString(step.goal_source)];
  tally_.stopped_for_lost += step.stopped_for_lost;
  tally_.stopped_for_unheard += step.stopped_for_unheard;
  tally_.unheard.insert(step.unheard.begin(), step.unheard.end());
  const auto lap = Steady::now();
  const std::optional<ControllerOutput>& u = step.control;
  if (!endpoints_.PublishControl(command_.id, f.stamp, static_cast<uint32_t>(tally_.frames),
                                 u ? &*u : nullptr, step.goal_source != GoalSource::kNone,
                                 &error)) {
    err_ << "publishing the status: " << error << "\n";
  }
  if (network_.ros2) network_.ros2->Publish(step, err_);
  tally_.stage_ms["publish"].push_back(Milliseconds(Steady::now() - lap));
}

void NodeRun::Summarize(std::ostream& out) {
  // Neighbours heard: those whose frames reached the estimator, never the
  // ones only seen.
  const std::set<int>& heard = pipeline_.heard();
  for (int id : heard) tally_.unheard.erase(id);
  if (command_.json) {
    WriteJson(heard, out);
  } else {
    WriteLine(heard, out);
  }
}

void NodeRun::WriteJson(const std::set<int>& heard, std::ostream& out) {
  const NodeTally& t = tally_;
  const net::ObservationFilter& filter = share_.filter();
  const Percentiles cm = ComputePercentiles(t.object_cm), deg = ComputePercentiles(t.object_deg);
  const Percentiles latency = ComputePercentiles(t.latency_ms);
  JsonWriter j;
  j.BeginObject().Key("robot").Int(command_.id).Key("frames").Int(t.frames);
  j.Key("published")
      .Int(share_.published())
      .Key("received")
      .Int(static_cast<long long>(filter.accepted()));
  j.Key("dropped").Int(static_cast<long long>(filter.dropped().Total()));
  j.Key("dropped_by").BeginObject();
  for (int r = 0; r < net::kNumDropReasons; ++r) {
    if (const uint64_t n = filter.dropped().by_reason[r]) {
      j.Key(ToString(static_cast<net::DropReason>(r))).Int(static_cast<long long>(n));
    }
  }
  j.EndObject();
  if (setup_.simulated) j.Key("truth_refused").Int(network_.lockstep->refused());
  if (command_.odom) {
    j.Key("odometry_used").Int(network_.ros2->odometry_used());
    j.Key("odometry_refused").Int(network_.ros2->odometry_refused());
  }
  if (images_) {
    j.Key("images_sent").Int(images_->sent()).Key("images_skipped").Int(images_->skipped());
  }
  j.Key("neighbours").BeginArray();
  for (int id : heard) j.Int(id);
  j.EndArray().Key("object_frames").Int(t.object_frames).Key("caged_frames").Int(t.caged);
  j.Key("object_position_err_cm").BeginObject().Key("median").Number(cm.median);
  j.Key("p95").Number(cm.p95).EndObject();
  j.Key("object_orientation_err_deg").BeginObject().Key("median").Number(deg.median);
  j.Key("p95").Number(deg.p95).EndObject();
  j.Key("frame_to_command_ms").BeginObject().Key("median").Number(latency.median);
  j.Key("p95").Number(latency.p95).EndObject();
  j.Key("stages_ms").BeginObject();
  for (const std::string& name : kStageNames) {
    const auto stage = t.stage_ms.find(name);
    const Percentiles p =
        ComputePercentiles(stage == t.stage_ms.end() ? std::vector<double>{} : stage->second);
    j.Key(name).BeginObject().Key("median").Number(p.median).Key("p95").Number(p.p95);
    j.EndObject();
  }
  j.EndObject().Key("whole_tag_searches").Int(t.whole_tag_searches);
  j.Key("seed_searches").Int(t.seed_searches);
  j.Key("lost").BeginArray();
  for (int id : share_.ever_lost()) j.Int(id);
  j.EndArray().Key("blocked").Int(t.blocked).Key("stopped_for_lost").Int(t.stopped_for_lost);
  // Closure is claimed only on neighbours heard from: the frames stopped
  // because the ring held robots never heard, and those still unheard.
  j.Key("stopped_for_unheard").Int(t.stopped_for_unheard).Key("unheard").BeginArray();
  for (int id : t.unheard) j.Int(id);
  j.EndArray();
  // Frames by where their goal came from ("none": closure held, not carried).
  j.Key("goal").BeginObject();
  for (const auto& [source, n] : t.goals) j.Key(source).Int(n);
  j.EndObject();
  if (command_.fault_drop > 0) j.Key("injected_drops").Int(share_.injected_drops());
  j.Key("modes").BeginObject();
  for (const auto& [mode, n] : t.modes) j.Key(mode).Int(n);
  j.EndObject().Key("stopped").Bool(g_stop.load()).Key("seconds").Number(seconds_).EndObject();
  out << j.str() << "\n";
}

void NodeRun::WriteLine(const std::set<int>& heard, std::ostream& out) {
  const NodeTally& t = tally_;
  const net::ObservationFilter& filter = share_.filter();
  const Percentiles cm = ComputePercentiles(t.object_cm), deg = ComputePercentiles(t.object_deg);
  const Percentiles latency = ComputePercentiles(t.latency_ms);
  out << "robot " << command_.id << ": " << t.frames << " frames, " << share_.published()
      << " published, " << filter.accepted() << " received (" << filter.dropped().BriefReport()
      << "), heard " << heard.size() << " neighbour(s), object in " << t.object_frames
      << " frames (median error " << cm.median << " cm, " << deg.median << " deg), closure in "
      << t.caged;
  if (t.blocked) out << ", held before an obstacle in " << t.blocked;
  if (const auto none = t.goals.find("none"); none != t.goals.end()) {
    out << ", no goal known in " << none->second;
  }
  if (t.stopped_for_unheard) {
    out << ", stopped in " << t.stopped_for_unheard << " with closure found but never heard from";
    for (int id : t.unheard) out << " robot " << id;
    out << " (closure is claimed only on neighbours heard from)";
  }
  out << ", frame to command " << latency.median << " ms median"
      << (g_stop ? ", stopped by a signal" : "") << "\n";
}

// The dataset or simulated source, made once the network is up: a
// dataset's frames are due from --start-ns, by default now.
void OpenNodeSource(const NodeCommand& command, NodeSetup* s, NodeNetwork* n,
                    std::unique_ptr<FrameSource>* source) {
  if (s->dataset) {
    const Nanoseconds start = command.start_ns ? Nanoseconds(*command.start_ns) : WallClockNow();
    FrameReader::Options reader;
    reader.prefetch = 1;  // the next frame decoded while this one is worked on
    *source = MakeDatasetSource(*s->dataset, command.id, start, command.speed, reader);
  } else if (s->simulated) {
    TruthPoll poll = [lockstep = &*n->lockstep]() -> std::optional<TruthInstant> {
      std::optional<net::TruthView> v = lockstep->Poll();
      if (!v) return std::nullopt;
      return TruthInstant{v->stamp, v->object, std::move(v->robots), v->done};
    };
    *source = MakeSimSource(std::move(*s->sim_camera), std::move(poll), WorldTimeout(command));
  }
}

}  // namespace

int RunNode(const NodeCommand& command, std::ostream& out, std::ostream& err) {
  NodeSetup setup;
  if (!ParseNodeFlags(command, &setup, err) || !LoadNodeTeam(command, &setup, err)) {
    return kExitRefused;
  }
  ApplyScenario(command.id, &setup);
  if (!LoadNodeCamera(command, &setup, err)) return kExitRefused;
  std::optional<RobotPipeline> pipeline = CreateNodePipeline(command, &setup, err);
  if (!pipeline) return kExitRefused;
  std::unique_ptr<FrameSource> source;
  // The camera opens only once its files have passed.
  if (setup.live) {
    std::string error;
    source = OpenV4l2Source(setup.spec.path, setup.sensor, &error);
    if (!source) {
      err << "--camera " << command.camera << ": " << error << "\n";
      return kExitRefused;
    }
  }
  NodeNetwork network;
  if (const int status = ConnectNode(command, setup, &network, &source, err); status != kExitOk) {
    return status;
  }
  OpenNodeSource(command, &setup, &network, &source);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // Simulated time starts once the team has met (LockstepRobot::WaitForTeam),
  // bounded by --world-timeout: a teammate never started is the world's to
  // report.
  if (std::string why;
      network.lockstep && !network.lockstep->WaitForTeam(
                              WorldTimeout(command), [] { return !g_stop; }, &why)) {
    err << "robot " << command.id << ": went on after " << command.world_timeout << " s with "
        << why << "\n";
  }
  NodeRun run(command, setup, network, *pipeline, *source, err);
  if (!run.Run()) return kExitFailure;
  run.Summarize(out);
  return run.failed() ? kExitFailure : kExitOk;
}

}  // namespace corral
