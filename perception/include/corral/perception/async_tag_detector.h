// AprilTag detection that keeps to a frame's pace: each frame is searched
// only around the tracked tags (TagDetector tracking, whole_search off),
// while the periodic whole search, several times a tracked frame's cost,
// runs on a worker thread on a second detector; its tags join tracking a
// fixed number of frames after the frame it searched, so the output depends
// on the frames alone, never on the threads' timing.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "corral/perception/tag_detector.h"

namespace corral {

class AsyncTagDetector {
 public:
  struct Options {
    // The detector's settings; tracking is on in the frame's detector (its
    // full_scan_interval and margins apply) and off in the whole search's.
    TagDetector::Options detector;
    // The whole search of frame k joins tracking at frame k + merge_lag,
    // before that frame's windows are searched (the frame waits for it if
    // the worker is late) [frames], 1..full_scan_interval. A whole search
    // starts on the first frame, when nothing is tracked and no tag was
    // expected (Expect), when a tracked tag is dropped (tracking.keep_lost)
    // and every full_scan_interval frames, each once the previous one has
    // joined; so a tag that appears away from the tracked (and expected)
    // ones is reported within full_scan_interval + merge_lag frames.
    int merge_lag = 3;
    bool IsValid(std::string* error) const;
  };

  // Nothing, with the reason in *error, when the options are invalid or the
  // detector refuses the camera.
  static std::optional<AsyncTagDetector> Create(const Camera& camera, const Options& options,
                                                std::string* error);
  AsyncTagDetector(AsyncTagDetector&&) noexcept;
  AsyncTagDetector& operator=(AsyncTagDetector&&) noexcept;
  ~AsyncTagDetector();  // waits for the whole search in flight

  const Options& options() const { return options_; }
  // The frame's detector (its last_frame() tells how the frame was searched).
  const TagDetector& tracker() const { return tracker_; }

  // The tags of one frame, as TagDetector::Detect gives them. The frames of
  // one camera in order; the image is copied for the worker. Nothing, with
  // the reason in *error, for an image the detector refuses.
  std::optional<std::vector<Detection>> Detect(const cv::Mat& image, std::string* error);
  // The tags the next frame is expected to show (TagDetector::Expect): a
  // frame that tracks none searches around them, and starts no whole search
  // for want of tracked tags.
  void Expect(std::vector<TagDetector::ExpectedTag> tags) { tracker_.Expect(std::move(tags)); }

  // How the last Detect went: whether a whole search joined tracking (and
  // how long the frame waited for it [ms]), and whether one started.
  struct FrameStats {
    bool merged = false;
    double waited_ms = 0;
    bool started = false;
  };
  const FrameStats& last_frame() const { return stats_; }

  // Forgets the tracked tags and the whole search in flight: the next frame
  // starts afresh.
  void ResetTracking();

 private:
  struct Worker;
  AsyncTagDetector(Options options, TagDetector tracker, std::unique_ptr<Worker> worker);
  Options options_;
  TagDetector tracker_;
  std::unique_ptr<Worker> worker_;
  int64_t frame_ = 0;             // frames detected
  int64_t in_flight_since_ = -1;  // the frame the running whole search searches
  int64_t last_start_ = 0;        // the frame the last whole search searched
  FrameStats stats_;
};

}  // namespace corral
