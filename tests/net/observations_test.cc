// FrameDetections -> corral_Observations -> FrameDetections is bit-exact, and
// every kind of malformed sample is dropped, counted under its reason and
// never returned.
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "corral/net/observations.h"
#include "net/frames.h"

namespace corral::net {
namespace {

using std::chrono::milliseconds;
using std::chrono::nanoseconds;
using testing::ExpectSameFrame;
using testing::RandomFrame;
using testing::SampleCopy;

const std::vector<int> kTeam = {1, 2, 3, 5};

ObservationFilter MakeFilter() {
  ObservationFilter::Options options;
  options.team = kTeam;
  return ObservationFilter(options);
}

TEST(ObservationsTest, RoundTripIsExact) {
  for (uint64_t seed = 0; seed < 200; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const FrameDetections frame = RandomFrame(seed, kTeam[seed % kTeam.size()], kTeam);
    ObservationsMessage message;
    std::string error;
    ASSERT_TRUE(message.Assign(frame, static_cast<uint32_t>(seed), &error)) << error;
    EXPECT_EQ(message.sample().header.seq, seed);
    EXPECT_EQ(message.sample().robot_id, static_cast<uint32_t>(frame.observer));
    ObservationFilter filter = MakeFilter();
    const auto back = filter.Accept(message.sample(), frame.stamp);
    ASSERT_TRUE(back) << filter.last_error();
    ExpectSameFrame(frame, *back);
    EXPECT_EQ(filter.accepted(), 1u);
    EXPECT_EQ(filter.dropped().Total(), 0u);
  }
}

TEST(ObservationsTest, EmptyFrameAndReusedMessage) {
  ObservationsMessage message;
  std::string error;
  FrameDetections empty;
  empty.observer = 2;
  empty.stamp = nanoseconds(5);
  ObservationFilter filter = MakeFilter();
  // A message reassigned from a big frame to a small one carries only the new.
  ASSERT_TRUE(message.Assign(RandomFrame(7, 1, kTeam), 0, &error)) << error;
  ASSERT_TRUE(message.Assign(empty, 1, &error)) << error;
  const auto back = filter.Accept(message.sample(), nanoseconds(5));
  ASSERT_TRUE(back) << filter.last_error();
  ExpectSameFrame(empty, *back);
}

struct Corruption {
  const char* name;
  DropReason reason;
  std::function<void(SampleCopy&)> apply;
};

// A frame with detection 0 a tag and detection 3 a collar (RandomFrame with 3
// tags, observer 1: collars of 2, 3, 5 each with probability 0.7).
FrameDetections BaseFrame(uint64_t* seed_out) {
  for (uint64_t seed = 100;; ++seed) {
    FrameDetections f = RandomFrame(seed, 1, kTeam);
    if (f.detections.size() > 3 && f.detections[3].kind == Detection::Kind::kCollar &&
        f.detections[3].range) {
      *seed_out = seed;
      return f;
    }
  }
}

TEST(ObservationsTest, MalformedSamplesAreDroppedAndCounted) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Corruption> corruptions = {
      {"nan bearing", DropReason::kNonFinite, [&](SampleCopy& s) { s.bearings[0][2].x = nan; }},
      {"inf covariance", DropReason::kNonFinite,
       [&](SampleCopy& s) { s.bearings[3][0].covariance[4] = inf; }},
      {"nan pixel", DropReason::kNonFinite, [&](SampleCopy& s) { s.pixels[0][1].v = nan; }},
      {"nan quality", DropReason::kNonFinite,
       [&](SampleCopy& s) { s.detections[0].quality = nan; }},
      {"inf range", DropReason::kNonFinite, [&](SampleCopy& s) { s.detections[3].range = inf; }},
      {"long bearing", DropReason::kNonUnitBearing,
       [](SampleCopy& s) {
         corral_Bearing& b = s.bearings[0][1];
         b.x *= 1.001, b.y *= 1.001, b.z *= 1.001;
       }},
      {"zero bearing", DropReason::kNonUnitBearing,
       [](SampleCopy& s) { s.bearings[3][0].x = s.bearings[3][0].y = s.bearings[3][0].z = 0; }},
      {"asymmetric covariance", DropReason::kBadCovariance,
       [](SampleCopy& s) { s.bearings[0][0].covariance[1] += 1e-6; }},
      {"negative variance", DropReason::kBadCovariance,
       [](SampleCopy& s) { s.bearings[0][0].covariance[0] = -1e-6; }},
      {"negative range", DropReason::kBadRange, [](SampleCopy& s) { s.detections[3].range = -1; }},
      {"zero range sigma", DropReason::kBadRange,
       [](SampleCopy& s) {
         s.detections[3].has_range_sigma = true;
         s.detections[3].range_sigma = 0;
       }},
      {"unknown observer", DropReason::kUnknownRobot,
       [](SampleCopy& s) { s.sample.robot_id = s.sample.header.robot_id = 4; }},
      {"unknown collar", DropReason::kUnknownRobot,
       [](SampleCopy& s) { s.detections[3].target = 99; }},
      {"collar of itself", DropReason::kUnknownRobot,
       [](SampleCopy& s) { s.detections[3].target = 1; }},
      {"future stamp", DropReason::kFutureStamp,
       [](SampleCopy& s) { s.sample.header.stamp_ns += 1'000'000'000; }},
      {"key != header id", DropReason::kMalformed,
       [](SampleCopy& s) { s.sample.header.robot_id = 2; }},
      {"unknown kind", DropReason::kMalformed,
       [](SampleCopy& s) { s.detections[0].kind = static_cast<corral_DetectionKind>(7); }},
      {"unterminated family", DropReason::kMalformed,
       [](SampleCopy& s) {
         std::fill(std::begin(s.detections[0].family), std::end(s.detections[0].family), 'x');
       }},
      {"tag with 3 corners", DropReason::kMalformed,
       [](SampleCopy& s) {
         s.detections[0].bearings._length = 3;
         s.detections[0].pixels._length = 3;
       }},
      {"pixels != bearings", DropReason::kMalformed,
       [](SampleCopy& s) { s.detections[0].pixels._length = 2; }},
      {"goal with a target", DropReason::kMalformed,
       [](SampleCopy& s) {
         s.detections[3].kind = corral_DETECTION_GOAL;
         s.detections[3].target = 3;
       }},
  };

  uint64_t seed = 0;
  const FrameDetections frame = BaseFrame(&seed);
  ObservationsMessage message;
  std::string error;
  ASSERT_TRUE(message.Assign(frame, 0, &error)) << error;
  ObservationFilter filter = MakeFilter();
  DropCounts expected;
  for (const Corruption& c : corruptions) {
    SCOPED_TRACE(c.name);
    SampleCopy copy(message.sample());
    c.apply(copy);
    EXPECT_FALSE(filter.Accept(copy.sample, frame.stamp));
    ++expected.by_reason[static_cast<int>(c.reason)];
    EXPECT_EQ(filter.dropped().by_reason, expected.by_reason)
        << "last error: " << filter.last_error();
    EXPECT_FALSE(filter.last_error().empty());
    // The uncorrupted sample still passes: the filter keeps no bad state.
    EXPECT_TRUE(filter.Accept(message.sample(), frame.stamp)) << filter.last_error();
  }
  EXPECT_EQ(filter.accepted(), corruptions.size());
  EXPECT_EQ(filter.dropped().Total(), corruptions.size());
  EXPECT_NE(filter.dropped().BriefReport().find("non_finite 5"), std::string::npos)
      << filter.dropped().BriefReport();
}

TEST(ObservationsTest, StampToleranceIsABoundary) {
  const FrameDetections frame = RandomFrame(3, 2, kTeam);
  ObservationsMessage message;
  std::string error;
  ASSERT_TRUE(message.Assign(frame, 0, &error)) << error;
  ObservationFilter filter = MakeFilter();  // 50 ms tolerance
  EXPECT_TRUE(filter.Accept(message.sample(), frame.stamp - milliseconds(50)));
  EXPECT_FALSE(filter.Accept(message.sample(), frame.stamp - milliseconds(51)));
  EXPECT_TRUE(filter.Accept(message.sample(), frame.stamp + milliseconds(1000)));  // old is fine
  EXPECT_EQ(filter.dropped()[DropReason::kFutureStamp], 1u);
  EXPECT_NE(filter.last_error().find("after the receiver's clock"), std::string::npos);
}

TEST(ObservationsTest, SenderRefusesWhatReceiversWouldDrop) {
  struct Case {
    const char* name;
    std::function<void(FrameDetections&)> apply;
    const char* says;
  };
  const std::vector<Case> cases = {
      {"nan", [](FrameDetections& f) { f.detections[0].bearings[0].x() = std::nan(""); },
       "not finite"},
      {"non-unit", [](FrameDetections& f) { f.detections[0].bearings[0] *= 2; }, "is not 1"},
      {"negative observer", [](FrameDetections& f) { f.observer = -1; }, "negative"},
      {"long family", [](FrameDetections& f) { f.detections[0].family = std::string(33, 'a'); },
       "family"},
      {"too many detections", [](FrameDetections& f) { f.detections.resize(257, f.detections[0]); },
       "IDL bound"},
      {"missing covariance",
       [](FrameDetections& f) { f.detections[0].bearing_covariances.pop_back(); },
       "bearing_covariances"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    FrameDetections frame = RandomFrame(11, 1, kTeam);
    c.apply(frame);
    ObservationsMessage message;
    std::string error;
    EXPECT_FALSE(message.Assign(frame, 0, &error));
    EXPECT_NE(error.find(c.says), std::string::npos) << error;
  }
}

TEST(ObservationsTest, OptionsAreChecked) {
  ObservationFilter::Options options;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("team"), std::string::npos);
  options.team = {1, 0};
  EXPECT_FALSE(options.IsValid(&error));
  options.team = {1, 2};
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.future_tolerance = nanoseconds(-1);
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("future_tolerance"), std::string::npos);
}

}  // namespace
}  // namespace corral::net
