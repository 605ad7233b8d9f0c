// The seed search (seed.h) against ReferenceSeed, the search as it was before
// it was made cheaper, on random synthetic teams: the seeds, and so
// every estimate, must be bit for bit the same.
#include "seed.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "corral/estimation/synthetic.h"
#include "estimation/team_model.h"

namespace corral {
namespace {

namespace ei = estimation_internal;
using ei::Bearing;
using ei::PoseVec;
using ei::View;

// The reference: estimator.cc's seed search at commit 28c0171, unchanged.
struct Frame2 {
  double x = 0, y = 0, c = 1, s = 0;
  Frame2() = default;
  explicit Frame2(const PoseVec& p) : x(p.x()), y(p.y()), c(std::cos(p.z())), s(std::sin(p.z())) {}
};

double Agreement(const View& v, const Frame2& robot_i_from_observer,
                 const Frame2& robot_i_from_target, double distance) {
  const Frame2& o = robot_i_from_observer;
  const Frame2& t = robot_i_from_target;
  // observer_from_target.
  const double c = o.c * t.c + o.s * t.s, s = o.c * t.s - o.s * t.c;
  const double dx = t.x - o.x, dy = t.y - o.y;
  const double tx = o.c * dx + o.s * dy, ty = -o.s * dx + o.c * dy;
  double sum = 0;
  for (int k = 0; k < v.count; ++k) {
    const Eigen::Vector3d& p = v.point[k];
    const Eigen::Vector3d to =
        Eigen::Vector3d(c * p.x() - s * p.y() + tx, s * p.x() + c * p.y() + ty, p.z()) - v.origin;
    const double along = to.dot(v.direction[k]);
    const double miss2 = (to - along * v.direction[k]).squaredNorm() / (distance * distance);
    if (!(along > 0) || !(miss2 <= 1)) return 0;
    sum += 1 - miss2;
  }
  return sum / v.count;
}

ei::Placement ReferenceSeed(int self_id, const TeamModel& model, const std::vector<View>& views,
                            const EstimatorOptions& options, const TeamEstimate* previous) {
  const double dist = options.consensus_distance;
  ei::Placement state;
  auto full_pose = [&](int robot) -> std::optional<PoseVec> {
    if (robot == self_id) return PoseVec::Zero();
    if (!state.heading_free.count(robot)) return std::nullopt;
    return state.robots.at(robot);
  };
  auto position = [&](int robot) -> std::optional<Eigen::Vector2d> {
    if (robot == self_id) return Eigen::Vector2d::Zero();
    const auto it = state.robots.find(robot);
    if (it == state.robots.end()) return std::nullopt;
    return it->second.head<2>();
  };
  // The placed entities' frames, kept in step with `state` (refresh()).
  std::map<int, Frame2> frames{{self_id, Frame2()}};
  std::optional<Frame2> object_frame;
  auto refresh = [&] {
    frames = {{self_id, Frame2()}};
    for (const auto& [k, p] : state.robots) frames[k] = Frame2(p);
    object_frame.reset();
    if (state.object) object_frame = Frame2(*state.object);
  };
  auto full_frame = [&](int robot) -> const Frame2* {
    if (robot != self_id && !state.heading_free.count(robot)) return nullptr;
    return &frames.at(robot);
  };
  // A collar is on its robot's axis: any placed robot's frame will do.
  auto placed_frame = [&](int robot) -> const Frame2* {
    const auto it = frames.find(robot);
    return it == frames.end() ? nullptr : &it->second;
  };
  // The views linking each robot to the others.
  std::map<int, std::vector<const View*>> linking;
  for (const View& v : views) {
    linking[v.b().observer].push_back(&v);
    if (v.b().kind == Detection::Kind::kCollar) linking[v.b().target].push_back(&v);
  }
  auto robot_score = [&](int k, const PoseVec& pose, bool full) {
    const Frame2 frame(pose);
    double score = 0;
    for (const View* v : linking[k]) {
      const Bearing& b = v->b();
      if (b.observer == k) {
        if (!full) continue;
        const Frame2* t = b.kind == Detection::Kind::kTag
                              ? (object_frame ? &*object_frame : nullptr)
                              : placed_frame(b.target);
        if (t) score += Agreement(*v, frame, *t, dist);
      } else if (const Frame2* o = full_frame(b.observer)) {
        score += Agreement(*v, *o, frame, dist);
      }
    }
    return score;
  };
  auto object_score = [&](const PoseVec& pose) {
    const Frame2 frame(pose);
    double score = 0;
    for (const View& v : views) {
      if (v.b().kind != Detection::Kind::kTag) continue;
      if (const Frame2* o = full_frame(v.b().observer)) score += Agreement(v, *o, frame, dist);
    }
    return score;
  };
  // Candidates of robot k: (pose, full).
  auto robot_candidates = [&](int k) {
    std::vector<Eigen::Vector2d> positions;
    std::vector<std::pair<PoseVec, bool>> out;
    if (const auto p = position(k)) positions.push_back(*p);
    for (const View& v : views) {
      const Bearing& b = v.b();
      if (b.kind == Detection::Kind::kCollar && b.target == k && v.collar) {
        const auto o = full_pose(b.observer);
        if (!o) continue;
        positions.push_back(ei::Compose(*o, PoseVec(v.collar->x(), v.collar->y(), 0)).head<2>());
        for (const View& w : views) {
          if (w.b().observer != k || w.b().target != b.observer || !w.collar) continue;
          // The heading that turns k's view of o onto the direction k -> o.
          const double theta = WrapAngle(std::atan2(-v.collar->y(), -v.collar->x()) -
                                         std::atan2(w.collar->y(), w.collar->x()));
          out.push_back({ei::Compose(*o, PoseVec(v.collar->x(), v.collar->y(), theta)), true});
        }
      } else if (b.observer == k && v.observer_from_object && state.object) {
        out.push_back({ei::Compose(*state.object, ei::Inverse(*v.observer_from_object)), true});
      }
    }
    double held = 0;  // an unobserved heading: the current or the previous one
    if (const auto it = state.robots.find(k); it != state.robots.end()) {
      held = it->second.z();
    } else if (previous) {
      if (const NeighbourEstimate* n = previous->Find(k)) held = n->estimate.robot.pose.theta;
    }
    for (const Eigen::Vector2d& p : positions) {
      out.push_back({PoseVec(p.x(), p.y(), held), false});
      for (const View& v : views) {
        if (v.b().observer != k) continue;
        std::optional<Eigen::Vector2d> in_k, in_i;
        if (v.observer_from_object && state.object) {
          in_k = v.observer_from_object->head<2>();
          in_i = state.object->head<2>();
        } else if (v.collar) {
          in_k = *v.collar;
          in_i = position(v.b().target);
        }
        if (!in_k || !in_i || in_k->norm() < 0.05 || (*in_i - p).norm() < 0.05) continue;
        const Eigen::Vector2d to = *in_i - p;
        out.push_back(
            {PoseVec(p.x(), p.y(),
                     WrapAngle(std::atan2(to.y(), to.x()) - std::atan2(in_k->y(), in_k->x()))),
             true});
      }
    }
    return out;
  };

  constexpr double kMinGain = 1e-9;
  struct Move {
    double gain = 0;
    bool full = false;
    bool is_object = false;
    int robot = 0;
    PoseVec pose = PoseVec::Zero();
  };
  // Every move that raises the agreement, from the current state.
  auto moves = [&] {
    std::vector<Move> out;
    const double object_now = state.object ? object_score(*state.object) : 0;
    for (const View& v : views) {
      if (!v.observer_from_object) continue;
      if (const auto o = full_pose(v.b().observer)) {
        const PoseVec c = ei::Compose(*o, *v.observer_from_object);
        const double gain = object_score(c) - object_now;
        if (gain > kMinGain) out.push_back({gain, true, true, 0, c});
      }
    }
    for (const auto& [k, model_robot] : model.robots) {
      if (k == self_id) continue;
      const auto it = state.robots.find(k);
      const bool was_full = state.heading_free.count(k) > 0;
      const double now = it == state.robots.end() ? 0 : robot_score(k, it->second, was_full);
      for (const auto& [c, f] : robot_candidates(k)) {
        const double gain = robot_score(k, c, f) - now;
        if (gain > kMinGain) out.push_back({gain, f, false, k, c});
      }
    }
    // The largest gain first; ties to full poses, then to the order found.
    std::stable_sort(out.begin(), out.end(), [](const Move& x, const Move& y) {
      return x.gain != y.gain ? x.gain > y.gain : x.full > y.full;
    });
    return out;
  };
  auto apply = [&](const Move& m) {
    if (m.is_object) {
      state.object = m.pose;
    } else {
      state.robots[m.robot] = m.pose;
      if (m.full) {
        state.heading_free.insert(m.robot);
      } else {
        state.heading_free.erase(m.robot);
      }
    }
    refresh();
  };
  // Steepest ascent; each move raises the total, so it ends.
  auto climb = [&] {
    for (size_t step = 0; step < 4 * (model.robots.size() + 1); ++step) {
      const std::vector<Move> m = moves();
      if (m.empty()) break;
      apply(m.front());
    }
  };
  // The agreement of the state (each detection counted from both ends), and
  // whether every detection agrees.
  auto total = [&](bool* all_agree) {
    double sum = state.object ? object_score(*state.object) : 0;
    for (const auto& [k, p] : state.robots) sum += robot_score(k, p, state.heading_free.count(k));
    *all_agree = true;
    for (const View& v : views) {
      const Frame2* o = full_frame(v.b().observer);
      const Frame2* t = v.b().kind == Detection::Kind::kTag
                            ? (object_frame ? &*object_frame : nullptr)
                            : placed_frame(v.b().target);
      if (!o || !t || Agreement(v, *o, *t, dist) <= 0) *all_agree = false;
    }
    return sum;
  };

  // A wrong first placement can steer every later one into a wrong but
  // self-consistent configuration, so the climb starts from each of the
  // first moves in turn and keeps the end with the most agreement; an end
  // every detection agrees with cannot be beaten by a count.
  const std::vector<Move> first = moves();
  ei::Placement best;
  double best_total = -1;
  for (size_t k = 0; k < first.size() && k < static_cast<size_t>(options.max_seeds); ++k) {
    state = ei::Placement();
    refresh();
    apply(first[k]);
    climb();
    bool all_agree = false;
    const double t = total(&all_agree);
    if (t > best_total) {
      best_total = t;
      best = state;
    }
    if (all_agree) break;
  }
  return best;
}

using estimation_test::MakeModel;

// Robots at 0.5-1.5 m around the object, random headings and velocities.
TeamTruth MakeTruth(int robots, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  TeamTruth truth;
  truth.world_from_object = Pose2(0.4 * u(*rng) - 0.2, 0.4 * u(*rng) - 0.2, 6 * u(*rng) - 3);
  auto velocity = [&] {
    const double heading = 2 * M_PI * u(*rng);
    return Eigen::Vector3d(0.3 * std::cos(heading), 0.3 * std::sin(heading), u(*rng) - 0.5);
  };
  for (int id = 1; id <= robots; ++id) {
    const double angle = 2 * M_PI * (id - 1) / robots + 0.8 * (u(*rng) - 0.5);
    const double r = 0.5 + u(*rng);
    truth.world_from_robot[id] = Pose2(
        truth.world_from_object->t + r * Vec2(std::cos(angle), std::sin(angle)), 6 * u(*rng) - 3);
    truth.robot_velocity[id] = velocity();
  }
  truth.object_velocity = velocity();
  return truth;
}

// Wrong detections: a collar given another robot's id, a bearing turned by
// up to 0.5 rad, a detection dropped.
void Corrupt(const TeamModel& model, double rate, std::vector<FrameDetections>* frames,
             std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  for (FrameDetections& f : *frames) {
    for (size_t k = 0; k < f.detections.size();) {
      Detection& d = f.detections[k];
      if (u(*rng) < rate) {
        f.detections.erase(f.detections.begin() + k);
        continue;
      }
      if (d.kind == Detection::Kind::kCollar && u(*rng) < rate) {
        d.target = 1 + static_cast<int>(u(*rng) * model.robots.size()) % model.robots.size();
        if (d.target == f.observer) d.target = d.target % model.robots.size() + 1;
      }
      for (Eigen::Vector3d& b : d.bearings) {
        if (u(*rng) < rate) {
          const Eigen::Vector3d axis = Eigen::Vector3d(u(*rng), u(*rng), u(*rng)).normalized();
          b = Eigen::AngleAxisd(0.5 * u(*rng), axis) * b;
        }
      }
      ++k;
    }
  }
}

bool Same(const PoseVec& a, const PoseVec& b) {
  return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
}

// The seed the search and the reference find from `frames`, compared bit for
// bit; *robots and *objects count what the reference placed.
void ExpectSameSeeds(int self, const TeamModel& model, const std::vector<FrameDetections>& frames,
                     Nanoseconds now, const EstimatorOptions& options, const TeamEstimate* previous,
                     const std::string& trial, int* robots, int* objects) {
  EstimatorSummary summary;
  const std::vector<Bearing> bearings = ei::SelectBearings(model, frames, now, options, &summary);
  std::vector<Bearing> newest;
  std::copy_if(bearings.begin(), bearings.end(), std::back_inserter(newest),
               [](const Bearing& b) { return b.newest; });
  const std::vector<View> views = ei::LocalViews(model, newest);
  const ei::Placement want = ReferenceSeed(self, model, views, options, previous);
  const ei::Placement got = ei::Seed(self, model, views, options, previous);

  ASSERT_EQ(got.robots.size(), want.robots.size()) << trial;
  for (const auto& [k, pose] : want.robots) {
    ASSERT_TRUE(got.robots.count(k)) << trial << " robot " << k;
    EXPECT_TRUE(Same(got.robots.at(k), pose))
        << trial << " robot " << k << ": " << got.robots.at(k).transpose() << " vs "
        << pose.transpose();
  }
  EXPECT_EQ(got.heading_free, want.heading_free) << trial;
  ASSERT_EQ(got.object.has_value(), want.object.has_value()) << trial;
  if (want.object) {
    EXPECT_TRUE(Same(*got.object, *want.object))
        << trial << ": " << got.object->transpose() << " vs " << want.object->transpose();
  }
  *robots += static_cast<int>(want.robots.size());
  *objects += want.object.has_value();
}

// 2000 teams of 2-5 robots around a 3- to 6-sided object, some moving with
// late frames, noise from none to 0.02 rad, some detections wrong, out of
// range or dropped, with and without a previous estimate (held headings),
// several consensus distances and seed counts.
TEST(Seed, SameAsTheReferenceBitForBit) {
  std::mt19937_64 rng(7), noise_rng(8);
  std::uniform_real_distribution<double> u(0, 1);
  int placed_robots = 0, placed_objects = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int robots = 2 + trial % 4, sides = 3 + (trial / 4) % 4;
    const TeamModel model = MakeModel(robots, sides);
    const TeamTruth truth = MakeTruth(robots, &rng);
    SyntheticNoise noise;
    noise.bearing_sigma = std::vector<double>{1e-9, 0.002, 0.004, 0.01, 0.02}[trial % 5];
    noise.ranges = trial % 3 != 0;
    noise.max_range = u(rng) < 0.3 ? 1.2 : 10.0;
    std::map<int, double> age;
    const bool moving = trial % 2 == 1;
    for (int id = 1; id <= robots; ++id) age[id] = moving ? 0.2 * u(rng) : 0.0;
    const Nanoseconds now = std::chrono::seconds(10);
    std::vector<FrameDetections> frames =
        SimulateDetections(model, truth, now, age, noise, &noise_rng);
    Corrupt(model, std::vector<double>{0.0, 0.05, 0.2}[trial % 3], &frames, &rng);

    EstimatorOptions options;
    options.motion = moving ? MotionModel::kConstantVelocity : MotionModel::kAgeing;
    options.consensus_distance = std::vector<double>{0.1, 0.05, 0.3}[(trial / 3) % 3];
    options.max_seeds = 1 + (trial / 7) % 4;
    const int self = 1 + trial % robots;
    std::optional<TeamEstimate> previous;
    if (trial % 4 == 3) {
      previous =
          TeamEstimator(self, model, options)
              .Update(now - std::chrono::milliseconds(100),
                      SimulateDetections(model, Moved(truth, -0.1),
                                         now - std::chrono::milliseconds(100), noise, &noise_rng));
    }
    ExpectSameSeeds(self, model, frames, now, options, previous ? &*previous : nullptr,
                    "trial " + std::to_string(trial), &placed_robots, &placed_objects);
    if (HasFatalFailure()) return;
  }
  // The problems place things (the comparison is not of empty seeds).
  EXPECT_GT(placed_robots, 3000);
  EXPECT_GT(placed_objects, 1500);
}

// Teams of 6 to 20 robots in a ring 1-1.8 m round an octagon that hides the
// collars behind it, as large teams see each other (the search's cached
// agreements are reused over many moves and seeds): detections wrong
// (another robot's id, a turned bearing) or dropped at up to 20 %, noise up
// to 0.01 rad, with and without a previous estimate, up to 4 seeds.
TEST(Seed, SameAsTheReferenceBitForBitAtTeamScale) {
  std::mt19937_64 rng(11), noise_rng(12);
  std::uniform_real_distribution<double> u(0, 1);
  int placed_robots = 0, placed_objects = 0, trials = 0;
  for (const int robots : {6, 8, 12, 20}) {
    const TeamModel model = MakeModel(robots, 8);
    for (int trial = 0; trial < (robots >= 12 ? 6 : 24); ++trial, ++trials) {
      TeamTruth truth;
      truth.world_from_object = Pose2(0.2 * u(rng) - 0.1, 0.2 * u(rng) - 0.1, 6 * u(rng) - 3);
      truth.object_footprint = ConvexPolygon::Regular(8, 0.3);
      truth.object_height = 0.2;
      for (int id = 1; id <= robots; ++id) {
        const double angle = 2 * M_PI * (id - 1) / robots + 1.0 / robots * (u(rng) - 0.5);
        const double r = 1.0 + 0.8 * u(rng);
        truth.world_from_robot[id] =
            Pose2(truth.world_from_object->t + r * Vec2(std::cos(angle), std::sin(angle)),
                  6 * u(rng) - 3);
      }
      SyntheticNoise noise;
      noise.bearing_sigma = std::vector<double>{0.002, 0.004, 0.01}[trial % 3];
      noise.ranges = trial % 2 == 0;
      noise.max_range = 5.0;
      const Nanoseconds now = std::chrono::seconds(10);
      std::vector<FrameDetections> frames =
          SimulateDetections(model, truth, now, noise, &noise_rng);
      Corrupt(model, std::vector<double>{0.0, 0.05, 0.2}[trial % 3], &frames, &rng);

      EstimatorOptions options;
      options.consensus_distance = std::vector<double>{0.1, 0.05}[(trial / 3) % 2];
      options.max_seeds = 1 + trial % 4;
      const int self = 1 + trial % robots;
      std::optional<TeamEstimate> previous;
      if (trial % 2 == 1) {
        previous =
            TeamEstimator(self, model, options)
                .Update(now - std::chrono::milliseconds(100),
                        SimulateDetections(model, truth, now - std::chrono::milliseconds(100),
                                           noise, &noise_rng));
      }
      ExpectSameSeeds(self, model, frames, now, options, previous ? &*previous : nullptr,
                      std::to_string(robots) + " robots, trial " + std::to_string(trial),
                      &placed_robots, &placed_objects);
      if (HasFatalFailure()) return;
    }
  }
  // Most robots and objects are placed.
  EXPECT_GT(placed_robots, trials * 6);
  EXPECT_GT(placed_objects, trials / 2);
}

}  // namespace
}  // namespace corral
