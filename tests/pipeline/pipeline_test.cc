// The pipeline's glue: team file -> detector specs and estimator model
// (checked against the estimator's own prism geometry), a
// replay of the shipped sample with shared detections arriving late, and
// each robot's simulated camera seeing a tag where the sample starts, and
// the tags an estimate of the object expects there.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <set>

#include "corral/pipeline/eyes.h"
#include "corral/pipeline/replay.h"
#include "corral/pipeline/sim_camera.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

Team SampleTeam() {
  std::vector<TeamDocument> docs = LoadTeams(kSample / "team.yaml");
  EXPECT_TRUE(!docs.empty() && docs[0].team);
  return *docs[0].team;
}

TEST(Pipeline, CollarSpecsAreEveryOtherRobotsLook) {
  const Team team = SampleTeam();
  const std::vector<CollarSpec> specs = CollarSpecs(team, 2);
  ASSERT_EQ(specs.size(), 2u);
  EXPECT_EQ(specs[0].robot_id, 1);
  EXPECT_EQ(specs[1].robot_id, 3);
  for (const CollarSpec& s : specs) {
    const RobotLook* look = team.Robot(s.robot_id);
    ASSERT_TRUE(s.rgb);
    EXPECT_EQ(s.rgb->r, look->collar.colour.r);
    EXPECT_EQ(s.rgb->b, look->collar.colour.b);
    EXPECT_DOUBLE_EQ(s.z0, look->collar.z0);
    EXPECT_DOUBLE_EQ(s.z1, look->collar.z1);
    EXPECT_DOUBLE_EQ(s.body_radius, 0.1);  // the sample's circle footprints
  }
  const std::optional<GoalSpec> goal = GoalMarkerSpec(team);
  ASSERT_TRUE(goal);
  EXPECT_DOUBLE_EQ(goal->radius, team.goal_marker.radius);
}

TEST(Pipeline, TheTeamModelsTagsAreTheEstimatorsPrismTags) {
  // Two independent constructions of the same tag corners: the team file's
  // (scene/team.h, what the renderer draws) and the estimator's.
  const Team team = SampleTeam();
  const TeamModel model = MakeTeamModel(team, {});
  const auto prism = PrismTagCorners(*team.scene.object.polygon(), team.object.height,
                                     team.object.tags.ids, team.object.tags.size);
  ASSERT_EQ(model.object_tags.size(), 3u);
  ASSERT_EQ(prism.size(), 3u);
  for (const auto& [id, corners] : model.object_tags) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_LT((corners[c] - prism.at(id)[c]).norm(), 1e-12) << "tag " << id << " corner " << c;
    }
  }
  std::string error;
  EXPECT_TRUE(model.IsValid(&error)) << error;
  EXPECT_NEAR(model.robots.at(1).robot_from_camera.translation().z(), 0.45, 1e-12);
  EXPECT_NEAR(model.robots.at(1).collar_height, (0.15 + 0.22) / 2, 1e-12);
}

TEST(Pipeline, LateSharingStillScoresEveryFrame) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  ReplayOptions options;
  options.robots = {2};
  options.share_delay = 0.15;  // neighbours' detections of 0.1 s ago, aged by the estimator
  std::string error;
  size_t calls = 0;
  const std::optional<ReplayReport> report = Replay(
      *dataset, SampleTeam(), options, [&](size_t, size_t) { ++calls; }, &error);
  ASSERT_TRUE(report) << error;
  EXPECT_EQ(calls, 100u);  // one instant per stamp
  ASSERT_EQ(report->robots.size(), 1u);
  const ReplayScore& s = report->robots[0];
  EXPECT_EQ(s.frames, 100);
  EXPECT_EQ(s.false_caged, 0);
  EXPECT_LT(s.position_err_cm.median, 5.0);
  options.share_delay = -1;
  EXPECT_FALSE(Replay(*dataset, SampleTeam(), options, nullptr, &error));
  EXPECT_NE(error.find("share_delay"), std::string::npos);
}

