// `corral calibrate-extrinsics`: a down-looking camera's mount height and
// yaw from views of a target lying at known robot-frame poses, written into
// the robot's sensor.yaml (T_BS).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include <opencv2/imgcodecs.hpp>

#include "corral/apps/commands.h"
#include "corral/calib/extrinsics.h"
#include "corral/calib/target.h"
#include "corral/perception/camchain.h"
#include "corral/perception/mount.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

// A mount fit whose corners miss by more than this RMS [px] has failed: a
// calibrated camera and true target poses fit to a fraction of a pixel.
constexpr double kMaxMountRmsPx = 3.0;

struct ViewSpec {
  fs::path image;
  double x = 0, y = 0, yaw = 0;  // the target's origin and turn in the robot frame [m, rad]
};

// views: [{image: PATH, target_pose: [x, y, yaw]}], paths relative to the file.
bool LoadViews(const fs::path& path, std::vector<ViewSpec>* views, std::string* error) {
  try {
    const YAML::Node root = YAML::LoadFile(path.string());
    const YAML::Node list = root["views"];
    if (!list || !list.IsSequence() || list.size() == 0) {
      *error = path.string() + ": views: missing or empty (a list of {image, target_pose})";
      return false;
    }
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string at = path.string() + ": views[" + std::to_string(i) + "]";
      const YAML::Node v = list[i];
      if (!v["image"] || !v["target_pose"] || !v["target_pose"].IsSequence() ||
          v["target_pose"].size() != 3) {
        *error = at + ": needs image and target_pose: [x, y, yaw]";
        return false;
      }
      ViewSpec s;
      s.image = v["image"].as<std::string>();
      if (s.image.is_relative()) s.image = path.parent_path() / s.image;
      s.x = v["target_pose"][0].as<double>();
      s.y = v["target_pose"][1].as<double>();
      s.yaw = v["target_pose"][2].as<double>();
      if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.yaw)) {
        *error = at + ".target_pose: not finite";
        return false;
      }
      views->push_back(s);
    }
  } catch (const YAML::Exception& e) {
    *error = path.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  return true;
}

// The sensor.yaml text with T_BS replaced: the lines of its T_BS entry (the
// key at column 0 and the indented lines after it) give way to the new one,
// or it is appended; every other line, comments included, stays as it was.
// The result is read back: the same keys with the same values, and the new
// T_BS.
bool WithMount(const fs::path& sensor, const Eigen::Isometry3d& robot_from_camera,
               std::string* text, std::string* error) {
  try {
    const YAML::Node before = YAML::LoadFile(sensor.string());
    if (!before.IsMap() || !before["camera_model"]) {
      *error = sensor.string() + ": not a sensor.yaml (T_BS lives there, not in a camchain)";
      return false;
    }
    YAML::Node data(YAML::NodeType::Sequence);
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) data.push_back(robot_from_camera.matrix()(r, c));
    }
    data.SetStyle(YAML::EmitterStyle::Flow);
    YAML::Node entry;
    entry["T_BS"]["cols"] = 4;
    entry["T_BS"]["rows"] = 4;
    entry["T_BS"]["data"] = data;
    YAML::Emitter emitted;
    emitted.SetDoublePrecision(17);
    emitted << entry;
    const std::string replacement = std::string(emitted.c_str()) + "\n";

    std::ifstream in(sensor, std::ios::binary);
    std::string line;
    std::string result;
    bool replaced = false, inside = false;
    while (std::getline(in, line)) {
      if (inside && !line.empty() && (line[0] == ' ' || line[0] == '\t')) continue;
      inside = false;
      if (!replaced && line.rfind("T_BS:", 0) == 0) {
        result += replacement;
        replaced = inside = true;
        continue;
      }
      result += line + "\n";
    }
    if (!replaced) result += replacement;

    const YAML::Node after = YAML::Load(result);
    bool same = after.IsMap() && after.size() == before.size() + (before["T_BS"] ? 0 : 1);
    for (const auto& kv : before) {
      const std::string key = kv.first.as<std::string>();
      if (key == "T_BS") continue;
      YAML::Emitter a, b;
      a << kv.second;
      b << after[key];
      same = same && std::string(a.c_str()) == b.c_str();
    }
    std::vector<double> written;
    if (after["T_BS"] && after["T_BS"]["data"])
      written = after["T_BS"]["data"].as<std::vector<double>>();
    same = same && written.size() == 16;
    for (size_t i = 0; same && i < 16; ++i) {
      same = written[i] ==
             robot_from_camera.matrix()(static_cast<int>(i / 4), static_cast<int>(i % 4));
    }
    if (!same) {
      *error = sensor.string() +
               ": T_BS could not be replaced in place (its layout is not "
               "'T_BS:' at column 0 with indented lines after it); not rewritten";
      return false;
    }
    *text = std::move(result);
  } catch (const YAML::Exception& e) {
    *error = sensor.string() + ": " + e.msg;
    return false;
  }
  return true;
}

// A view of the target lying flat at s's pose: its points (x, y, 0) turned
// by yaw, then moved, into the robot frame.
MountView FlatView(const ViewSpec& s, std::vector<Eigen::Vector2d> corners,
                   const std::vector<Eigen::Vector3d>& points_in_target) {
  MountView v;
  v.corners_px = std::move(corners);
  const Eigen::Rotation2Dd turn(s.yaw);
  for (const Eigen::Vector3d& p : points_in_target) {
    const Eigen::Vector2d xy = turn * p.head<2>() + Eigen::Vector2d(s.x, s.y);
    v.points_in_robot.emplace_back(xy.x(), xy.y(), 0.0);
  }
  return v;
}

