// Benchmarks of `corral replay` on four robots at 1024 x 768: the dataset is
// rendered once by the project's renderer, in process, as `corral render
// examples/scenarios/rectangle-4-circles.yaml --size 1024x768 --duration 10`
// (10 Hz, 400 frames) into the build tree, and kept there for the next run;
// CORRAL_REPLAY_DATASET names another dataset instead (e.g. datasets/sample).
// BM_Replay/prefetch:0 decodes every PNG on the replay's thread, one core's
// whole job; BM_Replay/prefetch:4 four frames ahead on a second thread (the
// default). Real time is the wall time of a whole replay, CPU time the
// replay thread's. Counters: realtime_factor (the dataset's duration over
// the wall time), cpu_realtime_factor (over the replay thread's CPU time:
// the factor on one core of its own, whatever else the machine runs),
// setup_s (the wall time of building the robots' pipelines before the
// first frame, outside both factors), and
// that CPU time by stage [s]: read_cpu_s (reading and, without prefetch,
// decoding the frames), perception_cpu_s (tags and collars),
// estimation_cpu_s (estimator, closure test, controller), rest_cpu_s (the
// scoring against ground truth and the replay's own bookkeeping).
// The decoders on the same frames in the replay's order, nothing else:
// BM_DecodeFrames (the frame reader's DecodeFrame, what the replay runs),
// BM_DecodePng/libdeflate and its peer BM_DecodePng/zlib (the file read,
// then the decoder with each inflater), BM_DecodePngUnfilter (libdeflate, the
// rows unfiltered by SSE2 alone (1) and by the scalar code (2): the peers of
// the SIMD unfilter, whose Paeth rows are SSE4.1's) and
// BM_ImreadFrames (cv::imread).
// BM_DecodeRealFrames: camera images nobody here rendered (the public image
// sets under CORRAL_DATA_DIR: the OCamCalib urban fisheye and OpenCV fisheye
// stereo JPEGs, TUM-VI's raw fisheye frames scaled to 8 bits), each written
// as the recorder writes a frame (cv::imwrite, BGR, level 9) and decoded
// from memory by the PNG reader with each inflater (0 libdeflate, 1 zlib),
// by it with the scalar unfilter (2) and SSE2's alone (4), and by
// cv::imdecode (3); counters: the
// images' megapixels, their compression and the share of rows libpng
// filtered with Paeth (the slowest row filter to reverse: the renders above
// have few).
// After the table: the ratios of the decoders to their peers and of each
// replay to its bare decoding.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <zlib.h>

#include <opencv2/imgcodecs.hpp>

#include "../datasets/src/png_rgb.h"
#include "corral/apps/commands.h"
#include "corral/datasets/frame_reader.h"
#include "corral/pipeline/replay.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

// The rendered dataset's folder in the build tree.
const fs::path kRendered = fs::path(CORRAL_BENCH_DATA_DIR) / "rectangle-4-circles-1024x768-10s";

struct Fixture {
  fs::path dir;
  std::optional<Dataset> dataset;
  std::optional<Team> team;
  std::string error;  // why the dataset could not be used
};

// The dataset in CORRAL_REPLAY_DATASET, or the rendered one (rendered when
// it is not there yet: DatasetWriter writes the folder whole or not at all).
fs::path DatasetDir(std::string* error) {
  const char* dir = std::getenv("CORRAL_REPLAY_DATASET");
  if (dir && *dir) return dir;
  if (fs::exists(kRendered)) return kRendered;
  std::fprintf(stderr, "rendering %s (once)\n", kRendered.string().c_str());
  fs::create_directories(kRendered.parent_path());
  RenderCommand render;
  render.file = fs::path(CORRAL_SOURCE_DIR) / "examples" / "scenarios" / "rectangle-4-circles.yaml";
  render.out = kRendered;
  render.width = 1024;
  render.height = 768;
  render.duration = 10.0;
  std::ostringstream out, err;
  if (RunRender(render, out, err) != kExitOk) *error = "corral render: " + err.str();
  return kRendered;
}

const Fixture& GetFixture() {
  static const Fixture f = [] {
    Fixture f;
    f.dir = DatasetDir(&f.error);
    if (!f.error.empty()) return f;
    std::vector<DatasetProblem> problems;
    f.dataset = Dataset::Open(f.dir, &problems);
    if (!f.dataset) {
      f.error = problems.empty() ? f.dir.string() : problems[0].Message();
      return f;
    }
    std::vector<TeamDocument> teams = LoadTeams(f.dir / "team.yaml");
    if (teams.empty() || !teams[0].team) {
      f.error = (f.dir / "team.yaml").string() + ": no team";
      return f;
    }
    f.team = *teams[0].team;
    return f;
  }();
  return f;
}