// Decoding the frames ahead on a second thread changes where the decoding
// runs, nothing else: every image and detection the same to the last bit,
// every count and verdict the same. The estimates agree to 1e-9, not to the
// last bit: two replays in one process with the same options already differ
// there (the estimator's floating-point sums are not reproducible run to
// run).
TEST(Pipeline, PrefetchChangesOnlyWhereTheDecodingRuns) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  constexpr double kTolerance = 1e-9;  // [cm], [deg], [m], [rad], NEES
  std::optional<ReplayReport> reports[2];
  for (int k = 0; k < 2; ++k) {
    ReplayOptions options;
    options.keep_steps = true;
    options.frames.prefetch = k == 0 ? 0 : 2;
    std::string error;
    reports[k] = Replay(*dataset, SampleTeam(), options, nullptr, &error);
    ASSERT_TRUE(reports[k]) << error;
  }
  const ReplayReport &inline_decoded = *reports[0], &prefetched = *reports[1];
  EXPECT_EQ(inline_decoded.decode_cpu_s, 0.0);
  EXPECT_GT(prefetched.decode_cpu_s, 0.0);
  EXPECT_GT(inline_decoded.cpu_realtime_factor, 0.0);
  EXPECT_GT(prefetched.cpu_realtime_factor, 0.0);
  ASSERT_EQ(inline_decoded.robots.size(), prefetched.robots.size());
  std::vector<ReplayScore> a = inline_decoded.robots, b = prefetched.robots;
  a.push_back(inline_decoded.summary);
  b.push_back(prefetched.summary);
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE("robot " + std::to_string(a[i].robot));
    EXPECT_EQ(a[i].robot, b[i].robot);
    EXPECT_EQ(a[i].frames, b[i].frames);
    for (auto p :
         {&ReplayScore::position_err_cm, &ReplayScore::orientation_err_deg,
          &ReplayScore::object_position_err_cm, &ReplayScore::object_orientation_err_deg}) {
      EXPECT_NEAR((a[i].*p).median, (b[i].*p).median, kTolerance);
      EXPECT_NEAR((a[i].*p).p95, (b[i].*p).p95, kTolerance);
      EXPECT_EQ((a[i].*p).count, (b[i].*p).count);
    }
    EXPECT_EQ(a[i].object_frames, b[i].object_frames);
    EXPECT_EQ(a[i].bound_coverage, b[i].bound_coverage);
    EXPECT_NEAR(a[i].object_nees, b[i].object_nees, kTolerance);
    EXPECT_EQ(a[i].closure_agreement, b[i].closure_agreement);
    EXPECT_EQ(a[i].false_caged, b[i].false_caged);
    EXPECT_EQ(a[i].caged_frames, b[i].caged_frames);
  }
  ASSERT_EQ(inline_decoded.steps.size(), prefetched.steps.size());
  for (size_t i = 0; i < inline_decoded.steps.size(); ++i) {
    const ReplayStep &x = inline_decoded.steps[i], &y = prefetched.steps[i];
    ASSERT_EQ(x.robot, y.robot);
    ASSERT_EQ(x.stamp, y.stamp);
    ASSERT_EQ(cv::norm(x.image, y.image, cv::NORM_INF), 0.0);
    ASSERT_EQ(x.detections.detections.size(), y.detections.detections.size());
    for (size_t d = 0; d < x.detections.detections.size(); ++d) {
      ASSERT_EQ(x.detections.detections[d].bearings, y.detections.detections[d].bearings);
    }
    ASSERT_EQ(x.estimate.object.has_value(), y.estimate.object.has_value());
    if (x.estimate.object) {
      ASSERT_LT((x.estimate.object->position - y.estimate.object->position).norm(), kTolerance);
      ASSERT_NEAR(x.estimate.object->theta, y.estimate.object->theta, kTolerance);
    }
    ASSERT_EQ(x.control.has_value(), y.control.has_value());
    if (x.control) {
      ASSERT_EQ(x.control->closure_achieved, y.control->closure_achieved);
    }
  }
}

