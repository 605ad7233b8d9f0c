// Replay pictures drawn with OpenCV.
#include "replay_pictures.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/viz/video.h"

namespace corral {
namespace {

constexpr double kDeg = 180 / std::numbers::pi;
const cv::Scalar kInk(40, 40, 40), kMuted(150, 150, 150), kWhite(255, 255, 255);

// A colour per robot, BGR, from the team's collar.
cv::Scalar RobotColour(const Team& team, int id) {
  const RobotLook* look = team.Robot(id);
  if (!look) return kInk;
  return cv::Scalar(look->collar.colour.b, look->collar.colour.g, look->collar.colour.r);
}

void Label(cv::Mat& img, const std::string& text, cv::Point at, double scale, cv::Scalar colour,
           int thick = 1) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv::LINE_AA);
}

// Writes an image beside `path` and renames it into place.
bool WritePng(const cv::Mat& image, const std::filesystem::path& path, std::string* error) {
  std::filesystem::path tmp = path;
  tmp.replace_filename(path.stem().string() + ".tmp.png");
  if (!cv::imwrite(tmp.string(), image)) {
    *error = path.string() + ": cannot be written";
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    *error = path.string() + ": cannot be written";
    return false;
  }
  return true;
}

// A time series panel: x = time [s], y = value, with an optional band.
struct Panel {
  cv::Rect box;
  double t0, t1, y0, y1;
  cv::Point At(double t, double y) const {
    const double u = (t - t0) / std::max(1e-9, t1 - t0), v = (y - y0) / std::max(1e-9, y1 - y0);
    return {
        box.x + static_cast<int>(std::lround(u * box.width)),
        box.y + box.height - static_cast<int>(std::lround(std::clamp(v, 0.0, 1.0) * box.height))};
  }
  void Frame(cv::Mat& img, const std::string& title) const {
    cv::rectangle(img, box, kMuted, 1);
    Label(img, title, {box.x, box.y - 4}, 0.42, kInk);
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3g", y1);
    Label(img, buf, {box.x - 50, box.y + 10}, 0.38, kMuted);
    std::snprintf(buf, sizeof(buf), "%.3g", y0);
    Label(img, buf, {box.x - 50, box.y + box.height}, 0.38, kMuted);
  }
};

}  // namespace

bool PlotReplay(const ReplayReport& report, double bound_k, const std::filesystem::path& path,
                std::string* error) {
  if (report.steps.empty()) {
    *error = path.string() + ": nothing to plot (the replay kept no steps)";
    return false;
  }
  std::map<int, std::vector<const ReplayStep*>> by_robot;
  for (const ReplayStep& s : report.steps) by_robot[s.robot].push_back(&s);
  const double t0 = ToSeconds(report.steps.front().stamp);
  const double t1 = std::max(t0 + 1e-3, ToSeconds(report.steps.back().stamp));
  const int width = 1200, row = 210, top = 50, left = 70;
  cv::Mat img(top + row * static_cast<int>(by_robot.size()) + 30, width, CV_8UC3, kWhite);
  Label(img, "corral replay: the object as each robot estimates it, against ground truth",
        {left, 30}, 0.6, kInk, 1);
  int r = 0;
  for (const auto& [id, steps] : by_robot) {
    const int y = top + r++ * row;
    const int w = (width - left - 40) / 2 - 30;
    // Largest errors shown: the 95th percentile of the robot's, at least a little.
    double max_cm = 1, max_deg = 1;
    for (const ReplayScore& s : report.robots) {
      if (s.robot != id) continue;
      if (std::isfinite(s.object_position_err_cm.p95))
        max_cm = std::max(1.0, 2 * s.object_position_err_cm.p95);
      if (std::isfinite(s.object_orientation_err_deg.p95))
        max_deg = std::max(1.0, 2 * s.object_orientation_err_deg.p95);
    }
    const Panel pos{{left, y + 20, w, row - 80}, t0, t1, 0, max_cm};
    const Panel ang{{left + w + 70, y + 20, w, row - 80}, t0, t1, -max_deg, max_deg};
    cv::line(img, ang.At(t0, 0), ang.At(t1, 0), kMuted, 1);
    std::optional<cv::Point> last_pos, last_ang;
    for (const ReplayStep* s : steps) {
      if (!s->object_error) {
        last_pos = last_ang = std::nullopt;  // a gap in the series
        continue;
      }
      const double t = ToSeconds(s->stamp);
      const double band = bound_k * s->estimate.object->sigma_theta * kDeg;
      cv::line(img, ang.At(t, -band), ang.At(t, band), cv::Scalar(235, 210, 180), 3);
      const cv::Point p = pos.At(t, 100 * s->object_error->head<2>().norm());
      const cv::Point a = ang.At(t, s->object_error->z() * kDeg);
      if (last_pos) cv::line(img, *last_pos, p, kInk, 1, cv::LINE_AA);
      if (last_ang) cv::line(img, *last_ang, a, kInk, 1, cv::LINE_AA);
      cv::circle(img, a, 2, kInk, cv::FILLED, cv::LINE_AA);
      last_pos = p;
      last_ang = a;
    }
    pos.Frame(img, "robot " + std::to_string(id) + ": object position error [cm]");
    char title[80];
    std::snprintf(title, sizeof(title), "orientation error [deg], +-%.2f sigma band", bound_k);
    ang.Frame(img, title);
    // Verdict strip: green caged and agreed, red false caged, orange missed, grey neither.
    const cv::Rect strip(left, y + row - 50, width - left - 40, 14);
    for (size_t k = 0; k < steps.size(); ++k) {
      const ReplayStep* s = steps[k];
      const bool caged = s->control && s->control->closure_achieved;
      cv::Scalar c(225, 225, 225);
      if (caged && s->oracle_caged) c = cv::Scalar(80, 180, 60);
      if (caged && !s->oracle_caged) c = cv::Scalar(40, 40, 220);
      if (!caged && s->oracle_caged) c = cv::Scalar(60, 170, 240);
      const double ta = ToSeconds(s->stamp);
      const double tb = k + 1 < steps.size() ? ToSeconds(steps[k + 1]->stamp) : t1;
      const int xa = strip.x + static_cast<int>((ta - t0) / (t1 - t0) * strip.width);
      const int xb = strip.x + static_cast<int>((tb - t0) / (t1 - t0) * strip.width);
      cv::rectangle(img, cv::Rect(xa, strip.y, std::max(1, xb - xa), strip.height), c, cv::FILLED);
    }
    Label(img, "closure: green caged (oracle agrees), red FALSE caged, orange missed, grey open",
          {left, y + row - 20}, 0.4, kInk);
  }
  return WritePng(img, path, error);
}

}  // namespace corral

