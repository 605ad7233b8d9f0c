// Two processes on a loopback domain of their own: this test and net_peer
// (started with fork/exec, killed on any failure). Observations travel both
// ways bit-exact; a killed peer is noticed within its liveliness lease. Every
// loop has a deadline.
#include <chrono>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "corral/net/liveness.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/topics.h"
#include "net/child.h"
#include "net/frames.h"

namespace corral::net {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using testing::Child;
using testing::ExpectSameFrame;
using testing::RandomFrame;

class MultiProcessTest : public ::testing::Test {
 protected:
  void Join(int salt) {
    std::string error;
    domain_id_ = TestDomainId(salt);
    tag_ = TestTag(salt);
    LoopbackOptions options;
    options.tag = tag_;
    domain_ = Domain::Create(domain_id_, LoopbackConfig(options), &error);
    ASSERT_TRUE(domain_) << error;
    participant_ = Participant::Create(domain_id_, &error);
    ASSERT_TRUE(participant_) << error;
    topic_ = Topic<corral_Observations>::Create(*participant_, &error);
    ASSERT_TRUE(topic_) << error;
    writer_ = Writer<corral_Observations>::Create(*participant_, *topic_, &error);
    ASSERT_TRUE(writer_) << error;
    reader_ = Reader<corral_Observations>::Create(*participant_, *topic_, &error);
    ASSERT_TRUE(reader_) << error;
  }
  void TearDown() override {
    reader_.reset();
    writer_.reset();
    topic_.reset();
    participant_.reset();
    domain_.reset();
  }
  std::vector<std::string> PeerArgs(const std::string& mode, int count, int timeout_ms,
                                    const std::string& tag_suffix = "") const {
    return {CORRAL_NET_PEER,
            "--domain",
            std::to_string(domain_id_),
            "--tag",
            tag_ + tag_suffix,
            "--robot",
            "2",
            "--mode",
            mode,
            "--count",
            std::to_string(count),
            "--timeout-ms",
            std::to_string(timeout_ms)};
  }
  // Until the peer's writer and reader both matched ours (2 = ours + its).
  bool WaitForPeer(milliseconds timeout) const {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      if (writer_->MatchedReaders() >= 2 && reader_->MatchedWriters() >= 2) return true;
      std::this_thread::sleep_for(milliseconds(10));
    }
    return false;
  }

  uint32_t domain_id_ = 0;
  std::string tag_;
  std::optional<Domain> domain_;
  std::optional<Participant> participant_;
  std::optional<Topic<corral_Observations>> topic_;
  std::optional<Writer<corral_Observations>> writer_;
  std::optional<Reader<corral_Observations>> reader_;
};

TEST_F(MultiProcessTest, ObservationsAreEchoedExactly) {
  Join(101);
  constexpr int kEchoes = 25;
  Child peer(PeerArgs("echo", kEchoes, 12000));
  ASSERT_TRUE(peer.started());
  ASSERT_TRUE(WaitForPeer(milliseconds(8000))) << "net_peer was not discovered";

  ObservationFilter::Options options;
  options.team = {1, 2};
  ObservationFilter filter(options);
  std::map<uint32_t, FrameDetections> sent;
  int echoes = 0;
  std::string error;
  ObservationsMessage message;
  const auto deadline = Clock::now() + milliseconds(8000);
  for (uint32_t seq = 0; echoes < kEchoes && Clock::now() < deadline; ++seq) {
    // Tags and maybe the goal only: echoed by robot 2, a collar of 2 would be
    // (rightly) refused.
    FrameDetections frame = RandomFrame(seq, 1, {1});
    frame.stamp = std::chrono::nanoseconds(0);
    ASSERT_TRUE(message.Assign(frame, seq, &error)) << error;
    ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
    sent[seq] = frame;
    std::this_thread::sleep_for(milliseconds(20));
    reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      if (!info.valid_data || s.robot_id == 1) return;
      auto echo = filter.Accept(s, std::chrono::nanoseconds(0));
      ASSERT_TRUE(echo) << filter.last_error();
      EXPECT_EQ(echo->observer, 2);
      auto it = sent.find(s.header.seq);
      ASSERT_NE(it, sent.end()) << "echo of unsent seq " << s.header.seq;
      FrameDetections expected = it->second;
      expected.observer = 2;
      ExpectSameFrame(expected, *echo);
      ++echoes;
    });
  }
  // Observations are best-effort: on a loaded machine an echo may be lost
  // on the way back (seen: 24 of 25 under ctest -j2), and the peer stops
  // after kEchoes.
  EXPECT_GE(echoes, kEchoes - 2) << "of " << sent.size() << " frames sent";
  EXPECT_EQ(filter.dropped().Total(), 0u) << filter.dropped().BriefReport();
  const auto status = peer.WaitExit(milliseconds(5000));
  ASSERT_TRUE(status) << "net_peer did not finish";
  EXPECT_EQ(*status, 0);
}

