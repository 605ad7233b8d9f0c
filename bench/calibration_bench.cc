// The whole calibration on the real catadioptric image set found through
// CORRAL_DATA_DIR (omnidir-catadioptric-checkerboard, 15 of 18 images with a full board):
// Corral's Calibrate (Ceres, robust loss, outlier rounds, covariance) beside
// cv::omnidir::calibrate on the same detected corners, in one binary:
// BM_Calibrate/select chooses the distortion terms by 5-fold
// cross-validation (the default; 20 refits more), BM_Calibrate/all fits all
// four as cv::omnidir does; corners are detected once, outside the timed
// loops. And the whole job from the 18 image files: BM_CalibrateCommand,
// `corral calibrate --target ... --out ...` in process (read and detect on
// every hardware thread, calibrate with the default term selection, write
// the camchain), beside BM_OpencvOmnidirFromImages, OpenCV alone on one
// thread (imread, findChessboardCorners, cornerSubPix 5 x 5 as SOURCE.md's
// check did, cv::omnidir::calibrate); their CPU time is the whole process's
// (every thread's). After the table: the ratios of ours to cv::omnidir's wall
// and CPU time.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "corral/apps/commands.h"
#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
const fs::path kSet = fs::path(CORRAL_DATA_DIR) / "omnidir-catadioptric-checkerboard";

const std::vector<TargetView>& Views() {
  static const std::vector<TargetView> views = [] {
    std::vector<TargetView> out;
    CalibrationTarget board;
    board.cols = 6;
    board.rows = 9;
    board.col_spacing = board.row_spacing = 0.2;  // SOURCE.md
    for (int i = 1; i <= 18; ++i) {
      const std::string name = std::to_string(i) + ".jpg";
      const cv::Mat gray = cv::imread((kSet / "images" / name).string(), cv::IMREAD_GRAYSCALE);
      if (gray.empty()) continue;
      if (const auto corners = DetectCheckerboard(gray, board)) {
        out.push_back({name, *corners, board.Points()});
      }
    }
    return out;
  }();
  return views;
}

void BM_Calibrate(benchmark::State& state) {
  if (Views().size() < 10) {
    state.SkipWithError(("no data: " + kSet.string() + " (set CORRAL_DATA_DIR)").c_str());
    return;
  }
  CalibrationOptions options;
  options.width = 1280;
  options.height = 960;
  options.distortion = state.range(0) ? DistortionTerms::kSelect : DistortionTerms::kAll;
  double rms = 0;
  for (auto _ : state) {
    const CalibrationResult r = Calibrate(Views(), options);
    if (!r.success) state.SkipWithError(r.error.c_str());
    rms = r.rms_px;
    benchmark::DoNotOptimize(r);
  }
  state.counters["rms_px"] = rms;
  state.counters["views"] = static_cast<double>(Views().size());
}
BENCHMARK(BM_Calibrate)->ArgName("select")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_OpencvOmnidirCalibrate(benchmark::State& state) {
  if (Views().size() < 10) {
    state.SkipWithError(("no data: " + kSet.string() + " (set CORRAL_DATA_DIR)").c_str());
    return;
  }
  std::vector<cv::Mat> object, image;
  ToOpencvPoints(Views(), &object, &image);
  double rms = 0;
  for (auto _ : state) {
    cv::Mat K, xi, D, idx;
    std::vector<cv::Mat> rvecs, tvecs;
    rms = cv::omnidir::calibrate(
        object, image, cv::Size(1280, 960), K, xi, D, rvecs, tvecs, cv::omnidir::CALIB_FIX_SKEW,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-8), idx);
    benchmark::DoNotOptimize(K);
  }
  state.counters["rms_px"] = rms;
}
BENCHMARK(BM_OpencvOmnidirCalibrate)->Unit(benchmark::kMillisecond);

std::vector<fs::path> ImageFiles() {
  std::vector<fs::path> files;
  for (int i = 1; i <= 18; ++i) files.push_back(kSet / "images" / (std::to_string(i) + ".jpg"));
  return files;
}

void BM_CalibrateCommand(benchmark::State& state) {
  if (!fs::exists(kSet / "images" / "1.jpg")) {
    state.SkipWithError(("no data: " + kSet.string() + " (set CORRAL_DATA_DIR)").c_str());
    return;
  }
  const fs::path dir =
      fs::temp_directory_path() / ("corral_calibration_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "target.yaml") << "target_type: 'checkerboard'\ntargetCols: 6\n"
                                        "targetRows: 9\nrowSpacingMeters: 0.2\n"
                                        "colSpacingMeters: 0.2\n";
  CalibrateCommand command;
  command.target = dir / "target.yaml";
  command.images = ImageFiles();
  command.out = dir / "camchain.yaml";
  for (auto _ : state) {
    std::ostringstream out, err;
    if (RunCalibrate(command, out, err) != kExitOk) {
      state.SkipWithError(("corral calibrate: " + err.str()).c_str());
      break;
    }
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_CalibrateCommand)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_OpencvOmnidirFromImages(benchmark::State& state) {
  if (!fs::exists(kSet / "images" / "1.jpg")) {
    state.SkipWithError(("no data: " + kSet.string() + " (set CORRAL_DATA_DIR)").c_str());
    return;
  }
  const cv::Size board(6, 9);
  double rms = 0, views = 0;
  for (auto _ : state) {
    std::vector<cv::Mat> object, image;
    cv::Size size;
    for (const fs::path& file : ImageFiles()) {
      const cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
      std::vector<cv::Point2f> corners;
      if (gray.empty() || !cv::findChessboardCorners(gray, board, corners)) continue;
      cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
      size = gray.size();
      // n x 1 points, doubles, x fastest (6 per row, 0.2 apart).
      const int n = static_cast<int>(corners.size());
      cv::Mat o(n, 1, CV_64FC3), m(n, 1, CV_64FC2);
      for (int i = 0; i < n; ++i) {
        o.at<cv::Vec3d>(i) = cv::Vec3d(0.2 * (i % board.width), 0.2 * (i / board.width), 0.0);
        m.at<cv::Vec2d>(i) = cv::Vec2d(corners[i].x, corners[i].y);
      }
      object.push_back(o);
      image.push_back(m);
    }
    cv::Mat K, xi, D, idx;
    std::vector<cv::Mat> rvecs, tvecs;
    rms = cv::omnidir::calibrate(
        object, image, size, K, xi, D, rvecs, tvecs, cv::omnidir::CALIB_FIX_SKEW,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-8), idx);
    views = static_cast<double>(object.size());
    benchmark::DoNotOptimize(K);
  }
  state.counters["rms_px"] = rms;
  state.counters["views"] = views;
}
BENCHMARK(BM_OpencvOmnidirFromImages)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>&) {
    return std::vector<std::pair<std::string, std::string>>{
        {"BM_Calibrate/select:0", "BM_OpencvOmnidirCalibrate"},
        {"BM_Calibrate/select:1", "BM_OpencvOmnidirCalibrate"},
        {"BM_CalibrateCommand", "BM_OpencvOmnidirFromImages"}};
  });
}