// The whole replay per iteration, with the given prefetch.
void BM_Replay(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.team) return state.SkipWithError(f.error.c_str());
  ReplayOptions options;
  options.frames.prefetch = static_cast<int>(state.range(0));
  ReplayReport last;
  for (auto _ : state) {
    std::string error;
    std::optional<ReplayReport> r = Replay(*f.dataset, *f.team, options, nullptr, &error);
    if (!r) return state.SkipWithError(error.c_str());
    last = std::move(*r);
  }
  state.counters["realtime_factor"] = last.realtime_factor;
  state.counters["setup_s"] = last.setup_s;
  state.counters["cpu_realtime_factor"] = last.cpu_realtime_factor;
  state.counters["read_cpu_s"] = last.read_cpu_s;
  state.counters["perception_cpu_s"] = last.perception_cpu_s;
  state.counters["estimation_cpu_s"] = last.estimation_cpu_s;
  state.counters["rest_cpu_s"] =
      last.cpu_s - last.read_cpu_s - last.perception_cpu_s - last.estimation_cpu_s;
  state.counters["decode_thread_cpu_s"] = last.decode_cpu_s;
  state.counters["duration_s"] = last.duration_s;
  state.counters["frames"] = last.summary.frames;
}
BENCHMARK(BM_Replay)
    ->ArgName("prefetch")
    ->Arg(0)
    ->Arg(4)
    ->Iterations(2)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

// The real images as PNGs the recorder would write, with their raw size
// (filtered bytes) and rows filtered with Paeth, or why there are none.
struct RealFrames {
  std::vector<std::vector<uint8_t>> png;
  double filtered_bytes = 0, png_bytes = 0, rows = 0, paeth_rows = 0, pixels = 0;
  std::string error;
};

const RealFrames& GetRealFrames() {
  static const RealFrames r = [] {
    RealFrames r;
    const fs::path data(CORRAL_DATA_DIR);
    std::vector<fs::path> files;
    for (const char* set :
         {"ocamcalib-urban-fisheye", "opencv-fisheye-stereo-jy", "tumvi-fisheye-aprilgrid"}) {
      std::error_code ec;
      std::vector<fs::path> in_set;
      for (const auto& e : fs::recursive_directory_iterator(data / set, ec)) {
        const std::string ext = e.path().extension().string();
        if (ext == ".jpg" || ext == ".png") in_set.push_back(e.path());
      }
      std::sort(in_set.begin(), in_set.end());
      if (in_set.size() > 10) in_set.resize(10);
      files.insert(files.end(), in_set.begin(), in_set.end());
    }
    for (const fs::path& file : files) {
      cv::Mat image = cv::imread(file.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_COLOR);
      if (image.empty()) continue;
      if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 256);
      std::vector<uint8_t> png;
      cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 9});
      // The filter bytes of its rows, from the zlib stream of its IDAT chunks.
      std::vector<uint8_t> stream;
      for (size_t at = 8; at + 12 <= png.size();) {
        const size_t size = size_t{png[at]} << 24 | size_t{png[at + 1]} << 16 |
                            size_t{png[at + 2]} << 8 | size_t{png[at + 3]};
        if (std::memcmp(&png[at + 4], "IDAT", 4) == 0) {
          stream.insert(stream.end(), png.begin() + static_cast<std::ptrdiff_t>(at + 8),
                        png.begin() + static_cast<std::ptrdiff_t>(at + 8 + size));
        }
        at += 12 + size;
      }
      const size_t row = 1 + 3 * static_cast<size_t>(image.cols);
      std::vector<uint8_t> filtered(row * static_cast<size_t>(image.rows));
      uLongf size = filtered.size();
      if (uncompress(filtered.data(), &size, stream.data(), stream.size()) != Z_OK) continue;
      for (int y = 0; y < image.rows; ++y) r.paeth_rows += filtered[y * row] == 4 ? 1 : 0;
      r.rows += image.rows;
      r.filtered_bytes += static_cast<double>(filtered.size());
      r.png_bytes += static_cast<double>(png.size());
      r.pixels += image.total();
      r.png.push_back(std::move(png));
    }
    if (r.png.empty()) r.error = data.string() + ": none of the real image sets found";
    return r;
  }();
  return r;
}

// The real images decoded: 0 the PNG reader (libdeflate), 1 with zlib, 2
// with the scalar unfilter, 3 cv::imdecode, 4 with SSE2's unfilter alone.
void BM_DecodeRealFrames(benchmark::State& state) {
  const RealFrames& r = GetRealFrames();
  if (r.png.empty()) return state.SkipWithError(r.error.c_str());
  const int decoder = static_cast<int>(state.range(0));
  cv::Mat image;
  for (auto _ : state) {
    for (const std::vector<uint8_t>& png : r.png) {
      if (decoder == 3) {
        image = cv::imdecode(png, cv::IMREAD_COLOR);
      } else if (!internal::DecodePngRgb(png, &image,
                                         decoder == 1 ? internal::PngInflater::kZlib
                                                      : internal::PngInflater::kLibdeflate,
                                         decoder == 2   ? internal::PngUnfilter::kScalar
                                         : decoder == 4 ? internal::PngUnfilter::kSse2
                                                        : internal::PngUnfilter::kSimd)) {
        return state.SkipWithError("a real frame not decoded");
      }
      benchmark::DoNotOptimize(image.data);
    }
  }
  state.counters["frames"] = static_cast<double>(r.png.size());
  state.counters["Mpx"] = r.pixels * 1e-6;
  state.counters["compression"] = r.filtered_bytes / r.png_bytes;
  state.counters["paeth_rows"] = r.paeth_rows / r.rows;
}
BENCHMARK(BM_DecodeRealFrames)
    ->ArgName("decoder")
    ->DenseRange(0, 4)
    ->Iterations(3)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Every camera frame of the dataset in the order the replay reads them.
