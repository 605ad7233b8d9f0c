// Validation and windowing of shared detections, the team model, options and
// reports, and the closed-form geometry the initialization and the baseline
// share.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

#include <Eigen/Eigenvalues>

#include "observations.h"

namespace corral {

bool TeamModel::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  if (robots.empty()) return fail("robots: empty");
  for (const auto& [id, r] : robots) {
    const Eigen::Matrix3d rot = r.robot_from_camera.linear();
    if (!rot.allFinite() || !r.robot_from_camera.translation().allFinite() ||
        !(rot.transpose() * rot).isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
        !(rot.determinant() > 0)) {
      return fail("robots[" + std::to_string(id) + "].robot_from_camera: not a rigid transform");
    }
    if (!std::isfinite(r.collar_height)) {
      return fail("robots[" + std::to_string(id) + "].collar_height: not finite");
    }
  }
  for (const auto& [id, corners] : object_tags) {
    for (const Eigen::Vector3d& c : corners) {
      if (!c.allFinite()) return fail("object_tags[" + std::to_string(id) + "]: corner not finite");
    }
    if (!((corners[1] - corners[0]).norm() > 1e-6)) {
      return fail("object_tags[" + std::to_string(id) + "]: degenerate tag");
    }
  }
  return true;
}

std::map<int, std::array<Eigen::Vector3d, 4>> PrismTagCorners(const ConvexPolygon& polygon,
                                                              double height,
                                                              const std::vector<int>& tag_ids,
                                                              double tag_size) {
  static constexpr int kCornerX[4] = {-1, 1, 1, -1};  // apriltag.c's corner order
  static constexpr int kCornerY[4] = {1, 1, -1, -1};  // tag y points down
  std::map<int, std::array<Eigen::Vector3d, 4>> tags;
  for (int f = 0; f < polygon.size() && f < static_cast<int>(tag_ids.size()); ++f) {
    if (tag_ids[f] < 0) continue;
    const Vec2 along = polygon.Edge(f).normalized();
    const Vec2 mid = polygon.vertex(f) + polygon.Edge(f) / 2;
    std::array<Eigen::Vector3d, 4> corners;
    for (int c = 0; c < 4; ++c) {
      const Vec2 xy = mid + along * (kCornerX[c] * tag_size / 2);
      corners[c] = Eigen::Vector3d(xy.x(), xy.y(), height / 2 - kCornerY[c] * tag_size / 2);
    }
    tags[tag_ids[f]] = corners;
  }
  return tags;
}

bool EstimatorOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  if (!(window > Nanoseconds::zero())) return fail("window: must be > 0");
  if (!(loss_scale > 0) || !std::isfinite(loss_scale)) return fail("loss_scale: must be > 0");
  if (!(outlier_chi2 > 0)) return fail("outlier_chi2: must be > 0");
  if (!(min_bearing_sigma >= 0) || !std::isfinite(min_bearing_sigma)) {
    return fail("min_bearing_sigma: must be >= 0");
  }
  for (double v :
       {robot_speed_sigma, robot_turn_rate_sigma, object_speed_sigma, object_turn_rate_sigma}) {
    if (!(v >= 0) || !std::isfinite(v)) return fail("speed and turn-rate sigmas: must be >= 0");
    if (motion == MotionModel::kConstantVelocity && !(v > 0)) {
      return fail("speed and turn-rate sigmas: must be > 0 with constant velocity");
    }
  }
  for (double v : {acceleration_sigma, angular_acceleration_sigma}) {
    if (!(v >= 0) || !std::isfinite(v)) return fail("acceleration sigmas: must be >= 0");
  }
  if (!(search_interval >= Nanoseconds::zero())) return fail("search_interval: must be >= 0");
  if (!(max_warm_start_age >= Nanoseconds::zero())) {
    return fail("max_warm_start_age: must be >= 0");
  }
  if (!(consensus_distance > 0)) return fail("consensus_distance: must be > 0");
  if (max_seeds < 1) return fail("max_seeds: must be >= 1");
  if (max_iterations < 1) return fail("max_iterations: must be >= 1");
  return true;
}

