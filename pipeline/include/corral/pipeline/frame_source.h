// Where a robot's camera frames come from, behind one interface: a recorded
// dataset played at its own timestamps, a camera simulated from the world's
// truth (handed in through a callback, so this module never depends on the
// network), a ROS 2 image topic (taken and decoded by the network side, also
// handed in through a callback), or a live V4L2 camera; and the `--camera` spec that names one,
// parsed here alone. A new source is one more FrameSource subclass, one more
// CameraSpec::Kind and one more branch of ParseCameraSpec.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "corral/datasets/dataset.h"
#include "corral/datasets/frame_reader.h"
#include "corral/pipeline/sim_camera.h"

namespace corral {

// One camera frame and, when the source knows it, the truth at its stamp.
struct SourceFrame {
  Nanoseconds stamp{0};
  cv::Mat image;                // 8-bit BGR
  std::optional<Pose2> self;    // the robot in the world
  std::optional<Pose2> object;  // the object in the world
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame into *frame. While it waits it calls idle(), which
  // returns false to give up waiting (a stop was asked for): then, and at
  // the end, false with *error empty. On a failure, false with the reason.
  virtual bool Next(const std::function<bool()>& idle, SourceFrame* frame, std::string* error) = 0;
  // The clock the frames' stamps are on, now.
  virtual Nanoseconds Now() const = 0;
};

// A parsed `--camera` spec.
struct CameraSpec {
  enum class Kind { kDataset, kSim, kV4l2, kRos2 };
  Kind kind = Kind::kDataset;
  std::string path;  // dataset: the folder; v4l2: the device; ros2: the topic
  // sim: the image size [px], each at least 16.
  int width = 640;
  int height = 480;
};

// "dataset:DIR", "sim" (640x480), "sim:WIDTHxHEIGHT", "v4l2:DEVICE" or
// "ros2:TOPIC" (an absolute ROS 2 topic name, e.g. ros2:/robot3/image_raw).
// Nothing, with the reason in *error (the spec quoted), for anything else,
// an empty DIR or DEVICE, a TOPIC not starting with '/', or a size that is
// not WIDTHxHEIGHT of at least 16x16.
std::optional<CameraSpec> ParseCameraSpec(const std::string& spec, std::string* error);

// Robot `id`'s recording, frame k due on the wall clock (system_clock, Unix
// epoch) at start + (stamp_k - stamp_0) / speed, so nodes that share `start`
// play their robots' frames together; decoded as `corral replay` decodes
// them (FrameReader). Each frame comes with the ground truth at its stamp.
// Preconditions: speed > 0, reader.IsValid(); the dataset outlives the source.
std::unique_ptr<FrameSource> MakeDatasetSource(const Dataset& dataset, int id, Nanoseconds start,
                                               double speed, const FrameReader::Options& reader);

// One instant of the simulated world: the poses the camera renders from.
struct TruthInstant {
  Nanoseconds stamp{0};
  Pose2 object;
  std::map<int, Pose2> robots;  // must hold the camera's robot
  bool done = false;            // the run is over: no frame
};

// The newest instant the world has published that has not been handed out
// yet, or nothing; called until one comes.
using TruthPoll = std::function<std::optional<TruthInstant>()>;

// The robot's camera rendered from each new instant `poll` gives (one per
// control step of a lockstep world). Ends at an instant marked done, or
// fails after `timeout` without a new one.
std::unique_ptr<FrameSource> MakeSimSource(SimCamera camera, TruthPoll poll,
                                           std::chrono::milliseconds timeout);

// A live camera through Video4Linux2 (OpenCV's V4L2 backend) at the size
// and rate of its sensor.yaml; a frame's stamp is the wall-clock time the
// driver stamped its buffer (the neighbours' clocks must agree: NTP or
// PTP). Nothing, with the reason (naming the device),
// when it cannot be opened or streams another size.
std::unique_ptr<FrameSource> OpenV4l2Source(const std::string& device, const CameraSensor& sensor,
                                            std::string* error);

// A frame that has arrived on a topic, decoded to 8-bit BGR, stamped by its
// message.
struct TopicFrame {
  Nanoseconds stamp{0};
  cv::Mat image;
};
// The oldest frame that has arrived and not been handed out; nothing, with
// *error empty, while none waits; nothing with the reason when the topic
// delivered something that cannot be used (the source then fails).
using FramePoll = std::function<std::optional<TopicFrame>(std::string* error)>;

// The frames `poll` hands out from ROS 2 topic `topic` (named in messages),
// in stamp order: a frame not newer than the previous one is skipped. Fails
// when no frame comes within `timeout` of the start; after the first frame,
// `timeout` without one ends the stream (the driver stopped). Stamps and
// Now() are on the wall clock, as ROS 2 drivers stamp.
std::unique_ptr<FrameSource> MakeTopicSource(std::string topic, FramePoll poll,
                                             std::chrono::milliseconds timeout);

// The wall clock the dataset and V4L2 sources pace and stamp by [ns since
// the Unix epoch].
Nanoseconds WallClockNow();

}  // namespace corral
