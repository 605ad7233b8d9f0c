// The estimator's cheaper path at team scale (the previous estimate as the
// seed when every detection agrees with it, the sparse solver, the gating
// tolerance) against the full solve (the seed search at every step) as the
// oracle: a ring of robots round a large octagon, the collars it hides
// unseen, one estimator through a run of control steps as the node feeds it.
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "corral/estimation/estimator.h"
#include "corral/estimation/synthetic.h"
#include "corral/perception/mount.h"

namespace corral {
namespace {

constexpr Nanoseconds kStart = std::chrono::seconds(5);
constexpr double kStep = 0.05;  // [s]

Nanoseconds StampOf(int k) { return kStart + FromSeconds(kStep * k); }

// n robots 1.6-1.75 m round a 1.5 m octagon (a 0.14 m tag per face), all
// carried at 0.1 m/s along x with small motions of their own.
struct Ring {
  TeamModel model;
  TeamTruth truth;
};

Ring MakeRing(int n, uint64_t seed) {
  Ring ring;
  const Eigen::Isometry3d mount = DownLookingMount(0.45, 0);
  for (int id = 1; id <= n; ++id) ring.model.robots[id] = {mount, 0.185, Footprint::Circle(0.1)};
  const ConvexPolygon octagon = ConvexPolygon::Regular(8, 1.5, 0.2);
  ring.model.object_tags = PrismTagCorners(octagon, 0.2, {0, 1, 2, 3, 4, 5, 6, 7}, 0.2 / 1.4);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto body = [&](double theta, double jitter) {
    const Vec2 v = Rotate(Vec2(0.1 + jitter * (u(rng) - 0.5), jitter * (u(rng) - 0.5)), -theta);
    return Eigen::Vector3d(v.x(), v.y(), 0.1 * (u(rng) - 0.5));
  };
  ring.truth.world_from_object = Pose2(0, 0, 0.1 * (u(rng) - 0.5));
  ring.truth.object_footprint = octagon;
  ring.truth.object_height = 0.2;
  ring.truth.object_velocity = body(ring.truth.world_from_object->theta, 0.0);
  for (int id = 1; id <= n; ++id) {
    const double a = 2 * M_PI * (id - 1) / n, r = 1.6 + 0.15 * u(rng), theta = 6 * u(rng) - 3;
    ring.truth.world_from_robot[id] = Pose2(r * std::cos(a), r * std::sin(a), theta);
    ring.truth.robot_velocity[id] = body(theta, 0.05);
  }
  return ring;
}

// Step k's frames: robot 1's own at k, every neighbour's of step k - 1.
std::vector<FrameDetections> FramesOf(const Ring& ring, const TeamTruth& truth, int k,
                                      std::mt19937_64* rng) {
  std::map<int, double> late;
  for (const auto& [id, pose] : truth.world_from_robot) {
    if (id != 1) late[id] = kStep;
  }
  SyntheticNoise noise;
  noise.max_range = 5.0;
  std::vector<FrameDetections> frames;
  for (FrameDetections& f : SimulateDetections(ring.model, truth, StampOf(k), late, noise, rng)) {
    if (f.observer == 1 || k > 0) frames.push_back(std::move(f));
  }
  return frames;
}

// Every neighbour and the object of `cheap` as the oracle has them: poses
// to 0.25 mm and 2.5e-4 rad (a tenth of their sigmas), covariances to 5% of
// their size. Not to the last bit: the ageing of each bearing's covariance
// (eqs. A1, A2) takes its distance from the seed, which the two paths place
// differently (the previous estimate, the search's closed form, centimetres
// apart), and the warm velocity priors carry that from step to step. A seed
// in another basin would be centimetres off.
void ExpectSame(const TeamEstimate& cheap, const TeamEstimate& oracle, int step) {
  SCOPED_TRACE(testing::Message() << "step " << step);
  ASSERT_EQ(cheap.neighbours.size(), oracle.neighbours.size());
  for (const NeighbourEstimate& o : oracle.neighbours) {
    const NeighbourEstimate* c = cheap.Find(o.estimate.robot.id);
    ASSERT_NE(c, nullptr) << "robot " << o.estimate.robot.id;
    EXPECT_LT((c->estimate.robot.pose.t - o.estimate.robot.pose.t).norm(), 2.5e-4);
    EXPECT_LT(std::abs(WrapAngle(c->estimate.robot.pose.theta - o.estimate.robot.pose.theta)),
              2.5e-4);
    EXPECT_EQ(c->heading_observed, o.heading_observed);
    EXPECT_LT((c->estimate.covariance - o.estimate.covariance).norm(),
              0.05 * o.estimate.covariance.norm());
  }
  ASSERT_EQ(cheap.object.has_value(), oracle.object.has_value());
  if (!oracle.object) return;
  EXPECT_LT((cheap.object->position - oracle.object->position).norm(), 2.5e-4);
  EXPECT_LT(std::abs(WrapAngle(cheap.object->theta - oracle.object->theta)), 2.5e-4);
  EXPECT_LT((cheap.object_covariance - oracle.object_covariance).norm(),
            0.05 * oracle.object_covariance.norm());
}

EstimatorOptions FullSolve() {
  EstimatorOptions o;
  o.skip_search_when_warm_agrees = false;
  return o;
}

EstimatorOptions Cheap() {
  EstimatorOptions o;
  o.skip_search_when_warm_agrees = true;
  return o;
}

TEST(TeamScale, SkippingTheSearchGivesTheFullSolvesEstimates) {
  for (const int n : {8, 12}) {
    SCOPED_TRACE(testing::Message() << n << " robots");
    const Ring ring = MakeRing(n, 3 + n);
    std::mt19937_64 rng(n);
    TeamEstimator cheap(1, ring.model, Cheap()), oracle(1, ring.model, FullSolve());
    int skipped = 0;
    const int steps = 16;
    for (int k = 0; k < steps; ++k) {
      const std::vector<FrameDetections> frames =
          FramesOf(ring, Moved(ring.truth, kStep * k), k, &rng);
      const TeamEstimate c = cheap.Update(StampOf(k), frames);
      const TeamEstimate o = oracle.Update(StampOf(k), frames);
      EXPECT_TRUE(o.summary.searched);
      skipped += !c.summary.searched;
      ExpectSame(c, o, k);
      // Some neighbours are hidden by the object from robot 1 but seen by
      // others: everyone is estimated.
      EXPECT_EQ(static_cast<int>(c.neighbours.size()), n - 1);
    }
    // The first step has nothing to agree with; after it the cheap path ran.
    EXPECT_GE(skipped, steps - 3);
  }
}

// A detection with the wrong robot's name in every frame (a collar taken for
// another of its colour): no step agrees with it, so between searches the
// climb from the previous estimate seeds the solve, and the gate drops it
// on both paths.
TEST(TeamScale, AWrongDetectionInEveryFrameClimbsFromThePreviousEstimate) {
  const int n = 8;
  const Ring ring = MakeRing(n, 9);
  std::mt19937_64 rng(2);
  TeamEstimator cheap(1, ring.model, Cheap()), oracle(1, ring.model, FullSolve());
  int climbed = 0;
  const int steps = 14;
  for (int k = 0; k < steps; ++k) {
    std::vector<FrameDetections> frames = FramesOf(ring, Moved(ring.truth, kStep * k), k, &rng);
    for (FrameDetections& f : frames) {
      if (f.observer != 3) continue;
      for (Detection& d : f.detections) {
        if (d.kind == Detection::Kind::kCollar && d.target == 2) d.target = 6;
      }
    }
    const TeamEstimate c = cheap.Update(StampOf(k), frames);
    const TeamEstimate o = oracle.Update(StampOf(k), frames);
    climbed += !c.summary.searched;
    if (k > 0) {
      EXPECT_GE(o.summary.rejected_outliers, 1) << "step " << k;
    }
    EXPECT_EQ(c.summary.rejected_outliers, o.summary.rejected_outliers) << "step " << k;
    ExpectSame(c, o, k);
  }
  // Searched at 0 s and 0.5 s (search_interval), climbed in between.
  EXPECT_GE(climbed, steps - 3);
}

TEST(TeamScale, APreviousEstimateTheDetectionsDenyIsSearchedAgain) {
  const int n = 8;
  const Ring ring = MakeRing(n, 21);
  std::mt19937_64 rng(5);
  TeamEstimator cheap(1, ring.model, Cheap()), oracle(1, ring.model, FullSolve());
  for (int k = 0; k < 3; ++k) {
    const std::vector<FrameDetections> frames =
        FramesOf(ring, Moved(ring.truth, kStep * k), k, &rng);
    cheap.Update(StampOf(k), frames);
    oracle.Update(StampOf(k), frames);
  }
  // 0.5 s later (the old frames out of the window, the previous estimate
  // still warm) the object has turned by 0.6 rad and moved 0.3 m: its tags
  // no longer agree with the previous estimate.
  TeamTruth turned = Moved(ring.truth, 0.5);
  turned.world_from_object =
      Pose2(turned.world_from_object->t + Vec2(0.3, 0.0), turned.world_from_object->theta + 0.6);
  const int k = 13;
  const std::vector<FrameDetections> frames = FramesOf(ring, turned, k, &rng);
  const TeamEstimate c = cheap.Update(StampOf(k), frames);
  const TeamEstimate o = oracle.Update(StampOf(k), frames);
  EXPECT_TRUE(c.summary.searched);
  ExpectSame(c, o, k);
  ASSERT_TRUE(c.object);
  const Pose2 truth = turned.world_from_robot.at(1).Inverse() * *turned.world_from_object;
  EXPECT_LT((c.object->position - truth.t).norm(), 0.02);
  EXPECT_LT(std::abs(WrapAngle(c.object->theta - truth.theta)), 0.02);
}

TEST(TeamScale, TheObjectHidesCollarsBehindIt) {
  // Robot 1 2 m out on +x looks across the octagon (inradius 1.39 m): a
  // collar at 0.185 m just behind its far side is hidden (the ray from the
  // camera 0.45 m up drops below the 0.2 m top inside the object), one 0.5 m
  // behind it is seen over the top, and so is one beside the object.
  const Ring ring = MakeRing(4, 1);
  TeamTruth truth;
  truth.world_from_object = Pose2(0, 0, M_PI / 8 - 0.2);  // a face toward -x
  truth.object_footprint = ring.truth.object_footprint;
  truth.object_height = 0.2;
  truth.world_from_robot = {{1, Pose2(2.0, 0, 0)},
                            {2, Pose2(-1.5, 0, 0)},
                            {3, Pose2(-1.9, 0.2, 0)},
                            {4, Pose2(0.5, 1.7, 0)}};
  SyntheticNoise noise;
  noise.max_range = 5.0;
  auto collars_seen_by_1 = [&](const TeamTruth& t) {
    std::vector<int> seen;
    for (const FrameDetections& f : SimulateDetections(ring.model, t, kStart, noise, nullptr)) {
      if (f.observer != 1) continue;
      for (const Detection& d : f.detections) {
        if (d.kind == Detection::Kind::kCollar) seen.push_back(d.target);
      }
    }
    return seen;
  };
  EXPECT_EQ(collars_seen_by_1(truth), (std::vector<int>{3, 4}));
  TeamTruth bare = truth;
  bare.object_footprint.reset();
  EXPECT_EQ(collars_seen_by_1(bare), (std::vector<int>{2, 3, 4}));
}

}  // namespace
}  // namespace corral
