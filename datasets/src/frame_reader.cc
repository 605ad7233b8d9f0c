// Frames decoded in order, inline or by a bounded read-ahead thread.
#include "corral/datasets/frame_reader.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "corral/base/check.h"
#include "corral/base/cpu_time.h"
#include "png_rgb.h"

namespace corral {

DecodedFrame DecodeFrame(const CameraFrame& frame) {
  DecodedFrame d;
  d.frame = frame;
  // Only a regular file is opened: a directory or a FIFO never reaches the
  // decoders (nor blocks the reader).
  if (const std::string why = FrameFileProblem(frame.image); !why.empty()) {
    d.error = frame.image.string() + ": " + why;
    return d;
  }
  // The datasets' 8-bit RGB PNGs without libpng's and cv::imread's layers;
  // any other file, or a broken one, through cv::imread as before.
  std::ifstream in(frame.image, std::ios::binary | std::ios::ate);
  std::vector<uint8_t> bytes(in ? static_cast<size_t>(std::max<std::streamoff>(in.tellg(), 0)) : 0);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!in || !internal::DecodePngRgb(bytes, &d.image)) {
    d.image.release();
    try {
      d.image = cv::imread(frame.image.string(), cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      d.image.release();  // a decoder that throws: unreadable, as one that returns nothing
    }
  }
  if (d.image.empty()) d.error = frame.image.string() + ": cannot be read as an image";
  return d;
}

bool FrameReader::Options::IsValid(std::string* error) const {
  if (prefetch < 0) {
    *error = "prefetch: must be >= 0 [frames]";
    return false;
  }
  return true;
}

FrameReader::FrameReader(std::vector<CameraFrame> frames, const Options& options)
    : frames_(std::move(frames)), prefetch_(static_cast<size_t>(std::max(options.prefetch, 0))) {
  std::string error;
  CORRAL_CHECK(options.IsValid(&error), error.c_str());
  if (prefetch_ > 0) {
    ready_.emplace(prefetch_);
    thread_ = std::thread([this] { Run(); });
  }
}

FrameReader::~FrameReader() {
  if (thread_.joinable()) {
    ready_->Close();  // a thread waiting for room gives up; the frames left are dropped
    thread_.join();
  }
}

void FrameReader::Run() {
  for (const CameraFrame& frame : frames_) {
    DecodedFrame d = DecodeFrame(frame);
    const bool failed = !d.error.empty();
    // Stored before the frame is handed over: a caller that has the frame
    // reads a CPU time that includes its decoding.
    thread_cpu_s_ = ThreadCpuSeconds();
    if (!ready_->Push(std::move(d)) || failed) break;
  }
  ready_->Close();
}

double FrameReader::thread_cpu_seconds() const { return thread_cpu_s_; }

std::optional<DecodedFrame> FrameReader::Next() {
  if (failed_ || next_ >= frames_.size()) return std::nullopt;
  DecodedFrame d;
  if (prefetch_ == 0) {
    d = DecodeFrame(frames_[next_]);
  } else {
    std::optional<DecodedFrame> ready = ready_->Pop();
    if (!ready) return std::nullopt;
    d = *std::move(ready);
  }
  ++next_;
  failed_ = !d.error.empty();
  return d;
}

}  // namespace corral