std::string EstimatorSummary::BriefReport() const {
  std::ostringstream s;
  s << "multi-eyed stereo ("
    << (motion == MotionModel::kConstantVelocity ? "constant velocity" : "ageing")
    << (odometry ? ", odometry" : "") << "): " << used_bearings << " bearings, " << used_ranges
    << " ranges, " << rejected_outliers << " outliers, cost " << initial_cost << " -> "
    << final_cost << " in " << iterations << " iterations" << (warm_started ? " (warm)" : "")
    << (searched ? "" : ", seed warm") << (covariance_ok ? "" : ", no covariance");
  return s.str();
}

std::string EstimatorSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n"
    << "  rejected: invalid " << rejected_invalid << ", unknown id " << rejected_unknown
    << ", future " << rejected_future << "\n"
    << "  dropped: stale " << dropped_stale << ", superseded " << superseded << ", goal "
    << ignored_goal << ", unplaced " << unplaced << "\n";
  if (!message.empty()) s << "  " << message << "\n";
  return s.str();
}

std::vector<RobotEstimate> TeamEstimate::Others() const {
  std::vector<RobotEstimate> others;
  for (const NeighbourEstimate& n : neighbours) others.push_back(n.estimate);
  return others;
}

const NeighbourEstimate* TeamEstimate::Find(int robot_id) const {
  for (const NeighbourEstimate& n : neighbours) {
    if (n.estimate.robot.id == robot_id) return &n;
  }
  return nullptr;
}

