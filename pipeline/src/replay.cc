// The replay of a recorded dataset: perception, sharing, estimation, the
// closure test and the controller per robot, scored against ground truth.
#include "corral/pipeline/replay.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "corral/base/check.h"
#include "corral/base/cpu_time.h"
#include "corral/control/oracle.h"
#include "corral/datasets/frame_reader.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/robot_pipeline.h"
#include "corral/sim/world.h"

namespace corral {
namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// The raw samples behind one ReplayScore.
struct Samples {
  std::vector<double> position_cm, orientation_deg, object_position_cm, object_orientation_deg;
  int frames = 0, object_frames = 0, covered = 0, nees_count = 0, truth_frames = 0, agree = 0,
      false_caged = 0, caged = 0;
  double nees_sum = 0, seconds = 0;

  void Append(const Samples& s) {
    auto append = [](std::vector<double>* to, const std::vector<double>& from) {
      to->insert(to->end(), from.begin(), from.end());
    };
    append(&position_cm, s.position_cm);
    append(&orientation_deg, s.orientation_deg);
    append(&object_position_cm, s.object_position_cm);
    append(&object_orientation_deg, s.object_orientation_deg);
    frames += s.frames;
    object_frames += s.object_frames;
    covered += s.covered;
    nees_count += s.nees_count;
    truth_frames += s.truth_frames;
    agree += s.agree;
    false_caged += s.false_caged;
    caged += s.caged;
    nees_sum += s.nees_sum;
    seconds += s.seconds;
  }

  ReplayScore Score(int robot) const {
    ReplayScore r;
    r.robot = robot;
    r.frames = frames;
    r.position_err_cm = ComputePercentiles(position_cm);
    r.orientation_err_deg = ComputePercentiles(orientation_deg);
    r.object_position_err_cm = ComputePercentiles(object_position_cm);
    r.object_orientation_err_deg = ComputePercentiles(object_orientation_deg);
    r.object_frames = object_frames;
    r.bound_coverage = object_frames ? static_cast<double>(covered) / object_frames : NAN;
    r.object_nees = nees_count ? nees_sum / nees_count : NAN;
    r.closure_agreement = truth_frames ? static_cast<double>(agree) / truth_frames : NAN;
    r.false_caged = false_caged;
    r.caged_frames = caged;
    r.seconds = seconds;
    r.fps = seconds > 0 ? frames / seconds : NAN;
    return r;
  }
};

std::string Entity(int robot) { return "robot" + std::to_string(robot); }

std::string Seconds(Nanoseconds t) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f", ToSeconds(t));
  return text;
}

