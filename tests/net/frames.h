// Random valid FrameDetections for the net tests, and an exact comparison.
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "corral.h"
#include "corral/perception/detection.h"

namespace corral::net::testing {

inline Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

// A tag (4 corners), collars of team robots other than the observer and
// possibly the goal; each bearing's covariance sigma^2 (I - b b^T) is rank 2,
// orthogonal to it and exactly symmetric.
inline FrameDetections RandomFrame(uint64_t seed, int observer, const std::vector<int>& team,
                                   int tags = 3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FrameDetections frame;
  frame.stamp = std::chrono::nanoseconds(1'000'000'000 + static_cast<int64_t>(seed) * 33'333'333);
  frame.observer = observer;
  auto bearing = [&](Detection& d) {
    const Eigen::Vector3d b = RandomUnit(rng);
    const double sigma = 1e-3 + 1e-2 * u(rng);
    d.bearings.push_back(b);
    d.bearing_covariances.push_back(sigma * sigma *
                                    (Eigen::Matrix3d::Identity() - b * b.transpose()));
    d.pixels.emplace_back(1024 * u(rng), 768 * u(rng));
  };
  for (int t = 0; t < tags; ++t) {
    Detection d;
    d.kind = Detection::Kind::kTag;
    d.target = static_cast<int>(rng() % 587);
    d.family = "tag36h11";
    for (int k = 0; k < 4; ++k) bearing(d);
    d.quality = 100 * u(rng);
    frame.detections.push_back(d);
  }
  for (int id : team) {
    if (id == observer || u(rng) < 0.3) continue;
    Detection d;
    d.kind = Detection::Kind::kCollar;
    d.target = id;
    bearing(d);
    if (u(rng) < 0.7) d.range = 0.3 + 2 * u(rng);
    if (d.range && u(rng) < 0.8) d.range_sigma = 0.01 + 0.1 * u(rng);
    d.quality = static_cast<double>(rng() % 5000);
    frame.detections.push_back(d);
  }
  if (u(rng) < 0.5) {
    Detection d;
    d.kind = Detection::Kind::kGoal;
    d.target = 0;
    bearing(d);
    d.range = 1 + u(rng);
    d.quality = 10;
    frame.detections.push_back(d);
  }
  return frame;
}

// Field by field, bit-exact (== on doubles).
inline void ExpectSameFrame(const FrameDetections& a, const FrameDetections& b) {
  EXPECT_EQ(a.stamp, b.stamp);
  EXPECT_EQ(a.observer, b.observer);
  ASSERT_EQ(a.detections.size(), b.detections.size());
  for (size_t i = 0; i < a.detections.size(); ++i) {
    SCOPED_TRACE("detection " + std::to_string(i));
    const Detection& x = a.detections[i];
    const Detection& y = b.detections[i];
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.target, y.target);
    EXPECT_EQ(x.family, y.family);
    ASSERT_EQ(x.pixels.size(), y.pixels.size());
    for (size_t k = 0; k < x.pixels.size(); ++k) EXPECT_EQ(x.pixels[k], y.pixels[k]);
    ASSERT_EQ(x.bearings.size(), y.bearings.size());
    ASSERT_EQ(x.bearing_covariances.size(), y.bearing_covariances.size());
    for (size_t k = 0; k < x.bearings.size(); ++k) {
      EXPECT_EQ(x.bearings[k], y.bearings[k]);
      EXPECT_EQ(x.bearing_covariances[k], y.bearing_covariances[k]);
    }
    EXPECT_EQ(x.range, y.range);
    EXPECT_EQ(x.range_sigma, y.range_sigma);
    EXPECT_EQ(x.quality, y.quality);
  }
}

// A deep, mutable copy of a C sample (its own buffers), to corrupt in tests as
// a faulty or hostile sender would.
struct SampleCopy {
  explicit SampleCopy(const corral_Observations& s) : sample(s) {
    detections.assign(s.detections._buffer, s.detections._buffer + s.detections._length);
    pixels.resize(detections.size());
    bearings.resize(detections.size());
    for (size_t i = 0; i < detections.size(); ++i) {
      corral_Detection& d = detections[i];
      pixels[i].assign(d.pixels._buffer, d.pixels._buffer + d.pixels._length);
      bearings[i].assign(d.bearings._buffer, d.bearings._buffer + d.bearings._length);
      d.pixels._buffer = pixels[i].data();
      d.bearings._buffer = bearings[i].data();
    }
    sample.detections._buffer = detections.data();
  }
  SampleCopy(const SampleCopy&) = delete;
  SampleCopy& operator=(const SampleCopy&) = delete;

  corral_Observations sample;
  std::vector<corral_Detection> detections;
  std::vector<std::vector<corral_Pixel>> pixels;
  std::vector<std::vector<corral_Bearing>> bearings;
};

}  // namespace corral::net::testing
