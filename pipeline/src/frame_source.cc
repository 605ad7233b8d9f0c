// The camera sources: dataset, simulated, V4L2, ROS 2 topic; the `--camera` spec.
#include "corral/pipeline/frame_source.h"

#include <algorithm>
#include <opencv2/videoio.hpp>
#include <thread>

#include "corral/base/check.h"

namespace corral {
namespace {

using Steady = std::chrono::steady_clock;

class DatasetSource : public FrameSource {
 public:
  DatasetSource(const Dataset& dataset, int id, Nanoseconds start, double speed,
                const FrameReader::Options& reader)
      : dataset_(dataset),
        self_("robot" + std::to_string(id)),
        t0_(dataset.Frames(id).empty() ? Nanoseconds(0) : dataset.Frames(id).front().stamp),
        start_(start),
        speed_(speed),
        reader_(dataset.Frames(id), reader) {}

  bool Next(const std::function<bool()>& idle, SourceFrame* frame, std::string* error) override {
    error->clear();
    std::optional<DecodedFrame> f = reader_.Next();
    if (!f) return false;
    const Nanoseconds due =
        start_ + Nanoseconds(static_cast<int64_t>((f->frame.stamp - t0_).count() / speed_));
    while (WallClockNow() < due) {
      if (!idle()) return false;
      std::this_thread::sleep_for(
          std::min<Nanoseconds>(due - WallClockNow(), std::chrono::milliseconds(5)));
    }
    if (!f->error.empty()) {
      *error = f->error;
      return false;
    }
    frame->stamp = f->frame.stamp;
    frame->image = std::move(f->image);
    frame->self = dataset_.GroundTruthAt(self_, f->frame.stamp);
    frame->object = dataset_.GroundTruthAt("object", f->frame.stamp);
    return true;
  }

  Nanoseconds Now() const override {
    return t0_ + Nanoseconds(static_cast<int64_t>((WallClockNow() - start_).count() * speed_));
  }

 private:
  const Dataset& dataset_;
  const std::string self_;
  const Nanoseconds t0_, start_;
  const double speed_;
  FrameReader reader_;
};

class SimSource : public FrameSource {
 public:
  SimSource(SimCamera camera, TruthPoll poll, std::chrono::milliseconds timeout)
      : camera_(std::move(camera)), poll_(std::move(poll)), timeout_(timeout) {}

  bool Next(const std::function<bool()>& idle, SourceFrame* frame, std::string* error) override {
    error->clear();
    const Steady::time_point waiting_since = Steady::now();
    while (!done_) {
      if (std::optional<TruthInstant> t = poll_(); t && t->stamp > last_) {
        last_ = t->stamp;
        done_ = t->done;
        if (done_) return false;
        if (!camera_.Render(t->stamp, t->object, t->robots, &frame->image, error)) return false;
        frame->stamp = t->stamp;
        frame->self = t->robots.at(camera_.id());
        frame->object = t->object;
        return true;
      }
      if (Steady::now() - waiting_since > timeout_) {
        *error = "no new world truth for " + std::to_string(timeout_.count() / 1000) + " s";
        return false;
      }
      if (!idle()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }

  Nanoseconds Now() const override { return last_; }

 private:
  SimCamera camera_;
  TruthPoll poll_;
  const std::chrono::milliseconds timeout_;
  Nanoseconds last_{-1};
  bool done_ = false;
};

class V4l2Source : public FrameSource {
 public:
  explicit V4l2Source(std::string device) : device_(std::move(device)) {}

  bool Open(const CameraSensor& sensor, std::string* error) {
    if (!capture_.open(device_, cv::CAP_V4L2) || !capture_.isOpened()) {
      *error = device_ +
               ": cannot be opened as a V4L2 camera (is it there, and may this user "
               "read it?)";
      return false;
    }
    capture_.set(cv::CAP_PROP_FRAME_WIDTH, sensor.width);
    capture_.set(cv::CAP_PROP_FRAME_HEIGHT, sensor.height);
    if (sensor.rate_hz > 0) capture_.set(cv::CAP_PROP_FPS, sensor.rate_hz);
    const int width = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH));
    const int height = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
    if (width != sensor.width || height != sensor.height) {
      *error = device_ + ": delivers " + std::to_string(width) + "x" + std::to_string(height) +
               ", its sensor.yaml says " + std::to_string(sensor.width) + "x" +
               std::to_string(sensor.height) + " (calibrate at the size the camera streams)";
      return false;
    }
    return true;
  }

  bool Next(const std::function<bool()>& idle, SourceFrame* frame, std::string* error) override {
    error->clear();
    if (!idle()) return false;
    if (!capture_.read(frame->image) || frame->image.empty()) {
      *error = device_ + ": no frame (disconnected?)";
      return false;
    }
    // V4L2 stamps buffers on the monotonic clock (steady_clock here) [ms]; a
    // stamp that is not recent is not trusted and the frame is stamped now.
    const Nanoseconds now = WallClockNow();
    const double age_ms =
        std::chrono::duration<double, std::milli>(Steady::now().time_since_epoch()).count() -
        capture_.get(cv::CAP_PROP_POS_MSEC);
    frame->stamp =
        age_ms >= 0 && age_ms < 1000 ? now - Nanoseconds(static_cast<int64_t>(age_ms * 1e6)) : now;
    return true;
  }

