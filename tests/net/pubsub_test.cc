// Publish/subscribe in one process on a loopback domain of its own: frames
// arrive bit-exact, malformed ones are dropped by the filter, a deleted writer
// and a silent one are noticed, stale samples expire.
#include <chrono>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "corral/net/liveness.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/topics.h"
#include "net/frames.h"
#include "net/loopback_domain.h"

namespace corral::net {
namespace {

using std::chrono::milliseconds;
using testing::ExpectSameFrame;
using testing::RandomFrame;
using testing::TestDomain;
using testing::WaitFor;

const std::vector<int> kTeam = {1, 2, 3};

class PubSubTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 17;
    domain_ = TestDomain(salt, &error);
    ASSERT_TRUE(domain_) << error;
    a_ = Participant::Create(domain_->id(), &error);
    ASSERT_TRUE(a_) << error;
    b_ = Participant::Create(domain_->id(), &error);
    ASSERT_TRUE(b_) << error;
    topic_a_ = Topic<corral_Observations>::Create(*a_, &error);
    ASSERT_TRUE(topic_a_) << error;
    topic_b_ = Topic<corral_Observations>::Create(*b_, &error);
    ASSERT_TRUE(topic_b_) << error;
  }
  // Entities go children first (the optionals in reverse order).
  void TearDown() override {
    reader_.reset();
    writer_.reset();
    topic_b_.reset();
    topic_a_.reset();
    b_.reset();
    a_.reset();
    domain_.reset();
  }

  void MakeEndpoints(const QosOptions& qos = ObservationsQosOptions()) {
    std::string error;
    writer_ = Writer<corral_Observations>::Create(*a_, *topic_a_, &error, qos);
    ASSERT_TRUE(writer_) << error;
    reader_ = Reader<corral_Observations>::Create(*b_, *topic_b_, &error, qos);
    ASSERT_TRUE(reader_) << error;
    ASSERT_TRUE(
        WaitFor([&] { return writer_->MatchedReaders() == 1 && reader_->MatchedWriters() == 1; },
                milliseconds(5000)))
        << "writer and reader did not match";
  }

  std::optional<Domain> domain_;
  std::optional<Participant> a_, b_;
  std::optional<Topic<corral_Observations>> topic_a_, topic_b_;
  std::optional<Writer<corral_Observations>> writer_;
  std::optional<Reader<corral_Observations>> reader_;
};

TEST_F(PubSubTest, FramesArriveExactThroughAWaitSet) {
  MakeEndpoints();
  std::string error;
  auto waitset = WaitSet::Create(*b_, &error);
  ASSERT_TRUE(waitset) << error;
  ASSERT_TRUE(waitset->Attach(reader_->condition(), 1, &error)) << error;

  constexpr int kFrames = 20;
  ObservationFilter::Options options;
  options.team = kTeam;
  ObservationFilter filter(options);
  for (int i = 0; i < kFrames; ++i) {
    const FrameDetections sent = RandomFrame(static_cast<uint64_t>(i), 1, kTeam);
    ObservationsMessage message;
    ASSERT_TRUE(message.Assign(sent, static_cast<uint32_t>(i), &error)) << error;
    ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
    // One at a time: keep-last 4 must not overwrite anything here.
    const auto woke = waitset->Wait(milliseconds(2000));
    ASSERT_EQ(woke.size(), 1u) << "frame " << i << " did not arrive";
    EXPECT_EQ(woke[0], 1);
    int got = 0;
    reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      ASSERT_TRUE(info.valid_data);
      EXPECT_EQ(s.header.seq, static_cast<uint32_t>(i));
      const auto frame = filter.Accept(s, sent.stamp);
      ASSERT_TRUE(frame) << filter.last_error();
      ExpectSameFrame(sent, *frame);
      ++got;
    });
    EXPECT_EQ(got, 1);
  }
  EXPECT_EQ(filter.accepted(), static_cast<uint64_t>(kFrames));
  EXPECT_TRUE(waitset->Wait(milliseconds(50)).empty()) << "nothing more was sent";
}

TEST_F(PubSubTest, MalformedSampleOnTheWireIsDropped) {
  MakeEndpoints();
  std::string error;
  const FrameDetections sent = RandomFrame(5, 2, kTeam);
  ObservationsMessage message;
  ASSERT_TRUE(message.Assign(sent, 0, &error)) << error;
  testing::SampleCopy bad(message.sample());
  bad.bearings[0][0].y = std::nan("");
  ASSERT_TRUE(writer_->Write(bad.sample, &error)) << error;
  ObservationFilter::Options options;
  options.team = kTeam;
  ObservationFilter filter(options);
  int taken = 0;
  ASSERT_TRUE(WaitFor(
      [&] {
        taken += reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (info.valid_data) {
            EXPECT_FALSE(filter.Accept(s, sent.stamp));
          }
        });
        return taken > 0;
      },
      milliseconds(2000)));
  EXPECT_EQ(filter.dropped()[DropReason::kNonFinite], 1u);
  EXPECT_EQ(filter.accepted(), 0u);
}

