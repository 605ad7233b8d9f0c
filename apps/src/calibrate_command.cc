// `corral calibrate`: intrinsic calibration of an omnidirectional or fisheye
// camera from target images, written as a Kalibr camchain, with a summary, a JSON
// line (docs/design.md, Formats) and a report picture.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"
#include "corral/perception/camchain.h"
#include "corral/viz/output_path.h"
#include "json_writer.h"

namespace corral {

namespace fs = std::filesystem;

namespace {

// Number of camchain intrinsics per model; the remaining parameters are the
// distortion coefficients.
int IntrinsicCount(const Camera& camera) {
  const std::string_view name = camera.ModelName();
  if (name == "omni") return 5;
  if (name == "ds" || name == "eucm") return 6;
  return 4;  // kb, pinhole: [fu, fv, pu, pv], then k1..k4
}

void Numbers(JsonWriter& json, const Eigen::VectorXd& v, int begin, int end) {
  json.BeginArray();
  for (int i = begin; i < end; ++i) json.Number(v[i]);
  json.EndArray();
}

std::string Fmt(const char* format, double value) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), format, value);
  return buf;
}

cv::Scalar ViewColour(size_t k, size_t n) {
  cv::Mat hsv(1, 1, CV_8UC3,
              cv::Scalar(static_cast<int>(170.0 * k / std::max<size_t>(1, n)), 220, 200));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0);
  return cv::Scalar(c[0], c[1], c[2]);
}

// The report: the image area with every detected corner (one colour per
// used view, grey for rejected views, red for outlier corners) and its
// residual vector magnified, then per-image RMS bars; like Kalibr's report.
cv::Mat ReportImage(const CalibrationResult& r, const std::vector<TargetView>& views) {
  const double scale = 1000.0 / std::max(r.camera.width, r.camera.height);
  const int w = static_cast<int>(r.camera.width * scale);
  const int h = static_cast<int>(r.camera.height * scale);
  const int margin = 50, bars_h = 280;
  cv::Mat img(h + bars_h + 3 * margin, w + 2 * margin, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Point2d origin(margin, margin);
  cv::rectangle(img, origin, origin + cv::Point2d(w, h), cv::Scalar(80, 80, 80), 1);
  // Arrows: the 95th percentile inlier residual is drawn 20 px long.
  std::vector<double> norms;
  for (const ViewResult& v : r.views) {
    for (size_t i = 0; i < v.residuals_px.size(); ++i) {
      if (v.used && v.inlier[i]) norms.push_back(v.residuals_px[i].norm());
    }
  }
  std::sort(norms.begin(), norms.end());
  const double p95 = norms.empty() ? 1.0 : std::max(1e-6, norms[norms.size() * 95 / 100]);
  const double magnify = 20.0 / p95;
  for (size_t k = 0; k < r.views.size(); ++k) {
    const ViewResult& v = r.views[k];
    const cv::Scalar colour = v.used ? ViewColour(k, r.views.size()) : cv::Scalar(180, 180, 180);
    for (size_t i = 0; i < views[k].corners_px.size(); ++i) {
      const cv::Point2d at =
          origin + scale * cv::Point2d(views[k].corners_px[i][0], views[k].corners_px[i][1]);
      const bool outlier = v.used && !v.inlier[i];
      cv::circle(img, at, 2, outlier ? cv::Scalar(0, 0, 255) : colour, cv::FILLED, cv::LINE_AA);
      if (i < v.residuals_px.size() && v.residuals_px[i].allFinite() && v.used) {
        const Eigen::Vector2d e = magnify * v.residuals_px[i];
        cv::line(img, at, at + cv::Point2d(e[0], e[1]), outlier ? cv::Scalar(0, 0, 255) : colour, 1,
                 cv::LINE_AA);
      }
    }
  }
  const auto text = [&](const std::string& s, cv::Point2d at, double size = 0.5) {
    cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  };
  text(std::string(r.camera.ModelName()) + " model, RMS " + Fmt("%.3f px", r.rms_px) + ", " +
           std::to_string(r.views_used) + "/" + std::to_string(r.views.size()) +
           " views with a detected target used; residuals x" + Fmt("%.0f", magnify) +
           " (outliers red)",
       origin + cv::Point2d(0, -15));
  // Per-image RMS bars.
  double max_rms = 0;
  for (const ViewResult& v : r.views) max_rms = std::max(max_rms, v.rms_px);
  max_rms = std::max(max_rms, 1e-6);
  const cv::Point2d base(margin, h + 2 * margin + bars_h);
  const double bar_w = static_cast<double>(w) / std::max<size_t>(1, r.views.size());
  cv::line(img, base, base + cv::Point2d(w, 0), cv::Scalar(0, 0, 0), 1);
  for (size_t k = 0; k < r.views.size(); ++k) {
    const ViewResult& v = r.views[k];
    const double bh = (bars_h - 40) * v.rms_px / max_rms;
    const cv::Point2d left = base + cv::Point2d(k * bar_w + 0.15 * bar_w, 0);
    cv::rectangle(img, left, left + cv::Point2d(0.7 * bar_w, -bh),
                  v.used ? ViewColour(k, r.views.size()) : cv::Scalar(180, 180, 180), cv::FILLED);
    text(v.used ? Fmt("%.2f", v.rms_px) : "rej", left + cv::Point2d(0, -bh - 5), 0.35);
  }
  text("per-image RMS [px], max " + Fmt("%.3f", max_rms), base + cv::Point2d(0, -bars_h + 5));
  const cv::Point2d mean_at = base + cv::Point2d(0, -(bars_h - 40) * r.rms_px / max_rms);
  cv::line(img, mean_at, mean_at + cv::Point2d(w, 0), cv::Scalar(0, 0, 200), 1, cv::LINE_AA);
  return img;
}

bool WriteReport(const fs::path& path, const cv::Mat& img, std::string* error) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) {
    *error = path.string() + ": cannot encode the report";
    return false;
  }
  return WriteFileAtomically(path, std::string(png.begin(), png.end()), error);
}

}  // namespace