namespace corral {
namespace {

// World [m] -> panel pixels, y up.
struct TopDown {
  cv::Rect box;
  Vec2 lo, hi;
  double scale = 1;
  TopDown(cv::Rect b, Vec2 lo_in, Vec2 hi_in) : box(b), lo(lo_in), hi(hi_in) {
    scale = std::min(box.width / (hi.x() - lo.x()), box.height / (hi.y() - lo.y()));
  }
  cv::Point At(const Vec2& p) const {
    return {box.x + static_cast<int>(std::lround((p.x() - lo.x()) * scale)),
            box.y + box.height - static_cast<int>(std::lround((p.y() - lo.y()) * scale))};
  }
};

std::vector<cv::Point> Outline(const Footprint& shape, const Pose2& pose, const TopDown& view) {
  std::vector<cv::Point> pts;
  if (shape.polygon()) {
    for (const Vec2& v : shape.polygon()->vertices()) pts.push_back(view.At(pose * v));
  } else {
    const double r = std::max(0.02, shape.Reach());
    for (int k = 0; k < 24; ++k) {
      const double a = 2 * std::numbers::pi * k / 24;
      pts.push_back(view.At(pose * Vec2(r * std::cos(a), r * std::sin(a))));
    }
  }
  return pts;
}

// The 2-sigma ellipse of a position covariance given in the robot's frame.
void Ellipse(cv::Mat& img, const TopDown& view, const Vec2& centre, const Eigen::Matrix2d& cov,
             double robot_theta, const cv::Scalar& colour) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  if (eig.info() != Eigen::Success) return;
  const Eigen::Vector2d axes = 2 * eig.eigenvalues().cwiseMax(0).cwiseSqrt() * view.scale;
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  const double angle = -(std::atan2(major.y(), major.x()) + robot_theta) * kDeg;
  cv::ellipse(
      img, view.At(centre),
      cv::Size(std::max(1, static_cast<int>(axes[1])), std::max(1, static_cast<int>(axes[0]))),
      angle, 0, 360, colour, 1, cv::LINE_AA);
}

}  // namespace

