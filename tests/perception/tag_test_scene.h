// Rendered test scenes for the tag detector tests: a down-looking unified
// camera 0.45 m above the floor and a square object with tag36h11 tags 0..3
// on its faces at a given range, and the scoring of detections against the
// renderer's exact corner annotations.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "corral/perception/mount.h"
#include "corral/perception/tag_detector.h"
#include "corral/sim/renderer.h"

namespace corral::tag_test {

constexpr double kPi = std::numbers::pi;
constexpr double kCameraHeight = 0.45;  // [m]

// The camera, as corral render's: unified, xi = 1, f = 0.48 min(w,
// h), centred, no distortion.
inline Camera OmniCamera(int width, int height) { return DownLookingOmniCamera(width, height); }

// A 0.3 m square box, 0.25 m tall, tags 0..3 (0.15 m) on its faces, its
// centre `range` [m] from the camera's axis at `azimuth` [rad], turned by
// `theta` [rad]; a robot and a crate nearby as clutter.
inline RenderWorld SquareWorld(double range, double azimuth, double theta) {
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(4, 0.15 * std::sqrt(2.0), kPi / 4);
  object.height = 0.25;
  object.tag_ids = {0, 1, 2, 3};
  object.tag_size = 0.15;
  object.tag_margin = 0.03;
  object.world_from_object = Pose2(range * std::cos(azimuth), range * std::sin(azimuth), theta);
  world.object = object;
  RenderRobot robot;
  robot.id = 2;
  robot.world_from_robot = Pose2(1.2 * std::cos(azimuth + 2.2), 1.2 * std::sin(azimuth + 2.2), 0);
  robot.footprint = Footprint::Circle(0.08);
  world.robots.push_back(robot);
  RenderBox box;
  box.world_from_box = Pose2(1.5 * std::cos(azimuth - 2), 1.5 * std::sin(azimuth - 2), 0.4);
  world.boxes.push_back(box);
  return world;
}

// The camera at the origin robot's mount, optical axis down.
inline Eigen::Isometry3d WorldFromCamera(double yaw = 0.3) {
  return DownLookingMount(kCameraHeight, yaw);
}

inline double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / kPi;
}

// A tag the frame shows whole: its 4 corners annotated, in the camera frame.
struct VisibleTag {
  int id = 0;
  std::array<Eigen::Vector3d, 4> bearings;  // exact, unit, camera frame
  std::array<Eigen::Vector2d, 4> px;        // exact
  double incidence_deg = 0;                 // between the face normal and the line of sight
};

inline std::map<int, VisibleTag> VisibleTags(const RenderedFrame& frame,
                                             const Eigen::Isometry3d& world_from_camera) {
  std::map<int, VisibleTag> tags;
  std::map<int, int> corners;
  std::map<int, std::array<Eigen::Vector3d, 4>> points;
  for (const TagCornerAnnotation& a : frame.tag_corners) {
    VisibleTag& t = tags[a.corner.tag_id];
    t.id = a.corner.tag_id;
    const Eigen::Vector3d p = world_from_camera.inverse() * a.corner.point_in_world;
    t.bearings[a.corner.corner] = p.normalized();
    t.px[a.corner.corner] = a.px;
    points[t.id][a.corner.corner] = p;
    ++corners[t.id];
  }
  for (auto it = tags.begin(); it != tags.end();) {
    if (corners[it->first] != 4) {
      it = tags.erase(it);
      continue;
    }
    const auto& p = points[it->first];
    const Eigen::Vector3d normal = (p[1] - p[0]).cross(p[3] - p[0]).normalized();
    const Eigen::Vector3d centre = (p[0] + p[1] + p[2] + p[3]) / 4;
    it->second.incidence_deg = AngleDeg(normal, -centre);
    ++it;
  }
  return tags;
}

// Detections scored against one frame's visible tags.
struct Score {
  int expected = 0;                // visible tags seen within max_incidence_deg
  int found = 0;                   // of those, detected with the right id
  int detections = 0;              // all detections
  int correct = 0;                 // detections of a visible tag, every corner within 2 deg
  int false_ids = 0;               // detections whose id no visible tag has
  std::vector<double> errors_deg;  // per corner of correct detections
};

inline Score ScoreFrame(const std::vector<Detection>& detections,
                        const std::map<int, VisibleTag>& visible, double max_incidence_deg = 70) {
  Score s;
  for (const auto& [id, tag] : visible) s.expected += tag.incidence_deg < max_incidence_deg;
  std::map<int, bool> found;
  for (const Detection& d : detections) {
    ++s.detections;
    const auto it = visible.find(d.target);
    if (it == visible.end()) {
      ++s.false_ids;
      continue;
    }
    double worst = 0;
    std::vector<double> errors;
    for (int m = 0; m < 4; ++m) {
      errors.push_back(AngleDeg(d.bearings[m], it->second.bearings[m]));
      worst = std::max(worst, errors.back());
    }
    if (worst > 2) continue;
    ++s.correct;
    s.errors_deg.insert(s.errors_deg.end(), errors.begin(), errors.end());
    if (it->second.incidence_deg < max_incidence_deg) found[d.target] = true;
  }
  s.found = static_cast<int>(found.size());
  return s;
}

inline void Add(const Score& from, Score* to) {
  to->expected += from.expected;
  to->found += from.found;
  to->detections += from.detections;
  to->correct += from.correct;
  to->false_ids += from.false_ids;
  to->errors_deg.insert(to->errors_deg.end(), from.errors_deg.begin(), from.errors_deg.end());
}

inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

inline double Recall(const Score& s) { return s.expected ? double(s.found) / s.expected : 1; }
inline double Precision(const Score& s) {
  return s.detections ? double(s.correct) / s.detections : 1;
}

// A detector of `camera`, failing the test when it cannot be made.
inline TagDetector MakeDetector(const Camera& camera, const TagDetector::Options& options = {}) {
  std::string error;
  std::optional<TagDetector> detector = TagDetector::Create(camera, options, &error);
  if (!detector) ADD_FAILURE() << error;
  return std::move(*detector);
}

// The tags of `image`, none (and a failure) when it cannot be read.
inline std::vector<Detection> DetectOrFail(TagDetector& detector, const cv::Mat& image) {
  std::string error;
  std::optional<std::vector<Detection>> tags = detector.Detect(image, &error);
  if (!tags) ADD_FAILURE() << error;
  return tags ? *tags : std::vector<Detection>{};
}

// The object: a bar 1.4 m long with tag 5 on its end face (face 1) and tag
// 7 on its long face (face 0), about 20 deg apart as the camera at the
// origin sees them, both at 50..60 deg incidence; face 0 bare until
// `uncovered`. `turned`: the whole scene turned half a turn about the camera.
inline RenderWorld Bar(bool uncovered, bool turned = false) {
  RenderWorld world = SquareWorld(1.0, 0.5, 0.0);
  world.robots.clear();  // nothing in front of the tags
  RenderObject& o = *world.object;
  std::string error;
  o.polygon = *ConvexPolygon::Create(
      {Vec2(-0.7, -0.12), Vec2(0.7, -0.12), Vec2(0.7, 0.12), Vec2(-0.7, 0.12)}, &error);
  o.world_from_object = turned ? Pose2(1.62, -1.04, kPi) : Pose2(-1.62, 1.04, 0.0);
  o.tag_ids = {uncovered ? 7 : -1, 5, -1, -1};
  return world;
}

}  // namespace corral::tag_test
