// Two robots' ObservationShares on a loopback domain of their own: frames
// go out and come in bit-exact, never handed back to their sender; injected
// drops repeat and delays hold a frame back; a frame from the future is
// refused and counted; a neighbour whose node is gone is lost, and back when
// heard again. Every wait is bounded.
#include "corral/net/observation_share.h"

#include <chrono>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "net/frames.h"
#include "net/loopback_domain.h"

namespace corral::net {
namespace {

using std::chrono::milliseconds;
using Steady = std::chrono::steady_clock;
using testing::ExpectSameFrame;
using testing::RandomFrame;
using testing::WaitFor;

const std::vector<int> kTeam = {1, 2, 3};

ObservationShare::Options Share(int id) {
  ObservationShare::Options o;
  o.id = id;
  o.filter.team = kTeam;
  return o;
}

class ObservationShareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    domain_ = testing::TestDomain(::testing::UnitTest::GetInstance()->random_seed() + 144, &error);
    ASSERT_TRUE(domain_) << error;
    a_ = Participant::Create(domain_->id(), &error);
    b_ = Participant::Create(domain_->id(), &error);
    ASSERT_TRUE(a_ && b_) << error;
    one_ = Endpoint<corral_Observations>::Open(*a_, Role::kReadWrite, &error);
    two_ = Endpoint<corral_Observations>::Open(*b_, Role::kReadWrite, &error);
    ASSERT_TRUE(one_ && two_) << error;
    ASSERT_TRUE(WaitFor([&] {
      return one_->writer().MatchedReaders() == 2 && two_->writer().MatchedReaders() == 2;
    })) << "the endpoints did not match";
  }
  void TearDown() override {
    two_.reset();
    one_.reset();
    b_.reset();
    a_.reset();
    domain_.reset();
  }

  // The frames `share` hands on within `timeout` once it holds `want`.
  static std::vector<FrameDetections> Receive(ObservationShare& share, size_t want,
                                              milliseconds timeout = milliseconds(5000)) {
    std::vector<FrameDetections> frames;
    WaitFor(
        [&] {
          share.Exchange(std::chrono::seconds(1000),
                         [&](const FrameDetections& f) { frames.push_back(f); });
          return frames.size() >= want;
        },
        timeout);
    return frames;
  }

  std::optional<Domain> domain_;
  std::optional<Participant> a_, b_;
  std::optional<Endpoint<corral_Observations>> one_, two_;
  std::ostringstream err_;
};

TEST_F(ObservationShareTest, FramesGoOutAndComeInButNeverBackToTheirSender) {
  ObservationShare one(Share(1), *one_, err_), two(Share(2), *two_, err_);
  const FrameDetections from_one = RandomFrame(1, 1, kTeam), from_two = RandomFrame(2, 2, kTeam);
  one.Queue(Steady::now(), from_one);
  two.Queue(Steady::now(), from_two);
  EXPECT_TRUE(one.Pending());
  // Each Exchange sends first: one's frame goes, then two's with two's
  // first receive.
  one.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
  EXPECT_FALSE(one.Pending());
  std::vector<FrameDetections> at_two = Receive(two, 1);
  std::vector<FrameDetections> at_one = Receive(one, 1);
  ASSERT_EQ(at_two.size(), 1u);
  ASSERT_EQ(at_one.size(), 1u);
  ExpectSameFrame(from_one, at_two[0]);
  ExpectSameFrame(from_two, at_one[0]);
  EXPECT_FALSE(one.Pending());
  EXPECT_EQ(one.published(), 1);
  EXPECT_EQ(one.filter().accepted(), 1u) << "its own frame is not taken in";
  // Nothing more comes: its own frame is never handed back.
  EXPECT_EQ(Receive(one, 1, milliseconds(300)).size(), 0u);
  EXPECT_EQ(err_.str(), "");
}

