// The world/robot lockstep on a loopback domain of its own: a LockstepWorld
// and robots in threads, each on its own participant, answering every truth
// as a node does (LockstepRobot::Poll, RobotEndpoints::PublishControl). Every
// step is answered in order with each robot's own command; a robot that
// stops answering ends the world's wait at the step timeout, named; a robot
// that joins late is waited for; one that leaves (its node gone) is no
// longer waited for; robots that never come end the join. Every loop is
// bounded in count and time.
#include "corral/net/lockstep.h"

#include <atomic>
#include <chrono>
#include <climits>
#include <memory>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "net/loopback_domain.h"

namespace corral::net {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

const std::vector<int> kTeam = {1, 2, 3};
constexpr int64_t kPeriodNs = 50'000'000;  // the world's control step
const auto kBound = std::chrono::seconds(30);

struct RobotPlan {
  int id = 0;
  int answers = INT_MAX;        // steps answered; then silent (or gone)
  bool leaves = false;          // after its answers, its node is gone
  milliseconds start_delay{0};  // joins this late
  bool meets = true;            // waits for its teammates before answering
};

// One robot's node reduced to its lockstep half: it meets the team, then
// answers each new truth at step k with u = (id, k) in GoToGoal, until the
// world's last truth, its plan's end, the stop flag or kBound.
class Robot {
 public:
  Robot(uint32_t domain_id, RobotPlan plan, std::atomic<bool>* stop)
      : thread_([=, this] { Run(domain_id, plan, stop); }) {}
  ~Robot() { thread_.join(); }
  // The stamps it saw, in order; complete once the robot has finished.
  const std::vector<Nanoseconds>& seen() const { return seen_; }
  bool finished() const { return finished_; }
  const std::string& error() const { return error_; }

 private:
  void Run(uint32_t domain_id, RobotPlan plan, std::atomic<bool>* stop) {
    std::this_thread::sleep_for(plan.start_delay);
    std::optional<Participant> participant = Participant::Create(domain_id, &error_);
    std::optional<RobotEndpoints> endpoints =
        participant ? RobotEndpoints::Open(*participant, true, &error_) : std::nullopt;
    if (!endpoints) return;
    LockstepRobot lockstep(*endpoints, kTeam);
    std::string why;
    if (plan.meets && !lockstep.WaitForTeam(
                          milliseconds(10000), [&] { return !*stop; }, &why)) {
      error_ = why;
    }
    const auto deadline = Clock::now() + kBound;
    int answered = 0;
    while (!*stop && Clock::now() < deadline) {
      std::optional<TruthView> t = lockstep.Poll();
      if (!t) {
        std::this_thread::sleep_for(milliseconds(1));
        continue;
      }
      if (t->done) break;
      seen_.push_back(t->stamp);
      if (answered == plan.answers) {
        if (plan.leaves) break;
        continue;
      }
      ControllerOutput u;
      u.u = Vec2(plan.id, static_cast<double>(t->stamp.count() / kPeriodNs));
      u.mode = Mode::kGoToGoal;
      u.closure_achieved = plan.id % 2 == 0;
      if (!endpoints->PublishControl(plan.id, t->stamp, static_cast<uint32_t>(answered), &u, true,
                                     &error_)) {
        return;
      }
      ++answered;
    }
    finished_ = true;
  }

