// Frames decoded in order, inline or by a bounded read-ahead thread.
#include "corral/datasets/frame_reader.h"

#include <time.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "corral/control/check.h"
#include "png_rgb.h"

namespace corral {

double ThreadCpuSeconds() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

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
  if (prefetch_ > 0) thread_ = std::jthread([this](std::stop_token stop) { Run(stop); });
}

FrameReader::~FrameReader() {
  if (thread_.joinable()) {
    thread_.request_stop();
    changed_.notify_all();
    thread_.join();
  }
}

void FrameReader::Run(std::stop_token stop) {
  for (const CameraFrame& frame : frames_) {
    {
      std::unique_lock lock(mutex_);
      if (!changed_.wait(lock, stop, [&] { return ready_.size() < prefetch_; })) return;
    }
    DecodedFrame d = DecodeFrame(frame);
    const bool failed = !d.error.empty();
    {
      std::lock_guard lock(mutex_);
      ready_.push_back(std::move(d));
      if (failed) producer_done_ = true;
      thread_cpu_s_ = ThreadCpuSeconds();
    }
    changed_.notify_all();
    if (failed) return;
  }
  {
    std::lock_guard lock(mutex_);
    producer_done_ = true;
  }
  changed_.notify_all();
}

double FrameReader::thread_cpu_seconds() const {
  std::lock_guard lock(mutex_);
  return thread_cpu_s_;
}

std::optional<DecodedFrame> FrameReader::Next() {
  if (failed_ || next_ >= frames_.size()) return std::nullopt;
  DecodedFrame d;
  if (prefetch_ == 0) {
    d = DecodeFrame(frames_[next_]);
  } else {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return !ready_.empty() || producer_done_; });
    if (ready_.empty()) return std::nullopt;
    d = std::move(ready_.front());
    ready_.pop_front();
    lock.unlock();
    changed_.notify_all();
  }
  ++next_;
  failed_ = !d.error.empty();
  return d;
}

}  // namespace corral
