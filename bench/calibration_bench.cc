// The whole calibration on the real catadioptric images of ../shared/data
// (omnidir-catadioptric-checkerboard, 15 of 18 images with a full board):
// Corral's Calibrate (Ceres, robust loss, outlier rounds, covariance) beside
// cv::omnidir::calibrate on the same detected corners, in one binary:
// BM_Calibrate/select chooses the distortion terms by 5-fold
// cross-validation (the default; 20 refits more), BM_Calibrate/all fits all
// four as cv::omnidir does.
// Corners are detected once, outside the timed loops.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/imgcodecs.hpp>

#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"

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

}  // namespace
}  // namespace corral

BENCHMARK_MAIN();