// Without the near ring of tag views only robot 1 sees a tag on the sample
// once the robots close in, so robots 2 and 3 place the object through
// their collar bearings to robot 1, which the object partly hides. Their
// orientation bound must stay honest: before the collar detector grew a
// hidden band's azimuth variance, the true orientation fell inside it in
// 12 % of frames (NEES 60), with it in 96-98 % (NEES 3.8-4.0).
TEST(Pipeline, HiddenCollarsKeepTheOrientationBoundHonest) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  ReplayOptions options;
  // One ring, to 50 deg below the horizon.
  options.eyes.tags.rings = {{8, 60, 56, 22, 1, 220, 0, 0}};
  std::string error;
  const std::optional<ReplayReport> report =
      Replay(*dataset, SampleTeam(), options, nullptr, &error);
  ASSERT_TRUE(report) << error;
  for (const ReplayScore& s : report->robots) {
    SCOPED_TRACE("robot " + std::to_string(s.robot));
    EXPECT_GE(s.object_frames, 80);
    EXPECT_GE(s.bound_coverage, 0.9);
    EXPECT_LT(s.object_nees, 6.0);
    EXPECT_EQ(s.false_caged, 0);
  }
}

// Where the sample (and tests/apps' closed-loop world) starts, each robot
// sees the object's face before it 0.45..0.6 m away and nearly edge-on: for
// robots 2 and 3 a sliver about 6 deg wide, 22..37 deg below the horizon,
// in the near ring. With that ring at 0.75 of a 640 x 480 camera's
// resolution (119 pixel / rad), or at 127 pixel / rad, they found it in none
// of these frames, and the closed loop set off half a second late with
// robot 1 alone: with 20% of the observations lost and the rest 100 ms late
// (WorldTest.LostAndLateObservations) robot 1 pushed the object out of the
// unfinished cage, or the team lost closure, in 6 of 27 runs at 119 pixel /
// rad and 1 of 10 at 127 (0 of 10 at 143, the default).
TEST(Pipeline, EveryRobotSeesATagWhereTheSampleStarts) {
  const Team team = SampleTeam();
  std::map<int, Pose2> robots;
  for (const Robot& r : team.scene.robots) robots[r.id] = r.pose;
  std::string error;
  for (const Robot& r : team.scene.robots) {
    SCOPED_TRACE("robot " + std::to_string(r.id));
    const std::optional<SimCamera> camera =
        SimCamera::Create(team, r.id, 640, 480, SimCameraOptions(team), &error);
    ASSERT_TRUE(camera) << error;
    std::optional<TagDetector> detector = TagDetector::Create(camera->camera(), {}, &error);
    ASSERT_TRUE(detector) << error;
    int frames_with_tag = 0;
    constexpr int kFrames = 10;  // the same poses, each frame's own noise
    for (int k = 0; k < kFrames; ++k) {
      cv::Mat image;
      ASSERT_TRUE(
          camera->Render(FromSeconds(0.1 * k), team.scene.object_pose, robots, &image, &error))
          << error;
      const std::optional<std::vector<Detection>> tags = detector->Detect(image, &error);
      ASSERT_TRUE(tags) << error;
      frames_with_tag += !tags->empty();
      for (const Detection& d : *tags) {
        EXPECT_NE(std::find(team.object.tags.ids.begin(), team.object.tags.ids.end(), d.target),
                  team.object.tags.ids.end())
            << "tag " << d.target << " is not the object's";
      }
    }
    EXPECT_GE(frames_with_tag, kFrames - 1);
  }
}

// Angle between two directions [rad].
double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// A fresh estimate of robot `world_from_robot` holding the object's true
// pose (world_from_object) in its frame, 1 mm and 0.002 rad sure.
TeamEstimate TrueObjectEstimate(const Pose2& world_from_robot, const Pose2& world_from_object) {
  const Pose2 robot_from_object = world_from_robot.Inverse() * world_from_object;
  TeamEstimate estimate;
  estimate.object = ObjectEstimate{};
  estimate.object->position = robot_from_object.t;
  estimate.object->theta = robot_from_object.theta;
  estimate.object->position_covariance = Eigen::Matrix2d::Identity() * 1e-6;
  estimate.object->sigma_theta = 0.002;
  estimate.object_fresh = true;
  return estimate;
}