  std::vector<Nanoseconds> seen_;
  std::atomic<bool> finished_{false};
  std::string error_;
  std::thread thread_;
};

class LockstepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 142;
    domain_ = testing::TestDomain(salt, &error);
    ASSERT_TRUE(domain_) << error;
    participant_ = Participant::Create(domain_->id(), &error);
    ASSERT_TRUE(participant_) << error;
  }
  void TearDown() override {
    stop_ = true;
    robots_.clear();
    world_.reset();
    participant_.reset();
    domain_.reset();
  }

  void OpenWorld(milliseconds join_timeout, milliseconds step_timeout) {
    LockstepWorld::Options options;
    options.team = kTeam;
    options.join_timeout = join_timeout;
    options.step_timeout = step_timeout;
    std::string error;
    world_ = LockstepWorld::Open(*participant_, options, report_, &error);
    ASSERT_TRUE(world_) << error;
  }
  void Start(RobotPlan plan) {
    robots_.push_back(std::make_unique<Robot>(domain_->id(), plan, &stop_));
  }
  LockstepWorld::StepResult Step(int k) {
    return world_->Step(Nanoseconds(k * kPeriodNs), Pose2(0, 0, 0), Poses(), [] { return false; });
  }
  void Finish(int k) {
    world_->Finish(Nanoseconds(k * kPeriodNs), Pose2(), Poses(), milliseconds(2000));
  }
  static std::vector<Pose2> Poses() { return {Pose2(1, 0, 0), Pose2(0, 1, 0), Pose2(-1, 0, 0)}; }
  // Robot `i` of the team answered step k with its own command.
  void ExpectAnswered(size_t i, int k) {
    const LockstepWorld::Answer& a = world_->answers()[i];
    ASSERT_TRUE(a.u) << "robot " << kTeam[i] << " at step " << k;
    EXPECT_EQ(*a.u, Vec2(kTeam[i], static_cast<double>(k)))
        << "robot " << kTeam[i] << " at step " << k;
    EXPECT_EQ(a.mode, Mode::kGoToGoal);
    EXPECT_EQ(a.closure, kTeam[i] % 2 == 0) << "robot " << kTeam[i] << "'s status claim";
  }
  // Waits (within kBound) for the robots to see the world's last truth.
  void JoinRobots() {
    const auto deadline = Clock::now() + kBound;
    for (const auto& r : robots_) {
      while (!r->finished() && Clock::now() < deadline)
        std::this_thread::sleep_for(milliseconds(5));
    }
  }

  std::optional<Domain> domain_;
  std::optional<Participant> participant_;
  std::ostringstream report_;
  std::optional<LockstepWorld> world_;
  std::atomic<bool> stop_{false};
  std::vector<std::unique_ptr<Robot>> robots_;
};

TEST_F(LockstepTest, EveryStepIsAnsweredInOrderByEveryRobot) {
  OpenWorld(milliseconds(20000), milliseconds(5000));
  for (int id : kTeam) Start({id});
  constexpr int kSteps = 25;
  for (int k = 0; k < kSteps; ++k) {
    const LockstepWorld::StepResult r = Step(k);
    ASSERT_EQ(r.outcome, LockstepWorld::Outcome::kStep) << "step " << k;
    EXPECT_TRUE(r.unanswered.empty()) << "step " << k;
    for (size_t i = 0; i < kTeam.size(); ++i) ExpectAnswered(i, k);
  }
  EXPECT_TRUE(world_->joined());
  Finish(kSteps);
  JoinRobots();
  std::vector<Nanoseconds> stamps;
  for (int k = 0; k < kSteps; ++k) stamps.push_back(Nanoseconds(k * kPeriodNs));
  for (const auto& r : robots_) {
    EXPECT_TRUE(r->finished()) << "a robot did not see the world's last truth";
    EXPECT_EQ(r->seen(), stamps) << "a robot saw the steps out of order, twice or not at all";
    EXPECT_EQ(r->error(), "");
  }
  world_->Report(report_);
  EXPECT_EQ(report_.str(), "") << "no step missed, no sample refused";
}

TEST_F(LockstepTest, ASilentRobotEndsTheStepAtItsTimeoutAndIsNamed) {
  OpenWorld(milliseconds(20000), milliseconds(300));
  Start({1});
  Start({2, 3});  // answers steps 0-2, then keeps its node but says nothing
  Start({3});
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(Step(k).outcome, LockstepWorld::Outcome::kStep);
    ExpectAnswered(1, k);
  }
  for (int k = 3; k < 5; ++k) {
    const auto started = Clock::now();
    const LockstepWorld::StepResult r = Step(k);
    const double waited = std::chrono::duration<double>(Clock::now() - started).count();
    ASSERT_EQ(r.outcome, LockstepWorld::Outcome::kStep);
    EXPECT_THAT(r.unanswered, ElementsAre(2));
    EXPECT_GE(waited, 0.3);
    EXPECT_LT(waited, 3.0);
    EXPECT_FALSE(world_->answers()[1].u) << "a silent robot stands still";
    EXPECT_EQ(world_->answers()[1].mode, Mode::kGoToGoal) << "its last claim stands";
    EXPECT_TRUE(world_->answers()[1].closure) << "its last claim stands";
    ExpectAnswered(0, k);
    ExpectAnswered(2, k);
  }
  Finish(5);
  world_->Report(report_);
  EXPECT_EQ(report_.str(),
            "robot 2: 2 control step(s) without its command, 0 malformed sample(s) refused\n");
}