bool WriteReplayVideo(const ReplayReport& report, const Dataset& dataset, const Team& team,
                      const std::filesystem::path& path, std::string* error) {
  if (report.steps.empty() || report.steps.front().image.empty()) {
    *error = path.string() + ": nothing to show (the replay kept no steps)";
    return false;
  }
  std::vector<std::vector<const ReplayStep*>> instants;
  for (const ReplayStep& s : report.steps) {
    if (instants.empty() || instants.back().front()->stamp != s.stamp) instants.emplace_back();
    instants.back().push_back(&s);
  }
  std::vector<int> robots;
  for (const ReplayScore& s : report.robots) robots.push_back(s.robot);
  // Layout: the cameras in a row, the top-down view below.
  const cv::Mat& first = report.steps.front().image;
  const int tile_h = 300, tile_w = (first.cols * tile_h / first.rows) & ~1;
  const int width = std::max<int>(tile_w * robots.size(), 800) & ~1, map_h = 480;
  const int height = (tile_h + map_h + 30) & ~1;
  // Bounds of everything that moves, and the goal.
  Vec2 lo(1e9, 1e9), hi(-1e9, -1e9);
  auto grow = [&](const Vec2& p, double r) {
    lo = lo.cwiseMin(p - Vec2(r, r));
    hi = hi.cwiseMax(p + Vec2(r, r));
  };
  for (const GroundTruthSample& g : dataset.GroundTruth()) grow(g.pose.t, 0.5);
  if (team.scene.goal) grow(*team.scene.goal, 0.4);
  if (!(hi.x() > lo.x())) grow(Vec2::Zero(), 1.0);
  const TopDown view(cv::Rect(10, tile_h + 30, width - 20, map_h - 10), lo, hi);
  std::optional<VideoWriter> video = VideoWriter::Open(
      path, width, height,
      std::max(1, static_cast<int>(std::lround(dataset.Sensor(robots[0]).rate_hz))),
      VideoWriter::PixelFormat::kBgr24, error);
  if (!video) return false;
  cv::Mat canvas(height, width, CV_8UC3);
  for (const auto& steps : instants) {
    canvas.setTo(kWhite);
    const Nanoseconds now = steps.front()->stamp;
    for (const ReplayStep* s : steps) {
      const auto slot = std::find(robots.begin(), robots.end(), s->robot) - robots.begin();
      cv::Mat tile;
      cv::resize(DrawDetections(s->image, s->detections), tile, cv::Size(tile_w, tile_h), 0, 0,
                 cv::INTER_AREA);
      tile.copyTo(canvas(cv::Rect(static_cast<int>(slot) * tile_w, 0, tile_w, tile_h)));
      const std::string mode = s->control ? ToString(s->control->mode) : "no object";
      Label(canvas,
            "robot " + std::to_string(s->robot) + ": " + mode +
                (s->control && s->control->closure_achieved ? ", closure" : ""),
            {static_cast<int>(slot) * tile_w + 8, tile_h - 10}, 0.5, kWhite, 1);
    }
    char title[160];
    std::snprintf(title, sizeof(title),
                  "t = %.2f s   grey: ground truth   colours: each robot's estimates (2 sigma)",
                  ToSeconds(now));
    Label(canvas, title, {10, tile_h + 20}, 0.5, kInk);
    for (double x = std::ceil(lo.x() * 2) / 2; x <= hi.x(); x += 0.5) {
      cv::line(canvas, view.At({x, lo.y()}), view.At({x, hi.y()}), cv::Scalar(235, 235, 235));
    }
    for (double y = std::ceil(lo.y() * 2) / 2; y <= hi.y(); y += 0.5) {
      cv::line(canvas, view.At({lo.x(), y}), view.At({hi.x(), y}), cv::Scalar(235, 235, 235));
    }
    if (team.scene.goal) {
      cv::circle(canvas, view.At(*team.scene.goal),
                 static_cast<int>(team.goal_marker.radius * view.scale), cv::Scalar(60, 170, 40), 2,
                 cv::LINE_AA);
    }
    if (const auto o = dataset.GroundTruthAt("object", now)) {
      cv::fillPoly(canvas, std::vector{Outline(team.scene.object, *o, view)},
                   cv::Scalar(200, 200, 200));
    }
    for (const Robot& r : team.scene.robots) {
      if (const auto p = dataset.GroundTruthAt("robot" + std::to_string(r.id), now)) {
        cv::fillPoly(canvas, std::vector{Outline(r.footprint, *p, view)},
                     cv::Scalar(200, 200, 200));
      }
    }
    for (const ReplayStep* s : steps) {
      if (!s->world_from_robot) continue;
      const Pose2& w = *s->world_from_robot;
      const cv::Scalar c = RobotColour(team, s->robot);
      if (s->estimate.object) {
        const ObjectEstimate& o = *s->estimate.object;
        const Pose2 pose = w * Pose2(o.position, o.theta);
        cv::polylines(canvas, std::vector{Outline(team.scene.object, pose, view)}, true, c, 2,
                      cv::LINE_AA);
        Ellipse(canvas, view, pose.t, o.position_covariance, w.theta, c);
      }
      for (const NeighbourEstimate& n : s->estimate.neighbours) {
        const Pose2 pose = w * n.estimate.robot.pose;
        cv::polylines(canvas, std::vector{Outline(n.estimate.robot.footprint, pose, view)}, true, c,
                      1, cv::LINE_AA);
        Ellipse(canvas, view, pose.t, n.estimate.covariance.topLeftCorner<2, 2>(), w.theta, c);
      }
      cv::drawMarker(canvas, view.At(w.t), c, cv::MARKER_CROSS, 10, 2);
    }
    if (!video->Write(canvas.data)) break;
  }
  return video->Finish(error);
}

}  // namespace corral