  Nanoseconds Now() const override { return WallClockNow(); }

 private:
  const std::string device_;
  cv::VideoCapture capture_;
};

class TopicSource : public FrameSource {
 public:
  TopicSource(std::string topic, FramePoll poll, std::chrono::milliseconds timeout)
      : topic_(std::move(topic)), poll_(std::move(poll)), timeout_(timeout) {}

  bool Next(const std::function<bool()>& idle, SourceFrame* frame, std::string* error) override {
    error->clear();
    const Steady::time_point waiting_since = Steady::now();
    for (;;) {
      std::optional<TopicFrame> f = poll_(error);
      if (!error->empty()) {
        *error = topic_ + ": " + *error;
        return false;
      }
      if (f && (!last_ || f->stamp > *last_)) {
        last_ = f->stamp;
        frame->stamp = f->stamp;
        frame->image = std::move(f->image);
        frame->self.reset();
        frame->object.reset();
        return true;
      }
      if (f) continue;  // not newer than the last: skipped
      if (Steady::now() - waiting_since > timeout_) {
        if (!last_) {
          *error = topic_ + ": no image for " + std::to_string(timeout_.count()) + " ms";
        }
        return false;
      }
      if (!idle()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  Nanoseconds Now() const override { return WallClockNow(); }

 private:
  const std::string topic_;
  FramePoll poll_;
  const std::chrono::milliseconds timeout_;
  std::optional<Nanoseconds> last_;
};

}  // namespace

Nanoseconds WallClockNow() {
  return std::chrono::duration_cast<Nanoseconds>(
      std::chrono::system_clock::now().time_since_epoch());
}

std::optional<CameraSpec> ParseCameraSpec(const std::string& spec, std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "--camera " + spec + ": " + why;
    return std::nullopt;
  };
  CameraSpec c;
  auto after = [&](const std::string& prefix) -> std::optional<std::string> {
    if (spec.rfind(prefix, 0) != 0) return std::nullopt;
    return spec.substr(prefix.size());
  };
  if (const std::optional<std::string> dir = after("dataset:")) {
    if (dir->empty()) return fail("no dataset folder after dataset:");
    c.kind = CameraSpec::Kind::kDataset;
    c.path = *dir;
    return c;
  }
  if (const std::optional<std::string> device = after("v4l2:")) {
    if (device->empty()) return fail("no device after v4l2:, e.g. v4l2:/dev/video0");
    c.kind = CameraSpec::Kind::kV4l2;
    c.path = *device;
    return c;
  }
  if (const std::optional<std::string> topic = after("ros2:")) {
    if (topic->empty() || topic->front() != '/') {
      return fail("no absolute topic after ros2:, e.g. ros2:/robot3/image_raw");
    }
    c.kind = CameraSpec::Kind::kRos2;
    c.path = *topic;
    return c;
  }
  if (spec == "sim" || spec.rfind("sim:", 0) == 0) {
    const std::optional<std::pair<int, int>> size = SimCameraSize(spec);
    if (!size) return fail("the size is not WIDTHxHEIGHT of at least 16x16, e.g. sim:1024x768");
    c.kind = CameraSpec::Kind::kSim;
    c.width = size->first;
    c.height = size->second;
    return c;
  }
  return fail("not dataset:DIR, sim, sim:WIDTHxHEIGHT, v4l2:DEVICE or ros2:TOPIC");
}

std::unique_ptr<FrameSource> MakeDatasetSource(const Dataset& dataset, int id, Nanoseconds start,
                                               double speed, const FrameReader::Options& reader) {
  CORRAL_CHECK(speed > 0, "a dataset plays at a positive speed");
  return std::make_unique<DatasetSource>(dataset, id, start, speed, reader);
}

std::unique_ptr<FrameSource> MakeSimSource(SimCamera camera, TruthPoll poll,
                                           std::chrono::milliseconds timeout) {
  return std::make_unique<SimSource>(std::move(camera), std::move(poll), timeout);
}

std::unique_ptr<FrameSource> MakeTopicSource(std::string topic, FramePoll poll,
                                             std::chrono::milliseconds timeout) {
  return std::make_unique<TopicSource>(std::move(topic), std::move(poll), timeout);
}

std::unique_ptr<FrameSource> OpenV4l2Source(const std::string& device, const CameraSensor& sensor,
                                            std::string* error) {
  auto source = std::make_unique<V4l2Source>(device);
  if (!source->Open(sensor, error)) return nullptr;
  return source;
}

}  // namespace corral