// The checks on the recording before it is run: nothing, with the reason,
// when the robots' recordings share no instant; else the warnings.
bool CheckConsistency(const Dataset& dataset, const Team& team, const ReplayOptions& options,
                      std::vector<std::string>* warnings, std::string* error) {
  const std::vector<int> ids = dataset.Robots();
  auto data_csv = [&](int id) { return (CameraFolder(dataset.dir(), id) / "data.csv").string(); };
  // The robots' spans, robot by robot.
  std::map<int, std::pair<Nanoseconds, Nanoseconds>> spans;
  for (int id : ids) {
    const std::vector<CameraFrame>& f = dataset.Frames(id);
    if (!f.empty()) spans[id] = {f.front().stamp, f.back().stamp};
  }
  const Nanoseconds skew = FromSeconds(options.clock_skew_warning);
  for (auto a = spans.begin(); a != spans.end(); ++a) {
    for (auto b = std::next(a); b != spans.end(); ++b) {
      const auto& [a_first, a_last] = a->second;
      const auto& [b_first, b_last] = b->second;
      const std::string both = data_csv(b->first) + ": stamps " + Seconds(b_first) + " to " +
                               Seconds(b_last) + " s, robot " + std::to_string(a->first) + "'s " +
                               Seconds(a_first) + " to " + Seconds(a_last) + " s";
      if (a_first > b_last || b_first > a_last) {
        *error = both +
                 ": the recordings do not overlap (are the robots' clocks apart?): no instant "
                 "to score them together at";
        return false;
      }
      if (std::abs((a_first - b_first).count()) > skew.count() ||
          std::abs((a_last - b_last).count()) > skew.count()) {
        warnings->push_back(both + ": they start or end more than " + Seconds(skew) +
                            " s apart: the robots' clocks may disagree");
      }
    }
  }
  for (int id : ids) {
    const Eigen::Vector3d axis = dataset.Sensor(id).RobotFromCamera().linear().col(2);
    if (axis.z() > 0) {
      char text[160];
      std::snprintf(text, sizeof(text),
                    ": T_BS: the camera looks up (its optical axis has z = %.2f in the robot "
                    "frame, z up): the floor, the object and the robots are behind it",
                    axis.z());
      warnings->push_back((CameraFolder(dataset.dir(), id) / "sensor.yaml").string() + text);
    }
  }
  if (dataset.GroundTruth().empty()) return true;
  const std::string truth_csv = (dataset.dir() / "groundtruth.csv").string();
  // The stamps of each entity's rows.
  std::map<std::string, std::vector<Nanoseconds>> rows;
  for (const GroundTruthSample& g : dataset.GroundTruth()) rows[g.entity].push_back(g.stamp);
  std::vector<std::string> entities = {"object"};
  for (const Robot& r : team.scene.robots) entities.push_back(Entity(r.id));
  // The shortest frame period of any robot: truth sampled sparser than it
  // is interpolated between its rows at the frames in between.
  double frame_period = 0;
  for (int id : ids) {
    const std::vector<CameraFrame>& f = dataset.Frames(id);
    if (f.size() < 2) continue;
    const double period = ToSeconds(f.back().stamp - f.front().stamp) / (f.size() - 1);
    if (frame_period == 0 || period < frame_period) frame_period = period;
  }
  for (const std::string& entity : entities) {
    const auto found = rows.find(entity);
    if (found == rows.end()) {
      warnings->push_back(truth_csv + ": no rows for " + entity + ", which " +
                          (entity == "object" ? "the team file has" : "is in the team file") +
                          ": its errors and the oracle's verdict are not scored");
      continue;
    }
    const std::vector<Nanoseconds>& t = found->second;
    if (t.size() < 2 || frame_period == 0) continue;
    const double period = ToSeconds(t.back() - t.front()) / (t.size() - 1);
    if (period > 1.5 * frame_period) {
      char text[160];
      std::snprintf(text, sizeof(text),
                    ": %s sampled every %.3f s, the frames every %.3f s: its truth at most "
                    "frames is interpolated",
                    entity.c_str(), period, frame_period);
      warnings->push_back(truth_csv + text);
    }
  }
  return true;
}

}  // namespace

bool ReplayOptions::IsValid(std::string* error) const {
  if (!(share_delay >= 0) || !std::isfinite(share_delay)) {
    *error = "share_delay: must be a finite delay >= 0 [s]";
    return false;
  }
  if (!(bound_k > 0) || !std::isfinite(bound_k)) {
    *error = "bound_k: must be positive";
    return false;
  }
  if (!(clock_skew_warning >= 0) || !std::isfinite(clock_skew_warning)) {
    *error = "clock_skew_warning: must be a finite time >= 0 [s]";
    return false;
  }
  if (!(contact_tolerance >= 0)) {
    *error = "contact_tolerance: must be >= 0 [m]";
    return false;
  }
  return frames.IsValid(error) && estimator.IsValid(error) && controller.IsValid(error);
}