// Where the sample starts, an estimate holding the object's true pose expects
// the tags on the faces each robot's camera sees from the front (the
// polygon's outward normals, not the corners' order, as the oracle): every
// tag the robot's detector finds is expected, its corners within 1 deg of
// the expected bearings (2 pixels at 640x480, a quarter of the motion a
// frame is allowed); the faces turned away expect nothing. A stale or
// uncertain estimate expects nothing (the frame is searched whole), and the
// margin grows with the estimate's sigma.
TEST(Pipeline, AnEstimateOfTheObjectExpectsTheTagsTheRobotSees) {
  const Team team = SampleTeam();
  const std::optional<ConvexPolygon> polygon = TaggedPolygon(team);
  ASSERT_TRUE(polygon);
  const Pose2& world_from_object = team.scene.object_pose;
  std::map<int, Pose2> robots;
  for (const Robot& r : team.scene.robots) robots[r.id] = r.pose;
  std::string error;
  int found = 0, turned_away = 0;
  for (const Robot& r : team.scene.robots) {
    SCOPED_TRACE("robot " + std::to_string(r.id));
    const std::optional<SimCamera> camera =
        SimCamera::Create(team, r.id, 640, 480, SimCameraOptions(team), &error);
    ASSERT_TRUE(camera) << error;
    const TeamModel model = MakeTeamModel(team, {{r.id, camera->robot_from_camera()}});
    const TeamEstimate estimate = TrueObjectEstimate(r.pose, world_from_object);
    const std::optional<std::vector<TagDetector::ExpectedTag>> expected =
        ExpectedTags(estimate, model, camera->robot_from_camera());
    ASSERT_TRUE(expected);

    // The faces whose outward normal points toward the camera (world frame).
    const Eigen::Vector3d lens = Eigen::Vector3d(r.pose.t.x(), r.pose.t.y(), 0) +
                                 Eigen::AngleAxisd(r.pose.theta, Eigen::Vector3d::UnitZ()) *
                                     camera->robot_from_camera().translation();
    std::set<int> facing;
    for (int f = 0; f < polygon->size() && f < static_cast<int>(team.object.tags.ids.size()); ++f) {
      const Vec2 edge = polygon->Edge(f);
      const Vec2 mid = world_from_object * (polygon->vertex(f) + edge / 2);
      const Vec2 normal = Rotate(Vec2(edge.y(), -edge.x()), world_from_object.theta);
      if (normal.dot(lens.head<2>() - mid) > 0) facing.insert(team.object.tags.ids[f]);
    }
    std::set<int> expected_ids;
    for (const TagDetector::ExpectedTag& t : *expected) {
      expected_ids.insert(t.id);
      EXPECT_GT(t.margin, 0);
      EXPECT_LT(t.margin, 0.01) << "tag " << t.id;
    }
    EXPECT_EQ(expected_ids, facing);
    turned_away += static_cast<int>(team.object.tags.ids.size() - facing.size());

    std::optional<TagDetector> detector = TagDetector::Create(camera->camera(), {}, &error);
    ASSERT_TRUE(detector) << error;
    cv::Mat image;
    ASSERT_TRUE(camera->Render(FromSeconds(0), world_from_object, robots, &image, &error)) << error;
    const std::optional<std::vector<Detection>> tags = detector->Detect(image, &error);
    ASSERT_TRUE(tags) << error;
    for (const Detection& d : *tags) {
      const auto e =
          std::find_if(expected->begin(), expected->end(),
                       [&](const TagDetector::ExpectedTag& t) { return t.id == d.target; });
      ASSERT_NE(e, expected->end()) << "tag " << d.target << " found, not expected";
      ++found;
      for (int c = 0; c < 4; ++c) {
        EXPECT_LT(Angle(d.bearings[c], e->bearings[c]), std::numbers::pi / 180)
            << "tag " << d.target << " corner " << c;
      }
    }

    // Stale, or uncertain beyond 3 sigma = 5 cm or 0.1 rad: nothing expected.
    TeamEstimate stale = estimate;
    stale.object_fresh = false;
    EXPECT_FALSE(ExpectedTags(stale, model, camera->robot_from_camera()));
    TeamEstimate vague = estimate;
    vague.object->position_covariance = Eigen::Matrix2d::Identity() * 0.02 * 0.02;
    EXPECT_FALSE(ExpectedTags(vague, model, camera->robot_from_camera()));
    vague = estimate;
    vague.object->sigma_theta = 0.04;
    EXPECT_FALSE(ExpectedTags(vague, model, camera->robot_from_camera()));
    // Within those bounds the margin grows with the sigma.
    TeamEstimate wider = estimate;
    wider.object->position_covariance *= 100;
    const std::optional<std::vector<TagDetector::ExpectedTag>> wide =
        ExpectedTags(wider, model, camera->robot_from_camera());
    ASSERT_TRUE(wide);
    ASSERT_EQ(wide->size(), expected->size());
    for (size_t k = 0; k < wide->size(); ++k) {
      EXPECT_GT((*wide)[k].margin, (*expected)[k].margin);
    }
  }
  EXPECT_GE(found, 2);
  EXPECT_GE(turned_away, 1) << "every face toward every camera: the facing test is untested";
}