namespace estimation_internal {
namespace {

bool ValidBearing(const Eigen::Vector3d& b, const Eigen::Matrix3d& cov) {
  if (!b.allFinite() || std::abs(b.norm() - 1) > 1e-3) return false;
  if (!cov.allFinite() || !cov.isApprox(cov.transpose(), 1e-9 + 1e-6 * cov.norm())) return false;
  // PSD (rank 2 is expected; the tangent-plane part is checked when whitened).
  const double min_eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues()(0);
  return min_eig >= -1e-9 * std::max(1.0, cov.norm());
}

}  // namespace

std::vector<Bearing> SelectBearings(const TeamModel& model,
                                    const std::vector<FrameDetections>& frames, Nanoseconds now,
                                    const EstimatorOptions& options, EstimatorSummary* summary) {
  using Key = std::tuple<int, int, int>;  // observer, kind, target
  std::map<Key, std::vector<std::pair<Nanoseconds, const Detection*>>> by_key;
  std::map<const Detection*, int> observer_of;
  for (const FrameDetections& frame : frames) {
    const int n = static_cast<int>(frame.detections.size());
    if (!model.robots.count(frame.observer)) {
      summary->rejected_unknown += n;
      continue;
    }
    if (frame.stamp > now) {
      summary->rejected_future += n;
      continue;
    }
    if (frame.stamp < now - options.window) {
      summary->dropped_stale += n;
      continue;
    }
    for (const Detection& d : frame.detections) {
      if (d.kind == Detection::Kind::kGoal) {
        ++summary->ignored_goal;
        continue;
      }
      const bool tag = d.kind == Detection::Kind::kTag;
      const size_t count = tag ? 4 : 1;
      if (tag ? !model.object_tags.count(d.target)
              : (!model.robots.count(d.target) || d.target == frame.observer)) {
        ++summary->rejected_unknown;
        continue;
      }
      bool ok = d.bearings.size() == count && d.bearing_covariances.size() == count;
      for (size_t k = 0; ok && k < count; ++k) {
        ok = ValidBearing(d.bearings[k], d.bearing_covariances[k]);
      }
      if (ok && !tag && d.range) {
        ok = std::isfinite(*d.range) && *d.range > 0 && d.range_sigma &&
             std::isfinite(*d.range_sigma) && *d.range_sigma > 0;
      }
      if (!ok) {
        ++summary->rejected_invalid;
        continue;
      }
      by_key[{frame.observer, static_cast<int>(d.kind), d.target}].push_back({frame.stamp, &d});
      observer_of[&d] = frame.observer;
    }
  }
  std::vector<Bearing> out;
  int group = 0;
  for (auto& [key, list] : by_key) {
    Nanoseconds newest = list.front().first;
    for (const auto& [stamp, d] : list) newest = std::max(newest, stamp);
    for (const auto& [stamp, d] : list) {
      if (stamp != newest && options.motion == MotionModel::kAgeing) {
        ++summary->superseded;
        continue;
      }
      for (size_t k = 0; k < d->bearings.size(); ++k) {
        Bearing b;
        b.observer = std::get<0>(key);
        b.kind = d->kind;
        b.target = d->target;
        b.corner = static_cast<int>(k);
        b.group = group;
        b.stamp = stamp;
        b.newest = stamp == newest;
        b.bearing = d->bearings[k].normalized();
        b.covariance = d->bearing_covariances[k];
        if (d->kind == Detection::Kind::kCollar && d->range) {
          b.range = d->range;
          b.range_sigma = d->range_sigma;
        }
        out.push_back(b);
      }
      ++group;
    }
  }
  return out;
}

Eigen::Vector3d PointInTarget(const TeamModel& model, const Bearing& b) {
  if (b.kind == Detection::Kind::kTag) return model.object_tags.at(b.target)[b.corner];
  return Eigen::Vector3d(0, 0, model.robots.at(b.target).collar_height);
}

Ray RayInFrame(const TeamModel& model, const Bearing& b, const PoseVec& robot_i_from_observer) {
  const Eigen::Isometry3d& robot_from_camera = model.robots.at(b.observer).robot_from_camera;
  const Eigen::Matrix3d rot(Eigen::AngleAxisd(robot_i_from_observer.z(), Eigen::Vector3d::UnitZ()));
  Ray ray;
  ray.origin = rot * robot_from_camera.translation() +
               Eigen::Vector3d(robot_i_from_observer.x(), robot_i_from_observer.y(), 0);
  ray.direction = (rot * robot_from_camera.linear() * b.bearing).normalized();
  return ray;
}

std::optional<Eigen::Vector3d> AtHeight(const Ray& ray, double height) {
  if (std::abs(ray.direction.z()) < 1e-3) return std::nullopt;
  const double s = (height - ray.origin.z()) / ray.direction.z();
  if (!(s > 0)) return std::nullopt;
  return ray.origin + s * ray.direction;
}

std::optional<Eigen::Vector2d> CollarAxis(const Ray& ray, double collar_height,
                                          std::optional<double> range) {
  if (range) {
    const Eigen::Vector2d horizontal = ray.direction.head<2>();
    if (horizontal.norm() < 1e-6) return std::nullopt;
    return Eigen::Vector2d(ray.origin.head<2>() + *range * horizontal.normalized());
  }
  const auto p = AtHeight(ray, collar_height);
  if (!p) return std::nullopt;
  return Eigen::Vector2d(p->head<2>());
}

std::optional<PoseVec> Procrustes(const std::vector<Eigen::Vector2d>& in_body,
                                  const std::vector<Eigen::Vector2d>& in_frame) {
  const size_t n = in_body.size();
  if (n < 2 || in_frame.size() != n) return std::nullopt;
  Eigen::Vector2d mean_body = Eigen::Vector2d::Zero(), mean_frame = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < n; ++k) {
    mean_body += in_body[k] / n;
    mean_frame += in_frame[k] / n;
  }
  double dot = 0, cross = 0, spread = 0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d a = in_body[k] - mean_body, b = in_frame[k] - mean_frame;
    dot += a.dot(b);
    cross += Cross(a, b);
    spread += a.squaredNorm();
  }
  if (spread < 1e-8) return std::nullopt;
  const double theta = std::atan2(cross, dot);
  const Eigen::Vector2d t = mean_frame - Rotate(mean_body, theta);
  return PoseVec(t.x(), t.y(), theta);
}

PoseVec Compose(const PoseVec& a_from_b, const PoseVec& b_from_c) {
  const Eigen::Vector2d t = a_from_b.head<2>() + Rotate(b_from_c.head<2>(), a_from_b.z());
  return PoseVec(t.x(), t.y(), WrapAngle(a_from_b.z() + b_from_c.z()));
}

PoseVec Inverse(const PoseVec& a_from_b) {
  const Eigen::Vector2d t = -Rotate(a_from_b.head<2>(), -a_from_b.z());
  return PoseVec(t.x(), t.y(), -a_from_b.z());
}

}  // namespace estimation_internal
}  // namespace corral