namespace {

// Every recorded robot's pipeline, built as Replay runs it; the robots it
// scores in *scored. Nothing, with the reason, when the options, the
// recording's consistency, a camera file or a detector refuse.
std::optional<std::map<int, RobotPipeline>> BuildPipelines(const Dataset& dataset, const Team& team,
                                                           const ReplayOptions& options,
                                                           std::vector<int>* scored,
                                                           std::vector<std::string>* warnings,
                                                           std::string* error) {
  if (!options.IsValid(error)) return std::nullopt;
  if (!CheckConsistency(dataset, team, options, warnings, error)) return std::nullopt;
  const std::vector<int> ids = dataset.Robots();
  RobotPipelineOptions robot;
  robot.team = team;
  robot.eyes = options.eyes;
  robot.estimator = options.estimator;
  robot.controller = options.controller;
  robot.share_delay = options.share_delay;
  std::map<int, Camera> cameras;
  for (int id : ids) {
    if (!team.Robot(id)) {
      *error = (dataset.dir() / "team.yaml").string() + ": robots: no robot " + std::to_string(id) +
               ", which the dataset records";
      return std::nullopt;
    }
    const std::filesystem::path sensor = CameraFolder(dataset.dir(), id) / "sensor.yaml";
    std::vector<NamedCamera> chain;
    if (!LoadCamchain(sensor, &chain, error)) return std::nullopt;
    cameras.emplace(id, chain.front().camera);
    robot.mounts[id] = dataset.Sensor(id).RobotFromCamera();
  }
  *scored = options.robots.empty() ? ids : options.robots;
  for (int id : *scored) {
    if (!std::count(ids.begin(), ids.end(), id)) {
      *error = dataset.dir().string() + ": has no recording of robot " + std::to_string(id);
      return std::nullopt;
    }
  }
  // Every recorded robot sees; the scored ones also solve and control.
  std::vector<RobotPipelineOptions> each(ids.size(), robot);
  for (size_t k = 0; k < ids.size(); ++k) {
    each[k].id = ids[k];
    each[k].camera = cameras.at(ids[k]);
    if (!each[k].IsValid(error)) {
      *error = dataset.dir().string() + ": robot " + std::to_string(ids[k]) + ": " + *error;
      return std::nullopt;
    }
  }
  // Built side by side, as many at once as there are cores: each from its
  // own options, so the pipelines do not depend on the order (the
  // detectors' tables are most of the setup's time).
  std::vector<std::optional<RobotPipeline>> built(ids.size());
  std::vector<std::string> errors(ids.size());
  std::atomic<size_t> next{0};
  const auto build = [&] {
    for (size_t k = next++; k < ids.size(); k = next++) {
      built[k] = RobotPipeline::Create(each[k], &errors[k]);
    }
  };
  std::vector<std::thread> helpers;
  const size_t threads =
      std::min<size_t>(std::max(std::thread::hardware_concurrency(), 1u), ids.size());
  for (size_t t = 1; t < threads; ++t) helpers.emplace_back(build);
  build();
  for (std::thread& t : helpers) t.join();
  std::map<int, RobotPipeline> robots;
  for (size_t k = 0; k < ids.size(); ++k) {
    if (!built[k]) {
      *error = (CameraFolder(dataset.dir(), ids[k]) / "sensor.yaml").string() + ": " + errors[k];
      return std::nullopt;
    }
    robots.emplace(ids[k], *std::move(built[k]));
  }
  return robots;
}

}  // namespace

bool CanReplay(const Dataset& dataset, const Team& team, const ReplayOptions& options,
               std::vector<std::string>* warnings, std::string* error) {
  std::vector<int> scored;
  return BuildPipelines(dataset, team, options, &scored, warnings, error).has_value();
}

