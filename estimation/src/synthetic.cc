// Synthetic detections: the true geometry projected into every camera.
#include "corral/estimation/synthetic.h"

#include <cmath>

namespace corral {
namespace {

Eigen::Isometry3d Lift(const Pose2& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.t.x(), p.t.y(), 0);
  return t;
}

void AddBearing(const Eigen::Vector3d& point_in_camera, const SyntheticNoise& noise,
                std::mt19937_64* rng, Detection* d) {
  Eigen::Vector3d b = point_in_camera.normalized();
  if (rng) {
    std::normal_distribution<double> n(0.0, noise.bearing_sigma);
    const Eigen::Vector3d helper =
        std::abs(b.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d e1 = b.cross(helper).normalized(), e2 = b.cross(e1);
    b = (b + n(*rng) * e1 + n(*rng) * e2).normalized();
  }
  d->bearings.push_back(b);
  d->bearing_covariances.push_back(noise.bearing_sigma * noise.bearing_sigma *
                                   (Eigen::Matrix3d::Identity() - b * b.transpose()));
}

// Where a body at `pose` with constant body velocity `v` is dt later: a
// turn about its instantaneous centre of rotation (a straight line when v
// does not turn).
Pose2 Drive(const Pose2& pose, const Eigen::Vector3d& v, double dt) {
  const Vec2 velocity_in_world = Rotate(Vec2(v.x(), v.y()), pose.theta);
  if (std::abs(v.z()) < 1e-12) return Pose2(pose.t + dt * velocity_in_world, pose.theta);
  // The centre: v = omega x (p - c), so p - c = velocity rotated by -90 deg / omega.
  const Vec2 from_centre = Vec2(velocity_in_world.y(), -velocity_in_world.x()) / v.z();
  const Vec2 centre = pose.t - from_centre;
  return Pose2(centre + Rotate(from_centre, v.z() * dt), pose.theta + v.z() * dt);
}

// Whether the segment a -> b (world frame) passes through the vertical prism
// of `footprint` (object frame) at world_from_object from z = 0 to height:
// the segment is clipped to the footprint's half-planes (Cyrus-Beck), and
// its height, linear along it, must reach [0, height] inside.
bool ThroughPrism(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const ConvexPolygon& footprint, const Pose2& world_from_object, double height) {
  const Pose2 object_from_world = world_from_object.Inverse();
  const Vec2 p = object_from_world * Vec2(a.x(), a.y());
  const Vec2 q = object_from_world * Vec2(b.x(), b.y());
  const Vec2 d = q - p;
  double t0 = 0, t1 = 1;
  for (const HalfPlane& h : footprint.HalfPlanes()) {
    // Inside: normal . x <= offset.
    const double along = h.normal.dot(d), at = h.offset - h.normal.dot(p);
    if (std::abs(along) < 1e-15) {
      if (at < 0) return false;
      continue;
    }
    const double t = at / along;
    if (along > 0) {
      t1 = std::min(t1, t);
    } else {
      t0 = std::max(t0, t);
    }
    if (t0 >= t1) return false;
  }
  const double z0 = a.z() + t0 * (b.z() - a.z()), z1 = a.z() + t1 * (b.z() - a.z());
  return std::min(z0, z1) < height && std::max(z0, z1) > 0;
}

}  // namespace

TeamTruth Moved(const TeamTruth& truth, double dt) {
  TeamTruth moved = truth;
  for (auto& [id, pose] : moved.world_from_robot) {
    const auto v = truth.robot_velocity.find(id);
    if (v != truth.robot_velocity.end()) pose = Drive(pose, v->second, dt);
  }
  if (moved.world_from_object) {
    moved.world_from_object = Drive(*moved.world_from_object, truth.object_velocity, dt);
  }
  return moved;
}

std::vector<FrameDetections> SimulateDetections(const TeamModel& model, const TeamTruth& truth,
                                                Nanoseconds stamp, const std::map<int, double>& age,
                                                const SyntheticNoise& noise, std::mt19937_64* rng) {
  std::vector<FrameDetections> frames;
  for (const auto& [id, unused] : truth.world_from_robot) {
    const auto a = age.find(id);
    const double dt = a == age.end() ? 0.0 : a->second;
    for (FrameDetections& f :
         SimulateDetections(model, Moved(truth, -dt), stamp - FromSeconds(dt), noise, rng)) {
      if (f.observer == id) frames.push_back(std::move(f));
    }
  }
  return frames;
}

std::vector<FrameDetections> SimulateDetections(const TeamModel& model, const TeamTruth& truth,
                                                Nanoseconds stamp, const SyntheticNoise& noise,
                                                std::mt19937_64* rng) {
  std::vector<FrameDetections> frames;
  for (const auto& [id, world_from_robot] : truth.world_from_robot) {
    const TeamModel::RobotModel& robot = model.robots.at(id);
    const Eigen::Isometry3d world_from_camera = Lift(world_from_robot) * robot.robot_from_camera;
    const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
    const Eigen::Vector3d centre = world_from_camera.translation();
    FrameDetections frame;
    frame.stamp = stamp;
    frame.observer = id;
    for (const auto& [other, world_from_other] : truth.world_from_robot) {
      if (other == id) continue;
      const Eigen::Vector3d collar(world_from_other.t.x(), world_from_other.t.y(),
                                   model.robots.at(other).collar_height);
      const double range = (collar - centre).head<2>().norm();
      if (range > noise.max_range) continue;
      if (truth.object_footprint && truth.world_from_object &&
          ThroughPrism(centre, collar, *truth.object_footprint, *truth.world_from_object,
                       truth.object_height)) {
        continue;
      }
      Detection d;
      d.kind = Detection::Kind::kCollar;
      d.target = other;
      AddBearing(camera_from_world * collar, noise, rng, &d);
      if (noise.ranges) {
        std::normal_distribution<double> n(0.0, noise.range_sigma);
        d.range = range + (rng ? n(*rng) : 0.0);
        d.range_sigma = noise.range_sigma;
      }
      frame.detections.push_back(d);
    }
    if (truth.world_from_object) {
      const Eigen::Isometry3d world_from_object = Lift(*truth.world_from_object);
      for (const auto& [tag, corners] : model.object_tags) {
        std::array<Eigen::Vector3d, 4> w;
        for (int c = 0; c < 4; ++c) w[c] = world_from_object * corners[c];
        // Outward face normal: tag x (corner 0 -> 1) cross tag up (0 -> 3).
        const Eigen::Vector3d normal = (w[1] - w[0]).cross(w[3] - w[0]);
        const Eigen::Vector3d middle = (w[0] + w[1] + w[2] + w[3]) / 4;
        if (!(normal.dot(centre - middle) > 0)) continue;
        Detection d;
        d.kind = Detection::Kind::kTag;
        d.target = tag;
        d.family = "tag36h11";
        for (int c = 0; c < 4; ++c) AddBearing(camera_from_world * w[c], noise, rng, &d);
        frame.detections.push_back(d);
      }
    }
    frames.push_back(frame);
  }
  return frames;
}

}  // namespace corral