// OpenCV orders a checkerboard's corners from the image alone, so the order
// may be that of the board turned by a half turn or flipped over (as a
// board seen from behind); on the floor it lies face up: the one of the
// four orders of v that this view alone fits best.
MountView FaceUpOrder(const Camera& camera, const CalibrationTarget& target, const MountView& v,
                      double initial_height) {
  const int cols = target.cols, rows = target.rows;
  double best = std::numeric_limits<double>::infinity();
  MountView chosen = v;
  std::string error;
  for (int flip = 0; flip < 4; ++flip) {
    MountView candidate = v;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const int rr = (flip & 1) ? rows - 1 - r : r;
        const int cc = (flip & 2) ? cols - 1 - c : c;
        candidate.corners_px[r * cols + c] = v.corners_px[rr * cols + cc];
      }
    }
    const auto fit = EstimateMount(camera, {candidate}, initial_height, &error);
    if (fit && fit->rms_px < best) {
      best = fit->rms_px;
      chosen = std::move(candidate);
    }
  }
  return chosen;
}

}  // namespace

int RunCalibrateExtrinsics(const ExtrinsicsCommand& command, std::ostream& out, std::ostream& err) {
  std::string error;
  std::vector<NamedCamera> cameras;
  CalibrationTarget target;
  std::vector<ViewSpec> specs;
  if (!LoadCamchain(command.camera, &cameras, &error) ||
      !LoadTarget(command.target, &target, &error) || !LoadViews(command.views, &specs, &error)) {
    err << "error: " << error << "\n";
    return kExitRefused;
  }
  auto detector = TargetDetector::Create(target, &error);
  if (!detector) {
    err << "error: " << command.target.string() << ": " << error << "\n";
    return kExitRefused;
  }
  std::vector<MountView> views;
  for (size_t k = 0; k < specs.size(); ++k) {
    const ViewSpec& s = specs[k];
    const cv::Mat gray = cv::imread(s.image.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) {
      err << "error: " << s.image.string() << ": cannot read the image\n";
      return kExitRefused;
    }
    const Camera& camera = cameras[0].camera;
    if (camera.width > 0 && (gray.cols != camera.width || gray.rows != camera.height)) {
      err << "error: " << s.image.string() << ": is " << gray.cols << "x" << gray.rows << ", "
          << command.camera.string() << " says " << camera.width << "x" << camera.height
          << " (resolution)\n";
      return kExitRefused;
    }
    std::vector<Eigen::Vector2d> corners;
    std::vector<Eigen::Vector3d> points;
    if (auto c = detector->Detect(gray)) {
      corners = std::move(c->corners_px);
      points = std::move(c->points_in_target);
    }
    err << "[" << k + 1 << "/" << specs.size() << "] " << s.image.string() << ": "
        << (corners.empty() ? "target not found" : std::to_string(corners.size()) + " corners")
        << "\n";
    if (corners.empty()) continue;
    MountView v = FlatView(s, std::move(corners), points);
    if (target.type == CalibrationTarget::Type::kCheckerboard) {
      v = FaceUpOrder(cameras[0].camera, target, v, command.initial_height);
    }
    views.push_back(std::move(v));
  }
  const auto mount = EstimateMount(cameras[0].camera, views, command.initial_height, &error);
  if (!mount) {
    err << "error: " << error << "\n";
    return kExitFailure;
  }
  if (!(mount->rms_px <= kMaxMountRmsPx)) {
    char why[256];
    std::snprintf(why, sizeof(why),
                  "the fit failed: RMS %.3g px over %d corners, more than %.3g px (do the views' "
                  "target_pose and the camera match the images?); %s not rewritten",
                  mount->rms_px, mount->corners, kMaxMountRmsPx, command.camera.string().c_str());
    err << "error: " << why << "\n";
    return kExitFailure;
  }
  std::string text;
  if (!WithMount(command.camera, DownLookingMount(mount->height, mount->yaw), &text, &error) ||
      !WriteFileAtomically(command.camera, text, &error)) {
    err << "error: " << error << "\n";
    return kExitFailure;
  }
  char line[256];
  std::snprintf(line, sizeof(line),
                "height %.4f +- %.4f m, yaw %.4f +- %.4f rad, RMS %.3f px over %d corners in %zu "
                "views; T_BS written to %s\n",
                mount->height, mount->height_stddev, mount->yaw, mount->yaw_stddev, mount->rms_px,
                mount->corners, views.size(), command.camera.string().c_str());
  (command.json ? err : out) << line;
  if (command.json) {
    std::snprintf(line, sizeof(line),
                  "{\"height\":%.6g,\"height_stddev\":%.6g,\"yaw\":%.6g,\"yaw_stddev\":%.6g,"
                  "\"rms_px\":%.6g,\"corners\":%d,\"views\":%zu}\n",
                  mount->height, mount->height_stddev, mount->yaw, mount->yaw_stddev, mount->rms_px,
                  mount->corners, views.size());
    out << line;
  }
  return kExitOk;
}

}  // namespace corral