std::vector<CameraFrame> ReplayOrder(const Dataset& dataset) {
  std::vector<CameraFrame> frames;
  for (Dataset::Stream s = dataset.MergedFrames(); auto fr = s.Next();) frames.push_back(*fr);
  return frames;
}

// Every frame of the replay through DecodeFrame in its order, nothing else.
void BM_DecodeFrames(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  const std::vector<CameraFrame> frames = ReplayOrder(*f.dataset);
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      DecodedFrame d = DecodeFrame(frame);
      if (!d.error.empty()) return state.SkipWithError(d.error.c_str());
      benchmark::DoNotOptimize(d.image.data);
    }
  }
  state.counters["frames"] = static_cast<double>(frames.size());
}
BENCHMARK(BM_DecodeFrames)->Iterations(2)->UseRealTime()->Unit(benchmark::kSecond);

// The same frames, each file read whole and decoded by the PNG reader.
void DecodePngFrames(benchmark::State& state, internal::PngInflater inflater,
                     internal::PngUnfilter unfilter) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  const std::vector<CameraFrame> frames = ReplayOrder(*f.dataset);
  cv::Mat image;
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      // Read as DecodeFrame reads it: one read() of the whole file.
      std::ifstream in(frame.image, std::ios::binary | std::ios::ate);
      std::vector<uint8_t> bytes(static_cast<size_t>(std::max<std::streamoff>(in.tellg(), 0)));
      in.seekg(0);
      in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      image.release();  // a new image per frame, as DecodeFrame gives
      if (!internal::DecodePngRgb(bytes, &image, inflater, unfilter)) {
        return state.SkipWithError((frame.image.string() + ": not decoded").c_str());
      }
      benchmark::DoNotOptimize(image.data);
    }
  }
}

// With each inflater: 0 libdeflate, 1 zlib (the peer); SIMD unfiltering.
void BM_DecodePng(benchmark::State& state) {
  DecodePngFrames(
      state, state.range(0) ? internal::PngInflater::kZlib : internal::PngInflater::kLibdeflate,
      internal::PngUnfilter::kSimd);
}
BENCHMARK(BM_DecodePng)
    ->ArgName("zlib")
    ->Arg(0)
    ->Arg(1)
    ->Iterations(2)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

// libdeflate with the other unfilters, the peers of the widest (BM_DecodePng):
// 1 SSE2 alone, 2 scalar.
void BM_DecodePngUnfilter(benchmark::State& state) {
  DecodePngFrames(
      state, internal::PngInflater::kLibdeflate,
      state.range(0) == 1 ? internal::PngUnfilter::kSse2 : internal::PngUnfilter::kScalar);
}
BENCHMARK(BM_DecodePngUnfilter)
    ->ArgName("unfilter")
    ->DenseRange(1, 2)
    ->Iterations(2)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

// The same frames through cv::imread.
void BM_ImreadFrames(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  const std::vector<CameraFrame> frames = ReplayOrder(*f.dataset);
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      const cv::Mat image = cv::imread(frame.image.string(), cv::IMREAD_COLOR);
      if (image.empty()) return state.SkipWithError(frame.image.string().c_str());
      benchmark::DoNotOptimize(image.data);
    }
  }
}
BENCHMARK(BM_ImreadFrames)->Iterations(2)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  std::printf("dataset %s\n", corral::GetFixture().dir.string().c_str());
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>&) {
    return std::vector<std::pair<std::string, std::string>>{
        {"BM_DecodePng/zlib:0", "BM_DecodePng/zlib:1"},
        {"BM_DecodePng/zlib:0", "BM_DecodePngUnfilter/unfilter:1"},
        {"BM_DecodePng/zlib:0", "BM_DecodePngUnfilter/unfilter:2"},
        {"BM_DecodeFrames", "BM_ImreadFrames"},
        {"BM_DecodeRealFrames/decoder:0", "BM_DecodeRealFrames/decoder:1"},
        {"BM_DecodeRealFrames/decoder:0", "BM_DecodeRealFrames/decoder:2"},
        {"BM_DecodeRealFrames/decoder:0", "BM_DecodeRealFrames/decoder:3"},
        {"BM_DecodeRealFrames/decoder:0", "BM_DecodeRealFrames/decoder:4"},
        {"BM_Replay/prefetch:0", "BM_DecodeFrames"},
        {"BM_Replay/prefetch:4", "BM_Replay/prefetch:0"}};
  });
}
