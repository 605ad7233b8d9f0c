// corral::FrameDetections <-> the IDL's corral_Observations, with validation on
// receipt: a sample with a non-finite number, a non-unit bearing, a bad
// covariance, an unknown robot id, a stamp from the future or a broken
// structure is dropped whole and counted, never returned.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "corral.h"
#include "corral/perception/detection.h"

namespace corral::net {

// Builds the C sample for a frame. The sample points into buffers this object
// owns: keep it alive (and unchanged) until the write returns.
class ObservationsMessage {
 public:
  ObservationsMessage() = default;
  ObservationsMessage(const ObservationsMessage&) = delete;
  ObservationsMessage& operator=(const ObservationsMessage&) = delete;

  // False (*error names the detection, field and reason) when the frame does
  // not fit the IDL (counts, family length, ids) or is invalid as a receiver
  // would judge it (non-finite, non-unit bearing, bad covariance or range).
  bool Assign(const FrameDetections& frame, uint32_t seq, std::string* error);
  const corral_Observations& sample() const { return sample_; }

 private:
  corral_Observations sample_{};
  std::vector<corral_Detection> detections_;
  std::vector<corral_Pixel> pixels_;
  std::vector<corral_Bearing> bearings_;
};

enum class DropReason {
  kMalformed,       // structure: counts, kind, key != header id, unterminated family
  kNonFinite,       // NaN or inf in any number
  kNonUnitBearing,  // | |b| - 1 | > unit_tolerance
  kBadCovariance,   // asymmetric or a negative variance
  kBadRange,        // range or range_sigma not > 0
  kUnknownRobot,    // observer or collar target not in the team
  kFutureStamp,     // stamp > now + future_tolerance
};
inline constexpr int kNumDropReasons = 7;
const char* ToString(DropReason reason);

struct DropCounts {
  std::array<uint64_t, kNumDropReasons> by_reason{};
  uint64_t operator[](DropReason r) const { return by_reason[static_cast<int>(r)]; }
  uint64_t Total() const;
  // "dropped 3 (non_finite 2, future_stamp 1)".
  std::string BriefReport() const;
};

// Checks and converts received samples; keeps counts.
class ObservationFilter {
 public:
  struct Options {
    std::vector<int> team;  // robot ids; an observer or collar target outside it is refused
    // A stamp later than the receiver's clock by more than this is refused
    // (clock skew between robots plus transit) [ns].
    std::chrono::nanoseconds future_tolerance = std::chrono::milliseconds(50);
    double unit_tolerance = 1e-6;       // on a bearing's norm
    double symmetry_tolerance = 1e-12;  // on |C - C^T| of a covariance [rad^2]
    bool IsValid(std::string* error) const;
  };

  // Precondition: options.IsValid().
  explicit ObservationFilter(Options options);

  // The frame, or nullopt when the sample is refused (counted; last_error()
  // names the field and reason). `now` is the receiver's clock, the same clock
  // as the frames' stamps.
  std::optional<FrameDetections> Accept(const corral_Observations& sample,
                                        std::chrono::nanoseconds now);

  uint64_t accepted() const { return accepted_; }
  const DropCounts& dropped() const { return dropped_; }
  const std::string& last_error() const { return last_error_; }

 private:
  std::optional<FrameDetections> Drop(DropReason reason, std::string message);

  Options options_;
  uint64_t accepted_ = 0;
  DropCounts dropped_;
  std::string last_error_;
};

}  // namespace corral::net