// An expectation serves the next frame alone, and only when that frame
// comes within expect_max_age after the estimate: the frame, tracking no
// tag, is then searched in windows around the expected tags and finds what
// a whole search finds; a frame older or earlier than that, or the frame
// after, is searched whole, as is one after ResetTracking.
TEST(Pipeline, EyesUseAnExpectationInTheNextFrameWhileItIsFresh) {
  const Team team = SampleTeam();
  const Robot& r = team.scene.robots.front();
  std::map<int, Pose2> robots;
  for (const Robot& b : team.scene.robots) robots[b.id] = b.pose;
  std::string error;
  const std::optional<SimCamera> camera =
      SimCamera::Create(team, r.id, 640, 480, SimCameraOptions(team), &error);
  ASSERT_TRUE(camera) << error;
  cv::Mat image;
  ASSERT_TRUE(camera->Render(FromSeconds(0), team.scene.object_pose, robots, &image, &error))
      << error;
  const TeamModel model = MakeTeamModel(team, {{r.id, camera->robot_from_camera()}});
  const TeamEstimate estimate = TrueObjectEstimate(r.pose, team.scene.object_pose);
  const std::optional<std::vector<TagDetector::ExpectedTag>> expected =
      ExpectedTags(estimate, model, camera->robot_from_camera());
  ASSERT_TRUE(expected);

  EyesOptions options;
  std::optional<Eyes> eyes =
      Eyes::Create(camera->camera(), camera->robot_from_camera(), &team, r.id, options, &error);
  ASSERT_TRUE(eyes) << error;
  const Nanoseconds t0 = FromSeconds(1);
  const auto tags_at = [&](Nanoseconds stamp) {
    FrameDetections frame;
    EXPECT_TRUE(eyes->See(image, stamp, &frame, &error)) << error;
    std::vector<int> ids;
    for (const Detection& d : frame.detections) {
      if (d.kind == Detection::Kind::kTag) ids.push_back(d.target);
    }
    return ids;
  };
  const std::vector<int> whole = tags_at(t0);
  ASSERT_FALSE(whole.empty());
  const TagDetector& detector = eyes->tag_detector();

  eyes->ResetTracking();
  eyes->Expect(*expected, t0);
  EXPECT_EQ(tags_at(t0 + FromSeconds(0.1)), whole);
  EXPECT_TRUE(detector.last_frame().expecting);
  EXPECT_FALSE(detector.last_frame().full_scan);

  for (const double late : {options.expect_max_age + 0.05, -0.1}) {
    SCOPED_TRACE("frame " + std::to_string(late) + " s after the estimate");
    eyes->ResetTracking();
    eyes->Expect({}, t0);
    EXPECT_EQ(tags_at(t0 + FromSeconds(late)), whole);
    EXPECT_TRUE(detector.last_frame().full_scan);
  }

  eyes->ResetTracking();
  eyes->Expect({}, t0);
  EXPECT_TRUE(tags_at(t0 + FromSeconds(0.1)).empty()) << "an empty expectation searches nothing";
  EXPECT_EQ(tags_at(t0 + FromSeconds(0.2)), whole) << "the frame after: no expectation left";
  EXPECT_TRUE(detector.last_frame().full_scan);

  eyes->Expect({}, t0);
  eyes->ResetTracking();
  EXPECT_EQ(tags_at(t0 + FromSeconds(0.1)), whole);
  EXPECT_TRUE(detector.last_frame().full_scan);

  options.expect_max_age = -1;
  EXPECT_FALSE(
      Eyes::Create(camera->camera(), camera->robot_from_camera(), &team, r.id, options, &error));
  EXPECT_NE(error.find("expect_max_age"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral
