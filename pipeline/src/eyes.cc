// Team file -> detector settings, and one camera's detections.
#include "corral/pipeline/eyes.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>

#include "corral/estimation/goal_tracker.h"
#include "corral/perception/mount.h"

namespace corral {
namespace {

RgbColour Colour(const Rgb& c) { return {c.r, c.g, c.b}; }

HsvBounds Bounds(const HsvRange& r) {
  return {r.h_min, r.h_max, r.s_min, r.s_max, r.v_min, r.v_max};
}

// The radius of the body surface a collar band lies on [m].
double BodyRadius(const Footprint& f) {
  switch (f.kind()) {
    case Footprint::Kind::kCircle:
      return f.radius();
    case Footprint::Kind::kPolygon:
      return std::sqrt(f.polygon()->Area() / std::numbers::pi);
    case Footprint::Kind::kPoint:
      break;
  }
  return 0.05;  // a point robot still wears a visible collar
}

const Robot* SceneRobot(const Team& team, int id) {
  for (const Robot& r : team.scene.robots) {
    if (r.id == id) return &r;
  }
  return nullptr;
}

}  // namespace

std::vector<CollarSpec> CollarSpecs(const Team& team, int observer) {
  std::vector<CollarSpec> specs;
  for (const RobotLook& look : team.robots) {
    if (look.id == observer) continue;
    CollarSpec s;
    s.robot_id = look.id;
    s.rgb = Colour(look.collar.colour);
    if (look.collar.hsv) s.hsv = Bounds(*look.collar.hsv);
    s.z0 = look.collar.z0;
    s.z1 = look.collar.z1;
    const Robot* robot = SceneRobot(team, look.id);
    s.body_radius = robot ? BodyRadius(robot->footprint) : 0.05;
    specs.push_back(s);
  }
  return specs;
}

std::optional<GoalSpec> GoalMarkerSpec(const Team& team) {
  if (!team.scene.goal) return std::nullopt;
  GoalSpec g;
  g.rgb = Colour(team.goal_marker.colour);
  g.radius = team.goal_marker.radius;
  return g;
}

TeamModel MakeTeamModel(const Team& team, const std::map<int, Eigen::Isometry3d>& mounts) {
  TeamModel model;
  for (const RobotLook& look : team.robots) {
    TeamModel::RobotModel& r = model.robots[look.id];
    const auto mount = mounts.find(look.id);
    r.robot_from_camera = mount != mounts.end()
                              ? mount->second
                              : DownLookingMount(look.camera_height, look.camera_yaw);
    r.collar_height = look.collar.MidHeight();
    if (const Robot* robot = SceneRobot(team, look.id)) r.footprint = robot->footprint;
  }
  for (const ObjectTag& tag : ObjectTags(team)) model.object_tags[tag.id] = tag.corners_in_object;
  return model;
}

std::optional<Eyes> Eyes::Create(const Camera& camera, const Eigen::Isometry3d& robot_from_camera,
                                 const Team* team, int observer, const EyesOptions& options,
                                 std::string* error) {
  if (!(options.expect_max_age >= 0) || !std::isfinite(options.expect_max_age)) {
    *error = "eyes: expect_max_age must be a finite age >= 0 [s]";
    return std::nullopt;
  }
  TagDetector::Options tag_options = options.tags;
  if (team) tag_options.family = team->object.tags.family;
  if (options.views_from_mount) tag_options.rings = RingsForMount(camera, robot_from_camera);
  std::optional<TagDetector> tags;
  std::optional<AsyncTagDetector> async_tags;
  if (options.tag_search_lag > 0) {
    AsyncTagDetector::Options async;
    async.detector = tag_options;
    async.merge_lag = options.tag_search_lag;
    async_tags = AsyncTagDetector::Create(camera, async, error);
    if (!async_tags) return std::nullopt;
  } else {
    tags = TagDetector::Create(camera, tag_options, error);
    if (!tags) return std::nullopt;
  }
  std::optional<CollarDetector> collars;
  if (team) {
    CollarDetector::Options collar_options = options.collars;
    collar_options.tracking.enabled = options.tags.tracking.enabled;
    collars = CollarDetector::Create(camera, robot_from_camera, CollarSpecs(*team, observer),
                                     GoalMarkerSpec(*team), collar_options, error);
    if (!collars) return std::nullopt;
  }
  return Eyes(observer, std::move(tags), std::move(async_tags), std::move(collars),
              FromSeconds(options.expect_max_age));
}

void Eyes::ResetTracking() {
  if (async_tags_) async_tags_->ResetTracking();
  if (tags_) tags_->ResetTracking();
  if (collars_) collars_->ResetTracking();
  expected_.reset();
}

void Eyes::Expect(std::vector<TagDetector::ExpectedTag> tags, Nanoseconds stamp) {
  expected_ = std::move(tags);
  expected_at_ = stamp;
}

std::optional<std::vector<TagDetector::ExpectedTag>> ExpectedTags(
    const TeamEstimate& estimate, const TeamModel& model,
    const Eigen::Isometry3d& robot_from_camera, double max_position, double max_theta) {
  if (!estimate.object || !estimate.object_fresh) return std::nullopt;
  const ObjectEstimate& o = *estimate.object;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> spread(o.position_covariance);
  const double sigma_p = std::sqrt(std::max(0.0, spread.eigenvalues().maxCoeff()));
  const double sigma_theta = o.sigma_theta;
  if (!(3 * sigma_p <= max_position) || !(3 * sigma_theta <= max_theta)) return std::nullopt;
  // camera_from_object: the object's planar pose (x, y, theta) in robot i's frame.
  Eigen::Isometry3d robot_from_object = Eigen::Isometry3d::Identity();
  robot_from_object.translate(Eigen::Vector3d(o.position.x(), o.position.y(), 0));
  robot_from_object.rotate(Eigen::AngleAxisd(o.theta, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d camera_from_object = robot_from_camera.inverse() * robot_from_object;
  const Eigen::Vector3d camera_in_object = camera_from_object.inverse().translation();
  std::vector<TagDetector::ExpectedTag> tags;
  for (const auto& [id, corners] : model.object_tags) {
    const Eigen::Vector3d centre = (corners[0] + corners[1] + corners[2] + corners[3]) / 4;
    // The library's corners go (-1, 1), (1, 1), (1, -1), (-1, -1) with tag y
    // down: x cross (-y) points out of the printed side.
    const Eigen::Vector3d front = (corners[1] - corners[0]).cross(corners[3] - corners[0]);
    const Eigen::Vector3d to_camera = camera_in_object - centre;
    if (!(front.dot(to_camera) > 0)) continue;
    // A shift of the tag by dp across the line of sight turns its bearing
    // by dp / range: the position's sigma plus the orientation's at the
    // tag's lever arm about the object's origin.
    const double lever = centre.head<2>().norm();
    TagDetector::ExpectedTag tag;
    tag.id = id;
    for (int c = 0; c < 4; ++c) tag.bearings[c] = (camera_from_object * corners[c]).normalized();
    tag.margin = 3 * (sigma_p + lever * sigma_theta) / std::max(to_camera.norm(), 1e-3);
    tags.push_back(tag);
  }
  return tags;
}

bool Eyes::See(const cv::Mat& image, Nanoseconds stamp, FrameDetections* frame, std::string* error,
               std::string* collar_note, SeeTimes* times) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  if (expected_ && stamp >= expected_at_ && stamp - expected_at_ <= expect_max_age_) {
    if (async_tags_) {
      async_tags_->Expect(*std::move(expected_));
    } else {
      tags_->Expect(*std::move(expected_));
    }
  }
  expected_.reset();
  std::optional<std::vector<Detection>> tags =
      async_tags_ ? async_tags_->Detect(image, error) : tags_->Detect(image, error);
  if (!tags) return false;
  const auto tagged = Clock::now();
  std::vector<Detection> collars;
  std::string why = "a grey image has no collar colours";
  if (collars_ && (image.channels() != 3 || !collars_->Detect(image, &collars, &why))) {
    collars.clear();
    if (collar_note) *collar_note = why;
  }
  if (times) {
    times->tags_ms = std::chrono::duration<double, std::milli>(tagged - start).count();
    times->collars_ms = std::chrono::duration<double, std::milli>(Clock::now() - tagged).count();
  }
  frame->stamp = stamp;
  frame->observer = observer_;
  frame->detections = *std::move(tags);
  frame->detections.insert(frame->detections.end(), collars.begin(), collars.end());
  return true;
}

std::optional<Vec2> GoalInRobotFrame(const FrameDetections& frame,
                                     const Eigen::Isometry3d& robot_from_camera) {
  for (const Detection& d : frame.detections) {
    if (std::optional<Vec2> p = GoalOnFloor(d, robot_from_camera)) return p;
  }
  return std::nullopt;
}

cv::Mat DrawDetections(const cv::Mat& image, const FrameDetections& frame) {
  cv::Mat out;
  if (image.channels() == 1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else {
    out = image.clone();
  }
  const double scale = std::max(0.4, out.cols / 1600.0);
  const int thick = std::max(1, static_cast<int>(std::lround(out.cols / 640.0)));
  auto pt = [](const Eigen::Vector2d& p) { return cv::Point2d(p.x(), p.y()); };
  auto label = [&](const std::string& text, cv::Point2d at, const cv::Scalar& colour) {
    cv::putText(out, text, at + cv::Point2d(4, -4), cv::FONT_HERSHEY_SIMPLEX, scale,
                cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
    cv::putText(out, text, at + cv::Point2d(4, -4), cv::FONT_HERSHEY_SIMPLEX, scale, colour, thick,
                cv::LINE_AA);
  };
  for (const Detection& d : frame.detections) {
    if (d.pixels.empty()) continue;
    char range[32] = "";
    if (d.range) std::snprintf(range, sizeof(range), " %.2f m", *d.range);
    switch (d.kind) {
      case Detection::Kind::kTag: {
        const cv::Scalar green(60, 220, 60);
        for (size_t k = 0; k < d.pixels.size(); ++k) {
          cv::line(out, pt(d.pixels[k]), pt(d.pixels[(k + 1) % d.pixels.size()]), green, thick,
                   cv::LINE_AA);
        }
        cv::circle(out, pt(d.pixels[0]), 2 * thick + 1, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
        label("tag " + std::to_string(d.target), pt(d.pixels[2]), green);
        break;
      }
      case Detection::Kind::kCollar: {
        const cv::Scalar cyan(255, 255, 0);
        cv::drawMarker(out, pt(d.pixels[0]), cyan, cv::MARKER_CROSS, 12 * thick, thick);
        label("robot " + std::to_string(d.target) + range, pt(d.pixels[0]), cyan);
        break;
      }
      case Detection::Kind::kGoal: {
        const cv::Scalar magenta(255, 0, 255);
        cv::drawMarker(out, pt(d.pixels[0]), magenta, cv::MARKER_DIAMOND, 12 * thick, thick);
        label(std::string("goal") + range, pt(d.pixels[0]), magenta);
        break;
      }
    }
  }
  return out;
}

}  // namespace corral
