// A dataset's frames decoded in order, optionally on a second thread a few
// frames ahead of the one being processed, so that decoding PNGs overlaps the
// perception of the frame before.
#pragma once

#include <atomic>
#include <cstddef>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "corral/base/blocking_queue.h"
#include "corral/datasets/dataset.h"

namespace corral {

// One frame with its image, or why the image could not be had.
struct DecodedFrame {
  CameraFrame frame;
  cv::Mat image;      // 8-bit BGR (cv::IMREAD_COLOR); empty when error is set
  std::string error;  // "FILE: cannot be read as an image"; empty when decoded
};

// Decodes one frame's file as `corral replay` reads it (cv::IMREAD_COLOR).
DecodedFrame DecodeFrame(const CameraFrame& frame);

class FrameReader {
 public:
  struct Options {
    // Frames decoded ahead of the one returned, on a thread of the reader's
    // own: at most this many wait decoded while the thread decodes the next;
    // 0: each frame is decoded inside Next(), on the caller's thread.
    int prefetch = 4;

    bool IsValid(std::string* error) const;
  };

  // Reads `frames` in the given order. Aborts on invalid options.
  FrameReader(std::vector<CameraFrame> frames, const Options& options);
  // Stops the decoding thread, if any, and waits for it.
  ~FrameReader();
  FrameReader(const FrameReader&) = delete;
  FrameReader& operator=(const FrameReader&) = delete;

  // The next frame, in order, and nothing after the last. A frame that
  // cannot be decoded comes with its error and is the last one delivered:
  // nothing is decoded after it. With or without prefetch the frames, images
  // and errors are the same.
  std::optional<DecodedFrame> Next();

  size_t size() const { return frames_.size(); }
  // CPU time the read-ahead thread has spent so far [s]; 0 without one.
  double thread_cpu_seconds() const;

 private:
  // The read-ahead thread: decodes the frames into ready_ in order and
  // closes it after the last one or the first that fails.
  void Run();

  const std::vector<CameraFrame> frames_;
  const size_t prefetch_;
  size_t next_ = 0;  // the caller's next frame (sequential) or count taken (prefetch)
  bool failed_ = false;

  std::optional<BlockingQueue<DecodedFrame>> ready_;  // decoded, not yet taken (prefetch)
  std::atomic<double> thread_cpu_s_{0};               // of the read-ahead thread [s]
  std::thread thread_;                                // last: started after the members it uses
};

}  // namespace corral