TEST_F(PubSubTest, DeletedWriterIsNoticedPerRobot) {
  MakeEndpoints();
  std::string error;
  ObservationsMessage message;
  ASSERT_TRUE(message.Assign(RandomFrame(1, 3, kTeam), 0, &error)) << error;
  ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
  RobotLiveness liveness;
  ASSERT_TRUE(WaitFor(
      [&] {
        reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
          liveness.Observe(s.robot_id, info);
        });
        return liveness.alive(3);
      },
      milliseconds(2000)));
  EXPECT_TRUE(liveness.Poll(reader_->get()).empty());
  EXPECT_EQ(liveness.alive_robots(), std::vector<uint32_t>{3});

  writer_.reset();
  // The instance of robot 3 goes NOT_ALIVE_NO_WRITERS (not disposed: the
  // presets unregister), in a sample with no data but its key.
  int no_writers = 0;
  std::vector<uint32_t> lost;
  ASSERT_TRUE(WaitFor(
      [&] {
        reader_->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
          no_writers += !info.valid_data && s.robot_id == 3 &&
                        info.instance_state == DDS_NOT_ALIVE_NO_WRITERS_INSTANCE_STATE;
          liveness.Observe(s.robot_id, info);
        });
        lost = liveness.Poll(reader_->get());
        return !lost.empty();
      },
      milliseconds(2000)))
      << "robot 3's writer went away unnoticed";
  EXPECT_EQ(lost, std::vector<uint32_t>{3});
  EXPECT_EQ(no_writers, 1);
  EXPECT_FALSE(liveness.alive(3));
  EXPECT_TRUE(liveness.Poll(reader_->get()).empty()) << "reported twice";
  EXPECT_EQ(reader_->MatchedWriters(), 0);
}

TEST_F(PubSubTest, SilentWriterMissesItsDeadline) {
  MakeEndpoints();  // deadline 200 ms
  std::string error;
  ObservationsMessage message;
  ASSERT_TRUE(message.Assign(RandomFrame(2, 2, kTeam), 0, &error)) << error;
  EXPECT_EQ(reader_->DeadlineMissed().total_count, 0u);
  ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
  // The status names the instance (robot) that missed it: robot 2.
  dds_requested_deadline_missed_status_t status{};
  ASSERT_TRUE(WaitFor(
      [&] {
        status = reader_->DeadlineMissed();
        return status.total_count > 0;
      },
      milliseconds(2000)))
      << "no deadline miss after a single sample";
  corral_Observations key{};
  ASSERT_EQ(dds_instance_get_key(reader_->get(), status.last_instance_handle, &key),
            DDS_RETCODE_OK);
  EXPECT_EQ(key.robot_id, 2u);
}

TEST_F(PubSubTest, ExpiredSamplesAreNotDelivered) {
  QosOptions qos = ObservationsQosOptions();
  qos.lifespan = milliseconds(100);
  MakeEndpoints(qos);
  std::string error;
  ObservationsMessage message;
  ASSERT_TRUE(message.Assign(RandomFrame(4, 1, kTeam), 0, &error)) << error;
  ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
  std::this_thread::sleep_for(milliseconds(400));
  int valid = 0;
  reader_->Take(
      [&](const corral_Observations&, const dds_sample_info_t& info) { valid += info.valid_data; });
  EXPECT_EQ(valid, 0) << "a sample past its 100 ms lifespan was delivered";
  // And a fresh one is.
  ASSERT_TRUE(writer_->Write(message.sample(), &error)) << error;
  EXPECT_TRUE(WaitFor(
      [&] {
        reader_->Take([&](const corral_Observations&, const dds_sample_info_t& info) {
          valid += info.valid_data;
        });
        return valid == 1;
      },
      milliseconds(2000)));
}

TEST(QosTest, OptionsAreChecked) {
  std::string error;
  EXPECT_TRUE(ObservationsQosOptions().IsValid(&error)) << error;
  EXPECT_TRUE(CommandQosOptions().IsValid(&error)) << error;
  QosOptions bad = StatusQosOptions();
  bad.history_depth = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("history_depth"), std::string::npos);
  bad = StatusQosOptions();
  bad.liveliness_lease = milliseconds(0);
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("liveliness_lease"), std::string::npos);
}

TEST(EntityTest, OwnsMovesAndDeletesOnce) {
  const dds_entity_t raw = dds_create_participant(TestDomainId(4), nullptr, nullptr);
  ASSERT_GT(raw, 0);
  Entity a(raw);
  Entity b(std::move(a));
  EXPECT_FALSE(a);  // NOLINT(bugprone-use-after-move): moved-from is empty by contract
  EXPECT_EQ(b.get(), raw);
  EXPECT_GE(dds_get_parent(raw), 0) << "alive while owned";
  b.Reset();
  EXPECT_FALSE(b);
  EXPECT_LT(dds_get_parent(raw), 0) << "deleted by Reset";
  b.Reset();  // nothing left to delete
}

TEST(LoopbackTest, ConfigBindsToLoopbackWithTheTag) {
  LoopbackOptions options;
  options.tag = "corral-x";
  options.participant_lease = milliseconds(1500);
  const std::string xml = LoopbackConfig(options);
  EXPECT_NE(xml.find("address=\"127.0.0.1\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Tag>corral-x</Tag>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<LeaseDuration>1500ms</LeaseDuration>"), std::string::npos) << xml;
  EXPECT_EQ(LoopbackConfig().find("<Tag>"), std::string::npos);
  for (int salt = 0; salt < 500; ++salt) {
    EXPECT_GE(TestDomainId(salt), 1u);
    EXPECT_LE(TestDomainId(salt), 200u);
  }
  EXPECT_NE(TestDomainId(1), TestDomainId(2));
  EXPECT_NE(TestTag(1), TestTag(2));
}

TEST(DomainTest, ABadConfigurationIsAnError) {
  std::string error;
  EXPECT_FALSE(Domain::Create(
      TestDomainId(3), "<CycloneDDS><Domain><NoSuchElement/></Domain></CycloneDDS>", &error));
  EXPECT_NE(error.find("creating DDS domain"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral::net