std::string CalibrationJson(const CalibrationResult& result, const std::vector<std::string>& images,
                            const std::vector<std::string>& rejections) {
  const Eigen::VectorXd p = result.camera.Params();
  const int n = IntrinsicCount(result.camera);
  JsonWriter json;
  json.BeginObject().Key("model").String(result.camera.ModelName());
  json.Key("rms_px").Number(result.rms_px);
  json.Key("images_used").Int(result.views_used);
  json.Key("images_rejected").BeginArray();
  for (size_t i = 0; i < images.size(); ++i) {
    if (rejections[i].empty()) continue;
    json.BeginObject()
        .Key("image")
        .String(images[i])
        .Key("reason")
        .String(rejections[i])
        .EndObject();
  }
  json.EndArray();
  json.Key("intrinsics");
  Numbers(json, p, 0, n);
  json.Key("distortion");
  Numbers(json, p, n, static_cast<int>(p.size()));
  json.Key("stddev").BeginObject().Key("intrinsics");
  Numbers(json, result.stddev, 0, n);
  json.Key("distortion");
  Numbers(json, result.stddev, n, static_cast<int>(p.size()));
  json.EndObject();
  if (result.camera.ModelName() == "omni")
    json.Key("distortion_terms").String(Name(result.distortion));
  json.EndObject();
  return json.str();
}

