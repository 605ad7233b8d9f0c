// `corral node`: one robot on a DDS network. Its camera (for now a recorded
// dataset played at its own timestamps) goes through its own eyes; its
// detections are published on corral/observations, its neighbours' are
// received and checked there, and its own estimator and controller run on
// both, as the robot would on board; its status (mode, margins, closure) and
// velocity command go out on corral/status and corral/cmd_vel.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/eyes.h"
#include "corral/pipeline/replay.h"
#include "json_writer.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using WallClock = std::chrono::system_clock;

Nanoseconds WallNow() {
  return std::chrono::duration_cast<Nanoseconds>(WallClock::now().time_since_epoch());
}

}  // namespace

int RunNode(const NodeCommand& command, std::ostream& out, std::ostream& err) {
  const std::string prefix = "dataset:";
  if (command.camera.rfind(prefix, 0) != 0) {
    err << "--camera " << command.camera
        << ": only dataset:DIR is available yet (sim and v4l2 come with the world and live "
           "cameras)\n";
    return kExitRefused;
  }
  const std::filesystem::path dir = command.camera.substr(prefix.size());
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(dir, &problems);
  if (!dataset) {
    for (const DatasetProblem& p : problems) err << p.Message() << "\n";
    err << dir.string() << ": cannot be opened; `corral dataset check` lists every problem\n";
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
  const std::vector<int> ids = dataset->Robots();
  if (!team.Robot(command.id) || !std::count(ids.begin(), ids.end(), command.id)) {
    err << "--id " << command.id << ": no such robot in " << team_file.string() << " and "
        << dir.string() << "\n";
    return kExitRefused;
  }
  std::string error;
  std::vector<NamedCamera> cameras;
  if (!LoadCamchain(CameraFolder(dir, command.id) / "sensor.yaml", &cameras, &error)) {
    err << error << "\n";
    return kExitRefused;
  }
  std::map<int, Eigen::Isometry3d> mounts;
  for (int id : ids) mounts[id] = dataset->Sensor(id).RobotFromCamera();
  const std::optional<Eyes> eyes =
      Eyes::Create(cameras.front().camera, mounts.at(command.id), &team, command.id, {}, &error);
  if (!eyes) {
    err << error << "\n";
    return kExitRefused;
  }
  TeamEstimator estimator(command.id, MakeTeamModel(team, mounts));
  ClosureController controller(ObjectModel(team.scene.object));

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
  if (!command_writer) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }
  StatusMessage status;
  // Status and command of this frame: mode STOPPED and zero velocity until
  // the object has been estimated.
  auto report = [&](Nanoseconds stamp, uint32_t seq, const ControllerOutput* u) {
    status.Assign(command.id, stamp, seq, u);
    if (!status_writer->Write(status.sample(), &error) ||
        !command_writer->Write(MakeCommand(command.id, stamp, seq, u), &error)) {
      err << "publishing the status: " << error << "\n";
    }
  };
  ObservationFilter::Options filter_options;
  filter_options.team = ids;
  ObservationFilter filter(filter_options);

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // Dataset time runs at `speed` from the start instant: frame k is due at
  // start + (stamp_k - stamp_0) / speed, and so are the neighbours' frames,
  // whose nodes share the start.
  const std::vector<CameraFrame>& frames = dataset->Frames(command.id);
  const Nanoseconds t0 = frames.empty() ? Nanoseconds(0) : frames.front().stamp;
  const Nanoseconds start = command.start_ns ? Nanoseconds(*command.start_ns) : WallNow();
  auto data_now = [&] {
    return t0 + Nanoseconds(static_cast<int64_t>((WallNow() - start).count() * command.speed));
  };
  auto receive = [&] {
    reader->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      if (!info.valid_data || s.robot_id == static_cast<uint32_t>(command.id)) return;
      if (std::optional<FrameDetections> f = filter.Accept(s, data_now())) estimator.Add(*f);
    });
  };
  std::set<int> heard;
  std::vector<double> object_cm, object_deg;
  std::map<Mode, int> modes;
  int frames_done = 0, object_frames = 0, published = 0, caged = 0;
  std::optional<Vec2> goal;
  ObservationsMessage message;
  const auto started = std::chrono::steady_clock::now();
  for (const CameraFrame& f : frames) {
    const Nanoseconds due =
        start + Nanoseconds(static_cast<int64_t>((f.stamp - t0).count() / command.speed));
    while (!g_stop && WallNow() < due) {
      receive();
      std::this_thread::sleep_for(
          std::min<Nanoseconds>(due - WallNow(), std::chrono::milliseconds(5)));
    }
    if (g_stop) break;
    const cv::Mat image = cv::imread(f.image.string(), cv::IMREAD_COLOR);
    FrameDetections own;
    if (image.empty() || !eyes->See(image, f.stamp, &own, &error)) {
      err << f.image.string() << ": " << (image.empty() ? "cannot be read as an image" : error)
          << "\n";
      return kExitFailure;
    }
    if (!message.Assign(own, static_cast<uint32_t>(frames_done), &error) ||
        !writer->Write(message.sample(), &error)) {
      err << "publishing " << f.image.string() << ": " << error << "\n";
    } else {
      ++published;
    }
    receive();
    estimator.Add(own);
    const TeamEstimate estimate = estimator.Solve(f.stamp);
    for (const NeighbourEstimate& n : estimate.neighbours) heard.insert(n.estimate.robot.id);
    if (std::optional<Vec2> g = GoalInRobotFrame(own, mounts.at(command.id))) goal = g;
    ++frames_done;
    if (!estimate.object) {
      report(f.stamp, static_cast<uint32_t>(frames_done), nullptr);
      continue;
    }
    ControllerInput in;
    in.now = f.stamp;
    in.self.robot = {command.id, Pose2(), estimator.model().robots.at(command.id).footprint};
    in.self.stamp = f.stamp;
    in.others = estimate.Others();
    in.object = *estimate.object;
    in.goal = goal.value_or(in.object.position);
    const ControllerOutput u = controller.Step(in);
    report(f.stamp, static_cast<uint32_t>(frames_done), &u);
    ++modes[u.mode];
    caged += u.closure_achieved;
    if (!estimate.object_fresh) continue;
    ++object_frames;
    const auto self = dataset->GroundTruthAt("robot" + std::to_string(command.id), f.stamp);
    const auto object = dataset->GroundTruthAt("object", f.stamp);
    if (self && object) {
      const Pose2 t = self->Inverse() * *object;
      object_cm.push_back(100 * (estimate.object->position - t.t).norm());
      object_deg.push_back(std::abs(WrapAngle(estimate.object->theta - t.theta)) * 180 /
                           std::numbers::pi);
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const Percentiles cm = ComputePercentiles(object_cm), deg = ComputePercentiles(object_deg);
  if (command.json) {
    JsonWriter j;
    j.BeginObject().Key("robot").Int(command.id).Key("frames").Int(frames_done);
    j.Key("published")
        .Int(published)
        .Key("received")
        .Int(static_cast<long long>(filter.accepted()));
    j.Key("dropped").Int(static_cast<long long>(filter.dropped().Total()));
    j.Key("neighbours").BeginArray();
    for (int id : heard) j.Int(id);
    j.EndArray().Key("object_frames").Int(object_frames).Key("caged_frames").Int(caged);
    j.Key("object_position_err_cm").BeginObject().Key("median").Number(cm.median);
    j.Key("p95").Number(cm.p95).EndObject();
    j.Key("object_orientation_err_deg").BeginObject().Key("median").Number(deg.median);
    j.Key("p95").Number(deg.p95).EndObject();
    j.Key("modes").BeginObject();
    for (const auto& [mode, n] : modes) j.Key(ToString(mode)).Int(n);
    j.EndObject().Key("stopped").Bool(g_stop.load()).Key("seconds").Number(seconds).EndObject();
    out << j.str() << "\n";
  } else {
    out << "robot " << command.id << ": " << frames_done << " frames, " << published
        << " published, " << filter.accepted() << " received (" << filter.dropped().BriefReport()
        << "), heard " << heard.size() << " neighbour(s), object in " << object_frames
        << " frames (median error " << cm.median << " cm, " << deg.median << " deg), closure in "
        << caged << (g_stop ? ", stopped by a signal" : "") << "\n";
  }
  return kExitOk;
}

}  // namespace corral
