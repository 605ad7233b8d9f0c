// The tracked search in the frame, the whole search on a worker thread.
#include "corral/perception/async_tag_detector.h"

#include <chrono>
#include <thread>

#include "corral/base/blocking_queue.h"

namespace corral {

// One whole search at a time: Start hands it a frame, Wait takes its tags.
// Start is called only when no search is in flight, so neither queue ever
// holds more than one item and neither side waits for room.
struct AsyncTagDetector::Worker {
  explicit Worker(TagDetector detector) : whole(std::move(detector)), thread([this] { Run(); }) {}
  ~Worker() {
    jobs.Close();  // the search in flight, if any, finishes; its tags are dropped
    results.Close();
    thread.join();
  }
  void Start(cv::Mat image) { jobs.Push(std::move(image)); }
  std::vector<Detection> Wait() { return *results.Pop(); }
  void Run() {
    while (std::optional<cv::Mat> image = jobs.Pop()) {
      std::string error;  // the frame's detector accepted the same image
      std::optional<std::vector<Detection>> tags = whole.Detect(*image, &error);
      if (!results.Push(tags ? *std::move(tags) : std::vector<Detection>{})) return;
    }
  }

  TagDetector whole;
  BlockingQueue<cv::Mat> jobs{1};
  BlockingQueue<std::vector<Detection>> results{1};
  std::thread thread;  // last: starts once the rest is built
};

bool AsyncTagDetector::Options::IsValid(std::string* error) const {
  if (!detector.IsValid(error)) return false;
  if (!(merge_lag >= 1 && merge_lag <= detector.tracking.full_scan_interval)) {
    *error = "merge_lag must be in 1..tracking.full_scan_interval (" +
             std::to_string(detector.tracking.full_scan_interval) + "), not " +
             std::to_string(merge_lag);
    return false;
  }
  return true;
}

std::optional<AsyncTagDetector> AsyncTagDetector::Create(const Camera& camera,
                                                         const Options& options,
                                                         std::string* error) {
  if (!options.IsValid(error)) return std::nullopt;
  TagDetector::Options frame = options.detector, whole = options.detector;
  frame.tracking.enabled = true;
  frame.tracking.whole_search = false;
  whole.tracking.enabled = false;
  std::optional<TagDetector> tracker = TagDetector::Create(camera, frame, error);
  if (!tracker) return std::nullopt;
  std::unique_ptr<Worker> worker;
  // Without views the detector searches the image whole anyway (tracking
  // needs views): no worker.
  if (!tracker->views().empty()) worker = std::make_unique<Worker>(tracker->Twin(whole.tracking));
  return AsyncTagDetector(options, *std::move(tracker), std::move(worker));
}

AsyncTagDetector::AsyncTagDetector(Options options, TagDetector tracker,
                                   std::unique_ptr<Worker> worker)
    : options_(std::move(options)), tracker_(std::move(tracker)), worker_(std::move(worker)) {}
AsyncTagDetector::AsyncTagDetector(AsyncTagDetector&&) noexcept = default;
AsyncTagDetector& AsyncTagDetector::operator=(AsyncTagDetector&&) noexcept = default;
AsyncTagDetector::~AsyncTagDetector() = default;

std::optional<std::vector<Detection>> AsyncTagDetector::Detect(const cv::Mat& image,
                                                               std::string* error) {
  stats_ = FrameStats{};
  if (!worker_) return tracker_.Detect(image, error);
  if (in_flight_since_ >= 0 && frame_ - in_flight_since_ >= options_.merge_lag) {
    const auto start = std::chrono::steady_clock::now();
    tracker_.Track(worker_->Wait());
    stats_.waited_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    stats_.merged = true;
    in_flight_since_ = -1;
  }
  std::optional<std::vector<Detection>> tags = tracker_.Detect(image, error);
  if (!tags) return std::nullopt;
  const TagDetector::FrameStats& searched = tracker_.last_frame();
  const bool due = frame_ == 0 || (searched.tracked == 0 && !searched.expecting) ||
                   searched.dropped > 0 ||
                   frame_ - last_start_ >= options_.detector.tracking.full_scan_interval;
  if (in_flight_since_ < 0 && due) {
    worker_->Start(image.clone());  // the caller may reuse its buffer
    in_flight_since_ = last_start_ = frame_;
    stats_.started = true;
  }
  ++frame_;
  return tags;
}

void AsyncTagDetector::ResetTracking() {
  if (worker_ && in_flight_since_ >= 0) worker_->Wait();
  tracker_.ResetTracking();
  frame_ = 0;
  in_flight_since_ = -1;
  last_start_ = 0;
}

}  // namespace corral
