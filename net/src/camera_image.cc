// CameraImage samples.
#include "corral/net/camera_image.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace corral::net {
namespace {

template <class T>
void Point(const std::vector<T>& v, T** buffer, uint32_t* length, uint32_t* maximum,
           bool* release) {
  *buffer = const_cast<T*>(v.data());  // the sample is only read while written
  *length = *maximum = static_cast<uint32_t>(v.size());
  *release = false;
}

}  // namespace

bool ImageMessage::Assign(int robot, Nanoseconds stamp, uint32_t seq, const CameraSensor& sensor,
                          const std::vector<uint8_t>& png, std::string* error) {
  if (sensor.camera_model.size() > 16 || sensor.distortion_model.size() > 16 ||
      sensor.intrinsics.size() > 8 || sensor.distortion_coefficients.size() > 8) {
    *error = "robot " + std::to_string(robot) + "'s sensor exceeds the CameraImage bounds";
    return false;
  }
  intrinsics_ = sensor.intrinsics;
  coefficients_ = sensor.distortion_coefficients;
  sample_ = {};
  sample_.robot_id = sample_.header.robot_id = static_cast<uint32_t>(robot);
  sample_.header.stamp_ns = stamp.count();
  sample_.header.seq = seq;
  sensor.camera_model.copy(sample_.camera_model, 16);  // zero-filled: terminated
  sensor.distortion_model.copy(sample_.distortion_model, 16);
  Point(intrinsics_, &sample_.intrinsics._buffer, &sample_.intrinsics._length,
        &sample_.intrinsics._maximum, &sample_.intrinsics._release);
  Point(coefficients_, &sample_.distortion_coefficients._buffer,
        &sample_.distortion_coefficients._length, &sample_.distortion_coefficients._maximum,
        &sample_.distortion_coefficients._release);
  sample_.width = static_cast<uint32_t>(sensor.width);
  sample_.height = static_cast<uint32_t>(sensor.height);
  sample_.rate_hz = sensor.rate_hz;
  std::copy(sensor.T_BS.begin(), sensor.T_BS.end(), sample_.T_BS);
  Point(png, &sample_.png._buffer, &sample_.png._length, &sample_.png._maximum,
        &sample_.png._release);
  return true;
}

std::optional<ImageView> ReadImage(const corral_CameraImage& s, const std::vector<int>& team,
                                   std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "camera image of robot " + std::to_string(s.robot_id) + ": " + why;
    return std::nullopt;
  };
  if (s.header.robot_id != s.robot_id) return fail("header.robot_id: not the key's robot");
  if (!team.empty() &&
      std::find(team.begin(), team.end(), static_cast<int>(s.robot_id)) == team.end()) {
    return fail("not in the team");
  }
  ImageView v;
  v.robot = static_cast<int>(s.robot_id);
  v.stamp = Nanoseconds(s.header.stamp_ns);
  v.seq = s.header.seq;
  CameraSensor& c = v.sensor;
  c.camera_model.assign(s.camera_model, strnlen(s.camera_model, sizeof(s.camera_model)));
  c.distortion_model.assign(s.distortion_model,
                            strnlen(s.distortion_model, sizeof(s.distortion_model)));
  if (IntrinsicsCount(c.camera_model) == 0)
    return fail("camera_model: unknown '" + c.camera_model + "'");
  if (c.distortion_model != "radtan" && c.distortion_model != "equidistant" &&
      c.distortion_model != "none") {
    return fail("distortion_model: unknown '" + c.distortion_model + "'");
  }
  if (s.intrinsics._length != static_cast<uint32_t>(IntrinsicsCount(c.camera_model))) {
    return fail("intrinsics: " + std::to_string(s.intrinsics._length) + " for " + c.camera_model +
                " (" + std::to_string(IntrinsicsCount(c.camera_model)) + " expected)");
  }
  c.intrinsics.assign(s.intrinsics._buffer, s.intrinsics._buffer + s.intrinsics._length);
  c.distortion_coefficients.assign(
      s.distortion_coefficients._buffer,
      s.distortion_coefficients._buffer + s.distortion_coefficients._length);
  constexpr uint32_t kMaxSide = 16384;
  if (s.width == 0 || s.height == 0 || s.width > kMaxSide || s.height > kMaxSide) {
    return fail("size " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                " outside 1.." + std::to_string(kMaxSide));
  }
  c.width = static_cast<int>(s.width);
  c.height = static_cast<int>(s.height);
  c.rate_hz = s.rate_hz;
  std::copy(s.T_BS, s.T_BS + 16, c.T_BS.begin());
  const auto finite = [](double x) { return std::isfinite(x); };
  if (!std::all_of(c.intrinsics.begin(), c.intrinsics.end(), finite) ||
      !std::all_of(c.distortion_coefficients.begin(), c.distortion_coefficients.end(), finite) ||
      !std::all_of(c.T_BS.begin(), c.T_BS.end(), finite) || !std::isfinite(c.rate_hz) ||
      c.rate_hz < 0) {
    return fail("sensor: a number is not finite (or the rate negative)");
  }
  v.png.assign(s.png._buffer, s.png._buffer + s.png._length);
  int w = 0, h = 0;
  if (!PngSize(v.png, &w, &h)) return fail("png: not a PNG");
  if (w != c.width || h != c.height) {
    return fail("png: " + std::to_string(w) + "x" + std::to_string(h) + ", the sensor " +
                std::to_string(s.width) + "x" + std::to_string(s.height));
  }
  return v;
}

}  // namespace corral::net