TEST_F(MultiProcessTest, KilledPeerIsNoticedWithinItsLease) {
  Join(102);
  const auto lease = ObservationsQosOptions().liveliness_lease;
  Child peer(PeerArgs("publish", 0, 15000));
  ASSERT_TRUE(peer.started());
  RobotLiveness liveness;
  auto deadline = Clock::now() + milliseconds(8000);
  while (!liveness.alive(2) && Clock::now() < deadline) {
    reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      liveness.Observe(s.robot_id, info);
    });
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_TRUE(liveness.alive(2)) << "nothing from net_peer";
  EXPECT_TRUE(liveness.Poll(reader_->get()).empty());

  peer.Kill();
  const auto killed = Clock::now();
  std::vector<uint32_t> lost;
  deadline = killed + lease + milliseconds(3000);
  while (lost.empty() && Clock::now() < deadline) {
    reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      liveness.Observe(s.robot_id, info);
    });
    lost = liveness.Poll(reader_->get());
    std::this_thread::sleep_for(milliseconds(5));
  }
  const auto noticed = std::chrono::duration_cast<milliseconds>(Clock::now() - killed);
  ASSERT_EQ(lost, std::vector<uint32_t>{2}) << "robot 2 was not reported lost";
  std::printf("killed peer noticed after %lld ms (lease %lld ms)\n",
              static_cast<long long>(noticed.count()),
              static_cast<long long>(std::chrono::duration_cast<milliseconds>(lease).count()));
  // The lease plus Cyclone's lease-check granularity.
  EXPECT_LE(noticed, lease + milliseconds(500));
  EXPECT_FALSE(liveness.alive(2));
  // Then its participant's lease (LoopbackOptions::participant_lease) ends,
  // taking the writer's match, which is not a second loss.
  deadline = Clock::now() + LoopbackOptions().participant_lease + milliseconds(1000);
  while (reader_->MatchedWriters() > 1 && Clock::now() < deadline) {
    EXPECT_TRUE(liveness.Poll(reader_->get()).empty()) << "reported twice";
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_EQ(reader_->MatchedWriters(), 1) << "the peer's writer is still matched";
  EXPECT_TRUE(liveness.Poll(reader_->get()).empty()) << "reported twice";
}

TEST_F(MultiProcessTest, AnotherRunsTagIsNotSeen) {
  Join(103);
  // Same domain id, another discovery tag: as two test runs that drew the
  // same id.
  Child peer(PeerArgs("publish", 0, 10000, "-other"));
  ASSERT_TRUE(peer.started());
  int heard = 0;
  const auto until = Clock::now() + milliseconds(2000);
  while (Clock::now() < until) {
    reader_->Take(
        [&](const corral_Observations& s, const dds_sample_info_t&) { heard += s.robot_id == 2; });
    std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_EQ(heard, 0);
  EXPECT_EQ(reader_->MatchedWriters(), 1);  // ours alone
  EXPECT_FALSE(peer.WaitExit(milliseconds(0))) << "net_peer died instead of publishing";
}

}  // namespace
}  // namespace corral::net