namespace {

// The model and distortion terms of --model and --distortion; false with
// the reason on err.
bool ParseModel(const CalibrateCommand& command, CalibrationOptions* options, std::ostream& err) {
  const std::map<std::string, CalibrationModel> models = {{"omni", CalibrationModel::kUnified},
                                                          {"ds", CalibrationModel::kDoubleSphere},
                                                          {"kb", CalibrationModel::kKannalaBrandt},
                                                          {"eucm", CalibrationModel::kEucm}};
  if (!models.count(command.model)) {
    err << "error: --model: unknown model '" << command.model << "' (omni, ds, kb or eucm)\n";
    return false;
  }
  options->model = models.at(command.model);
  const std::map<std::string, DistortionTerms> terms = {{"select", DistortionTerms::kSelect},
                                                        {"all", DistortionTerms::kAll},
                                                        {"radial", DistortionTerms::kRadial},
                                                        {"k1", DistortionTerms::kK1},
                                                        {"none", DistortionTerms::kNone}};
  if (!terms.count(command.distortion)) {
    err << "error: --distortion: unknown terms '" << command.distortion
        << "' (select, all, radial, k1 or none)\n";
    return false;
  }
  options->distortion = terms.at(command.distortion);
  return true;
}

// The --sensor file's text and resolution, read before the work; false
// with the reason on err when it is not a readable sensor.yaml.
bool ReadSensorFile(const fs::path& sensor, std::string* sensor_text,
                    std::optional<std::pair<int, int>>* sensor_size, std::ostream& err) {
  std::ifstream in(sensor, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    err << "error: --sensor: " << sensor.string() << ": " << e.msg << "\n";
    return false;
  }
  if (!in || !root.IsMap() || !root["sensor_type"]) {
    err << "error: --sensor: " << sensor.string()
        << ": not a readable sensor.yaml (sensor_type missing)\n";
    return false;
  }
  *sensor_text = text.str();
  const YAML::Node res = root["resolution"];
  if (res && (!res.IsSequence() || res.size() != 2)) {
    err << "error: --sensor: " << sensor.string() << ": resolution: expected [width, height]\n";
    return false;
  }
  if (res) *sensor_size = {res[0].as<int>(-1), res[1].as<int>(-1)};
  return true;
}

// The target's views in the images, detected on every hardware thread
// (DetectInImages), with [k/N] progress on err in the images' order: per
// image its file name and, when the target was not found, the rejection; the
// image index of each view; the images' size into options. A detection
// failure rejects the image; a target whose detector cannot be made (named
// by target_file), an unreadable image or a size mismatch refuses the whole
// run (false, the reason on err).
bool DetectViews(const std::vector<fs::path>& images, const fs::path& target_file,
                 const CalibrationTarget& target, CalibrationOptions* options,
                 std::vector<TargetView>* views, std::vector<size_t>* view_image,
                 std::vector<std::string>* names, std::vector<std::string>* rejections,
                 std::ostream& err) {
  const size_t n = images.size();
  names->assign(n, "");
  rejections->assign(n, "");
  bool refused = false;
  const auto done = [&](size_t k, const ImageTarget& image) {
    const fs::path& path = images[k];
    (*names)[k] = path.filename().string();
    if (!image.read) {
      err << "error: " << path.string() << ": cannot read the image\n";
      refused = true;
      return false;
    }
    if (options->width == 0) {
      options->width = image.width;
      options->height = image.height;
    } else if (image.width != options->width || image.height != options->height) {
      err << "error: " << path.string() << ": image size " << image.width << "x" << image.height
          << " differs from the first image's " << options->width << "x" << options->height << "\n";
      refused = true;
      return false;
    }
    err << "[" << k + 1 << "/" << n << "] " << path.string() << ": ";
    if (!image.corners) {
      (*rejections)[k] = "target not found";
      err << "target not found\n";
      return true;
    }
    err << image.corners->corners_px.size() << " corners\n";
    views->push_back(
        TargetView{(*names)[k], image.corners->corners_px, image.corners->points_in_target});
    view_image->push_back(k);
    return true;
  };
  std::string error;
  const int threads = static_cast<int>(std::thread::hardware_concurrency());
  if (!DetectInImages(target, images, threads, done, &error)) {
    err << "error: " << target_file.string() << ": " << error << "\n";
    return false;
  }
  return !refused;
}

// The fit's outputs: the report on `summary`, the camchain, the sensor.yaml
// and the report picture; false with the reason on err.
bool WriteCalibration(const CalibrateCommand& command, const CalibrationResult& result,
                      const std::vector<TargetView>& views, const std::vector<std::string>& names,
                      const std::vector<std::string>& rejections, const std::string& sensor_text,
                      std::ostream& summary, std::ostream& err) {
  summary << result.FullReport();
  for (size_t k = 0; k < names.size(); ++k) {
    if (rejections[k] == "target not found") {
      summary << "  " << names[k]
              << std::string(names[k].size() < 24 ? 24 - names[k].size() : 0, ' ')
              << " rejected  target not found\n";
    }
  }
  std::string error;
  if (!SaveCamchain(command.out, {{"cam0", result.camera}}, &error)) {
    err << "error: " << error << "\n";
    return false;
  }
  summary << "camchain: " << command.out.string() << "\n";
  if (command.sensor) {
    if (!WriteFileAtomically(*command.sensor, SensorYamlWithCamera(sensor_text, result.camera),
                             &error)) {
      err << "error: " << error << "\n";
      return false;
    }
    summary << "sensor: " << command.sensor->string() << "\n";
  }
  if (command.report) {
    if (!WriteReport(*command.report, ReportImage(result, views), &error)) {
      err << "error: " << error << "\n";
      return false;
    }
    summary << "report: " << command.report->string() << "\n";
  }
  return true;
}

}  // namespace

int RunCalibrate(const CalibrateCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.report, "--report", {".png"}, err)) return kExitRefused;
  CalibrationOptions options;
  if (!ParseModel(command, &options, err)) return kExitRefused;
  std::string error;
  std::string sensor_text;
  std::optional<std::pair<int, int>> sensor_size;  // the sensor.yaml's resolution
  if (command.sensor && !ReadSensorFile(*command.sensor, &sensor_text, &sensor_size, err)) {
    return kExitRefused;
  }
  CalibrationTarget target;
  if (!LoadTarget(command.target, &target, &error)) {
    err << "error: " << error << "\n";
    return kExitRefused;
  }
  if (command.images.empty()) {
    err << "error: no images given\n";
    return kExitRefused;
  }
  std::vector<TargetView> views;
  std::vector<size_t> view_image;  // image index of each view
  std::vector<std::string> names, rejections;
  if (!DetectViews(command.images, command.target, target, &options, &views, &view_image, &names,
                   &rejections, err)) {
    return kExitRefused;
  }
  if (views.empty()) {
    err << "error: the target was found in none of the " << command.images.size() << " images\n";
    return kExitFailure;
  }
  if (sensor_size && *sensor_size != std::pair(options.width, options.height)) {
    err << "error: --sensor: " << command.sensor->string() << ": resolution " << sensor_size->first
        << "x" << sensor_size->second << " differs from the images' " << options.width << "x"
        << options.height << "\n";
    return kExitRefused;
  }
  err << "calibrating the " << command.model << " model on " << views.size() << " images\n";
  const CalibrationResult result = Calibrate(views, options);
  for (size_t v = 0; v < views.size(); ++v) {
    if (!result.views.empty() && !result.views[v].used) {
      rejections[view_image[v]] = result.views[v].rejection;
    }
  }
  if (!result.success) {
    err << "error: calibration failed: " << result.error << "\n";
    return kExitFailure;
  }
  if (!WriteCalibration(command, result, views, names, rejections, sensor_text,
                        command.json ? err : out, err)) {
    return kExitFailure;
  }
  if (command.json) out << CalibrationJson(result, names, rejections) << "\n";
  return kExitOk;
}

}  // namespace corral