TEST_F(ObservationShareTest, InjectedDropsRepeatAndADelayHoldsAFrameBack) {
  ObservationShare::Options lossy = Share(1);
  lossy.fault_drop = 0.5;
  ObservationShare a(lossy, *one_, err_), b(lossy, *one_, err_);
  for (int k = 0; k < 200; ++k) {
    a.Queue(Steady::now(), RandomFrame(k, 1, kTeam));
    b.Queue(Steady::now(), RandomFrame(k, 1, kTeam));
  }
  EXPECT_EQ(a.injected_drops(), b.injected_drops()) << "seeded by the robot's id";
  EXPECT_GT(a.injected_drops(), 60);
  EXPECT_LT(a.injected_drops(), 140);

  ObservationShare::Options all = Share(1);
  all.fault_drop = 1.0;
  ObservationShare silent(all, *one_, err_);
  silent.Queue(Steady::now(), RandomFrame(1, 1, kTeam));
  EXPECT_FALSE(silent.Pending());
  EXPECT_EQ(silent.injected_drops(), 1);

  ObservationShare::Options late = Share(1);
  late.fault_delay = std::chrono::microseconds(300'000);
  ObservationShare held(late, *one_, err_), two(Share(2), *two_, err_);
  const auto queued = Steady::now();
  held.Queue(queued, RandomFrame(3, 1, kTeam));
  held.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
  if (Steady::now() - queued < milliseconds(250)) {
    EXPECT_TRUE(held.Pending()) << "sent before its delay";
    EXPECT_EQ(held.published(), 0);
  }
  EXPECT_TRUE(WaitFor([&] {
    held.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
    return !held.Pending();
  }));
  EXPECT_GE(Steady::now() - queued, milliseconds(300));
  EXPECT_EQ(held.published(), 1);
  EXPECT_EQ(Receive(two, 1).size(), 1u);
}

TEST_F(ObservationShareTest, AFrameFromTheFutureIsRefusedAndCounted) {
  ObservationShare one(Share(1), *one_, err_), two(Share(2), *two_, err_);
  FrameDetections ahead = RandomFrame(4, 1, kTeam);
  ahead.stamp = std::chrono::seconds(2000);  // the receiver's clock is at 1000 s
  one.Queue(Steady::now(), ahead);
  one.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
  EXPECT_TRUE(WaitFor([&] {
    two.Exchange(std::chrono::seconds(1000),
                 [](const FrameDetections&) { ADD_FAILURE() << "a refused frame was handed on"; });
    return two.filter().dropped()[DropReason::kFutureStamp] == 1;
  }));
  EXPECT_EQ(two.filter().accepted(), 0u);
}

TEST_F(ObservationShareTest, ANeighbourWhoseNodeIsGoneIsLostAndBackWhenHeard) {
  ObservationShare one(Share(1), *one_, err_);
  {
    ObservationShare two(Share(2), *two_, err_);
    two.Queue(Steady::now(), RandomFrame(5, 2, kTeam));
    two.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
    ASSERT_EQ(Receive(one, 1).size(), 1u);
  }
  two_.reset();  // robot 2's writer is gone
  EXPECT_TRUE(WaitFor([&] {
    one.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
    return one.lost().count(2) > 0;
  }));
  EXPECT_EQ(one.ever_lost(), std::set<int>{2});
  std::string error;
  two_ = Endpoint<corral_Observations>::Open(*b_, Role::kReadWrite, &error);
  ASSERT_TRUE(two_) << error;
  ASSERT_TRUE(WaitFor([&] { return two_->writer().MatchedReaders() == 2; }));
  ObservationShare back(Share(2), *two_, err_);
  back.Queue(Steady::now(), RandomFrame(6, 2, kTeam));
  back.Exchange(std::chrono::seconds(1000), [](const FrameDetections&) {});
  ASSERT_EQ(Receive(one, 1).size(), 1u);
  EXPECT_TRUE(one.lost().empty()) << "a restarted node is back";
  EXPECT_EQ(one.ever_lost(), std::set<int>{2});
}

}  // namespace
}  // namespace corral::net
