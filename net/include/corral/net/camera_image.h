// Camera frames on corral/camera, for recording live runs (`corral record
// --camera network`): a node's frame as PNG with its sensor (sensor.yaml's
// fields), and the receiver's checks.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "corral.h"
#include "corral/base/time.h"
#include "corral/datasets/dataset.h"

namespace corral::net {

// Robot `robot`'s frame at `stamp`. The sample points into this object and
// into `png`: keep both alive until the write returns.
class ImageMessage {
 public:
  ImageMessage() = default;
  ImageMessage(const ImageMessage&) = delete;
  ImageMessage& operator=(const ImageMessage&) = delete;
  // False, with *error, when the sensor does not fit the IDL's bounds.
  bool Assign(int robot, Nanoseconds stamp, uint32_t seq, const CameraSensor& sensor,
              const std::vector<uint8_t>& png, std::string* error);
  const corral_CameraImage& sample() const { return sample_; }

 private:
  corral_CameraImage sample_{};
  std::vector<double> intrinsics_, coefficients_;
};

struct ImageView {
  int robot = 0;
  Nanoseconds stamp{0};
  uint32_t seq = 0;
  CameraSensor sensor;
  std::vector<uint8_t> png;
};

// Nothing, with the field and reason in *error, for a robot outside `team`
// (empty: any) or a key that is not the header's robot, a camera model the
// datasets do not know or the wrong number of intrinsics, a size beyond
// 16384 px, non-finite numbers, or bytes that are not a PNG of the stated size.
std::optional<ImageView> ReadImage(const corral_CameraImage& image, const std::vector<int>& team,
                                   std::string* error);

}  // namespace corral::net