std::optional<ReplayReport> Replay(const Dataset& dataset, const Team& team,
                                   const ReplayOptions& options,
                                   const std::function<void(size_t, size_t)>& progress,
                                   std::string* error) {
  ReplayReport report;
  std::vector<int> scored;
  const Clock::time_point setup = Clock::now();
  std::optional<std::map<int, RobotPipeline>> built =
      BuildPipelines(dataset, team, options, &scored, &report.warnings, error);
  if (!built) return std::nullopt;
  report.setup_s = Elapsed(setup);
  std::map<int, RobotPipeline>& robots = *built;
  const std::set<int> stepping(scored.begin(), scored.end());
  const ObjectModel object_model(team.scene.object);
  // The oracle's robots: ground-truth poses filled in per instant.
  std::vector<Robot> truth = team.scene.robots;

  std::vector<CameraFrame> frames;
  for (Dataset::Stream s = dataset.MergedFrames(); auto f = s.Next();) frames.push_back(*f);
  std::map<int, Samples> samples;
  std::set<int> team_tags, foreign_tags;
  for (const ObjectTag& t : ObjectTags(team)) team_tags.insert(t.id);
  const Clock::time_point start = Clock::now();
  const double cpu_start = ThreadCpuSeconds();
  // Decoded ahead (options.frames.prefetch) in the order they are processed;
  // started with the clock.
  FrameReader reader(frames, options.frames);
  // The robots' modes as their statuses would say them, heard at the next
  // instant (a live node's corral/status).
  TeammateModes teammate_modes;
  size_t done = 0;
  for (size_t begin = 0; begin < frames.size();) {
    // One instant: every frame of this stamp is seen before anyone solves.
    size_t end = begin;
    while (end < frames.size() && frames[end].stamp == frames[begin].stamp) ++end;
    const Nanoseconds now = frames[begin].stamp;
    std::map<int, FrameDetections> seen;
    std::map<int, cv::Mat> images;
    for (size_t k = begin; k < end; ++k) {
      const CameraFrame& f = frames[k];
      const Clock::time_point t0 = Clock::now();
      const double cpu_read = ThreadCpuSeconds();
      std::optional<DecodedFrame> decoded = reader.Next();
      const double cpu_seen = ThreadCpuSeconds();
      report.read_cpu_s += cpu_seen - cpu_read;
      CORRAL_CHECK(decoded && decoded->frame.image == f.image, "the reader's frames are in order");
      if (!decoded->error.empty()) {
        *error = decoded->error;
        return std::nullopt;
      }
      cv::Mat image = std::move(decoded->image);
      FrameDetections d;
      RobotPipeline& observer = robots.at(f.robot);
      if (!observer.See(image, f.stamp, &d, error)) {
        *error = f.image.string() + ": " + *error;
        return std::nullopt;
      }
      report.perception_cpu_s += ThreadCpuSeconds() - cpu_seen;
      if (const AsyncTagDetector* async = observer.eyes().async_tag_detector()) {
        report.whole_tag_searches += async->last_frame().started;
      } else {
        report.whole_tag_searches += observer.eyes().tag_detector().last_frame().full_scan;
      }
      if (stepping.count(f.robot)) samples[f.robot].seconds += Elapsed(t0);
      for (const Detection& detection : d.detections) {
        if (detection.kind == Detection::Kind::kTag && !team_tags.count(detection.target)) {
          foreign_tags.insert(detection.target);
        }
      }
      for (int id : stepping) {
        if (id != f.robot) robots.at(id).Receive(d);
      }
      if (options.keep_steps) images[f.robot] = std::move(image);
      seen[f.robot] = std::move(d);
    }
    // The oracle on ground truth at this instant.
    std::optional<Pose2> object_truth = dataset.GroundTruthAt("object", now);
    bool truth_ok = object_truth.has_value();
    for (size_t i = 0; i < truth.size() && truth_ok; ++i) {
      const std::optional<Pose2> p = dataset.GroundTruthAt(Entity(truth[i].id), now);
      truth_ok = p.has_value();
      if (p) truth[i].pose = *p;
    }
    const bool oracle_caged =
        truth_ok &&
        OracleCagedInContact(object_model, *object_truth, truth, options.contact_tolerance).caged;
    for (int id : stepping) {
      const auto own = seen.find(id);
      if (own == seen.end()) continue;  // solved at its own frames only
      const Clock::time_point t0 = Clock::now();
      const double cpu_solve = ThreadCpuSeconds();
      // Statuses of earlier instants only, so not those of the teammates
      // stepped before this robot at `now`.
      robots.at(id).SetEnclosing(teammate_modes.Enclosing(now, id));
      RobotStep robot_step = robots.at(id).Step(now, own->second);
      teammate_modes.Observe(id, now,
                             robot_step.control && robot_step.control->mode == Mode::kEnclose);
      ReplayStep step;
      step.robot = id;
      step.stamp = now;
      step.estimate = std::move(robot_step.estimate);
      step.control = robot_step.control;
      step.goal = robot_step.goal;
      step.goal_source = robot_step.goal_source;
      step.enclosing = std::move(robot_step.enclosing);
      report.estimation_cpu_s += ThreadCpuSeconds() - cpu_solve;
      Samples& s = samples[id];
      s.seconds += Elapsed(t0);
      ++s.frames;
      const std::optional<Pose2> self_truth = dataset.GroundTruthAt(Entity(id), now);
      step.has_truth = truth_ok && self_truth;
      step.oracle_caged = oracle_caged;
      step.world_from_robot = self_truth;
      if (self_truth) {
        const Pose2 robot_from_world = self_truth->Inverse();
        for (const NeighbourEstimate& n : step.estimate.neighbours) {
          const std::optional<Pose2> w = dataset.GroundTruthAt(Entity(n.estimate.robot.id), now);
          if (!w) continue;
          const Pose2 t = robot_from_world * *w;
          s.position_cm.push_back(100 * (n.estimate.robot.pose.t - t.t).norm());
          if (n.heading_observed) {
            s.orientation_deg.push_back(std::abs(WrapAngle(n.estimate.robot.pose.theta - t.theta)) *
                                        180 / std::numbers::pi);
          }
        }
        if (step.estimate.object && step.estimate.object_fresh && object_truth) {
          const ObjectEstimate& o = *step.estimate.object;
          const Pose2 t = robot_from_world * *object_truth;
          const Eigen::Vector3d e(o.position.x() - t.t.x(), o.position.y() - t.t.y(),
                                  WrapAngle(o.theta - t.theta));
          step.object_error = e;
          s.position_cm.push_back(100 * e.head<2>().norm());
          s.object_position_cm.push_back(100 * e.head<2>().norm());
          s.orientation_deg.push_back(std::abs(e.z()) * 180 / std::numbers::pi);
          s.object_orientation_deg.push_back(std::abs(e.z()) * 180 / std::numbers::pi);
          ++s.object_frames;
          if (std::abs(e.z()) <= options.bound_k * o.sigma_theta) ++s.covered;
          const Eigen::LDLT<Eigen::Matrix3d> ldlt(step.estimate.object_covariance);
          if (ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.vectorD().minCoeff() > 0) {
            s.nees_sum += e.dot(ldlt.solve(e));
            ++s.nees_count;
          }
        }
      }
      const bool caged = step.control && step.control->closure_achieved;
      s.caged += caged;
      if (step.has_truth) {
        ++s.truth_frames;
        s.agree += caged == oracle_caged;
        s.false_caged += caged && !oracle_caged;
      }
      if (options.keep_steps) {
        step.detections = own->second;
        step.image = images[id];
        report.steps.push_back(std::move(step));
      }
    }
    done = end;
    if (progress) progress(done, frames.size());
    begin = end;
  }
  const double wall = Elapsed(start);
  if (!foreign_tags.empty()) {
    std::string list;
    for (int id : foreign_tags) list += (list.empty() ? "" : ", ") + std::to_string(id);
    report.warnings.push_back((dataset.dir() / "team.yaml").string() +
                              ": object.tags.ids: tags seen with ids it does not have (" + list +
                              "): they were left out of the estimates");
  }
  report.cpu_s = ThreadCpuSeconds() - cpu_start;
  report.decode_cpu_s = reader.thread_cpu_seconds();
  Samples all;
  for (int id : scored) {
    report.robots.push_back(samples[id].Score(id));
    all.Append(samples[id]);
  }
  report.summary = all.Score(-1);
  report.summary.seconds = wall;
  report.summary.fps = wall > 0 ? all.frames / wall : NAN;
  const DatasetSummary summary = Summarize(dataset);
  // The span of the stamps plus one frame period: the time recorded.
  const double period = !summary.robots.empty() && summary.robots[0].rate_hz > 0
                            ? 1.0 / summary.robots[0].rate_hz
                            : 0.0;
  report.duration_s = summary.duration_s + period;
  report.realtime_factor = wall > 0 ? report.duration_s / wall : NAN;
  report.cpu_realtime_factor = report.cpu_s > 0 ? report.duration_s / report.cpu_s : NAN;
  return report;
}

}  // namespace corral
