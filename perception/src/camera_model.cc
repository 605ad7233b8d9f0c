// The type-erased Camera: dispatch to the model it holds, parameter checks.
#include "corral/perception/camera_model.h"

#include <cstdio>

namespace corral {
namespace {

std::string Describe(const char* name, double value) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s = %.17g", name, value);
  return buf;
}

}  // namespace

bool Camera::Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px) const {
  return std::visit([&](const auto& m) { return m.Project(point_in_cam, px); }, model);
}

bool Camera::Unproject(const Eigen::Vector2d& px, Eigen::Vector3d* bearing) const {
  return std::visit([&](const auto& m) { return m.Unproject(px, bearing); }, model);
}

std::string_view Camera::ModelName() const {
  return std::visit([](const auto& m) { return m.kName; }, model);
}

Eigen::VectorXd Camera::Params() const {
  return std::visit([](const auto& m) { return Eigen::VectorXd(m.params()); }, model);
}

bool ParamsValid(const CameraModel& model, std::string* error) {
  const Eigen::VectorXd p =
      std::visit([](const auto& m) { return Eigen::VectorXd(m.params()); }, model);
  if (!p.allFinite()) {
    *error = "parameters must be finite";
    return false;
  }
  int fu = 0;  // index of fu; fv follows
  if (std::holds_alternative<UnifiedCamera<double>>(model)) {
    fu = 1;
    if (!(p[0] >= 0)) {
      *error = Describe("xi", p[0]) + ": must be >= 0";
      return false;
    }
  } else if (std::holds_alternative<DoubleSphereCamera<double>>(model)) {
    fu = 2;
    if (!(p[0] > -1 && p[0] <= 1)) {
      *error = Describe("xi", p[0]) + ": must lie in (-1, 1]";
      return false;
    }
    if (!(p[1] >= 0 && p[1] <= 1)) {
      *error = Describe("alpha", p[1]) + ": must lie in [0, 1]";
      return false;
    }
  } else if (std::holds_alternative<EucmCamera<double>>(model)) {
    fu = 2;
    if (!(p[0] >= 0 && p[0] <= 1)) {
      *error = Describe("alpha", p[0]) + ": must lie in [0, 1]";
      return false;
    }
    if (!(p[1] > 0)) {
      *error = Describe("beta", p[1]) + ": must be > 0";
      return false;
    }
  }
  if (!(p[fu] > 0 && p[fu + 1] > 0)) {
    *error = Describe("fu", p[fu]) + ", " + Describe("fv", p[fu + 1]) + ": must be > 0";
    return false;
  }
  return true;
}

}  // namespace corral