TEST_F(LockstepTest, ALateRobotIsWaitedForAndGetsTheTruthAgain) {
  OpenWorld(milliseconds(20000), milliseconds(5000));
  Start({1});
  Start({2});
  Start({3, INT_MAX, false, milliseconds(1500)});
  const auto started = Clock::now();
  const LockstepWorld::StepResult first = Step(0);
  EXPECT_GE(std::chrono::duration<double>(Clock::now() - started).count(), 1.5);
  ASSERT_EQ(first.outcome, LockstepWorld::Outcome::kStep);
  EXPECT_TRUE(first.unanswered.empty());
  for (size_t i = 0; i < kTeam.size(); ++i) ExpectAnswered(i, 0);
  for (int k = 1; k < 5; ++k) {
    ASSERT_EQ(Step(k).outcome, LockstepWorld::Outcome::kStep);
    for (size_t i = 0; i < kTeam.size(); ++i) ExpectAnswered(i, k);
  }
  Finish(5);
}

TEST_F(LockstepTest, ARobotWhoseNodeIsGoneIsNoLongerWaitedFor) {
  // A step timeout far beyond the liveliness lease: the steps after the
  // robot leaves go on once its writers are lost, not at the timeout.
  OpenWorld(milliseconds(20000), milliseconds(20000));
  Start({1});
  Start({2});
  Start({3, 2, true});
  for (int k = 0; k < 2; ++k) ASSERT_EQ(Step(k).outcome, LockstepWorld::Outcome::kStep);
  const auto started = Clock::now();
  const LockstepWorld::StepResult r = Step(2);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - started).count(), 10.0);
  ASSERT_EQ(r.outcome, LockstepWorld::Outcome::kStep);
  EXPECT_TRUE(r.unanswered.empty()) << "a lost robot is not waited for";
  EXPECT_FALSE(world_->answers()[2].u);
  ExpectAnswered(0, 2);
  ExpectAnswered(1, 2);
  Finish(3);
}

TEST_F(LockstepTest, RobotsThatNeverComeEndTheJoinNamed) {
  OpenWorld(milliseconds(300), milliseconds(300));
  Start({2, INT_MAX, false, milliseconds(0), false});
  const auto started = Clock::now();
  const LockstepWorld::StepResult r = Step(0);
  const double waited = std::chrono::duration<double>(Clock::now() - started).count();
  EXPECT_EQ(r.outcome, LockstepWorld::Outcome::kNotJoined);
  EXPECT_THAT(r.unanswered, ElementsAre(1, 3));
  EXPECT_GE(waited, 0.3);
  EXPECT_LT(waited, 3.0);
  EXPECT_FALSE(world_->joined());
  Finish(0);
  stop_ = true;
}

TEST_F(LockstepTest, AStopEndsTheWait) {
  OpenWorld(milliseconds(20000), milliseconds(20000));
  const auto started = Clock::now();
  int calls = 0;
  const LockstepWorld::StepResult r =
      world_->Step(Nanoseconds(0), Pose2(), Poses(), [&] { return ++calls > 3; });
  EXPECT_EQ(r.outcome, LockstepWorld::Outcome::kStopped);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - started).count(), 2.0);
}

TEST(LockstepRobot, WaitsForTheTeamToMeetAndSaysHowFarItGot) {
  std::string error;
  const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 143;
  std::optional<Domain> domain = testing::TestDomain(salt, &error);
  ASSERT_TRUE(domain) << error;
  std::optional<Participant> a = Participant::Create(domain->id(), &error);
  std::optional<Participant> b = Participant::Create(domain->id(), &error);
  ASSERT_TRUE(a && b) << error;
  std::optional<RobotEndpoints> one = RobotEndpoints::Open(*a, true, &error);
  std::optional<RobotEndpoints> two = RobotEndpoints::Open(*b, true, &error);
  ASSERT_TRUE(one && two) << error;
  std::string why;
  EXPECT_TRUE(LockstepRobot(*one, {1, 2})
                  .WaitForTeam(
                      milliseconds(10000), [] { return true; }, &why))
      << why;
  const auto started = Clock::now();
  EXPECT_FALSE(LockstepRobot(*one, {1, 2, 3})
                   .WaitForTeam(
                       milliseconds(300), [] { return true; }, &why));
  EXPECT_GE(std::chrono::duration<double>(Clock::now() - started).count(), 0.3);
  EXPECT_EQ(why, "observations matched to 1 and from 1 of 2 teammates");
  EXPECT_FALSE(LockstepRobot(*one, {1, 2, 3})
                   .WaitForTeam(
                       milliseconds(10000), [] { return false; }, &why));
}

TEST(LockstepWorldOptions, ATeamItCannotServeIsRefused) {
  LockstepWorld::Options o;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  o.team = {1, 2, 1};
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("robot 1"));
  o.team = {1, 2};
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.resend = milliseconds(0);
  EXPECT_FALSE(o.IsValid(&error));
}

}  // namespace
}  // namespace corral::net
