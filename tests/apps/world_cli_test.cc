// `corral world` and `corral node --camera sim` closing the loop over Cyclone
// DDS on loopback (a domain id and tag of each test's own): three robot
// nodes, each seeing only the camera it renders from the world's truth, carry
// the object to the goal, judged by the oracle on the truth, recorded by
// `corral record` into a dataset that replays; with 20% of the
// observations lost and the rest 100 ms late; with a node killed (its
// neighbours stop) and restarted (the team carries on); a spare robot of six
// killed (the five left carry on); with DDS Security.
// Every child is killed if the test fails or overruns.
#include <signal.h>

#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "child_process.h"
#include "command_test.h"
#include "corral/control/geometry.h"
#include "corral/net/loopback.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using testing::ChildProcess;
using testing::Clock;
using ::testing::Contains;
using ::testing::HasSubstr;
using testing::LastJsonLine;

const fs::path kData = fs::path(CORRAL_SOURCE_DIR) / "tests" / "apps" / "data";
const fs::path kScenario = kData / "world_triangle.yaml";

class WorldTest : public testing::CommandTest {
 protected:
  // A world on its own domain and tag; nodes join with Node().
  void StartWorld(int salt, const std::vector<std::string>& extra = {},
                  const fs::path& scenario = kScenario) {
    domain_ = std::to_string(net::TestDomainId(salt));
    tag_ = net::TestTag(salt);
    scenario_ = scenario;
    std::vector<std::string> args = {scenario.string(), "--domain", domain_,
                                     "--loopback",      tag_,       "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    world_ =
        std::make_unique<ChildProcess>(args, root_ / "world.out", "world", root_ / "world.err");
    ASSERT_TRUE(world_->started());
  }
  ChildProcess& Node(int id, const std::string& name, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {
        "--id",  std::to_string(id), "--camera", "sim",   "--team", scenario_.string(), "--domain",
        domain_, "--loopback",       tag_,       "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    nodes_.push_back(std::make_unique<ChildProcess>(args, root_ / (name + ".out"), "node",
                                                    root_ / (name + ".err")));
    EXPECT_TRUE(nodes_.back()->started());
    return *nodes_.back();
  }
  // Whether the world's progress line (--progress) reached `seconds`
  // simulated within `timeout`.
  bool WorldReached(int seconds, std::chrono::seconds timeout) {
    const std::string line = " " + std::to_string(seconds) + " of ";
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      std::ifstream in(root_ / "world.err");
      if (std::string(std::istreambuf_iterator<char>(in), {}).find(line) != std::string::npos) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return false;
  }
  // The world's summary once it exits by the deadline (and every node after it).
  YAML::Node WorldResult(std::chrono::seconds timeout) {
    const auto deadline = Clock::now() + timeout;
    EXPECT_EQ(world_->WaitUntil(deadline), 0);
    for (auto& node : nodes_) node->WaitUntil(deadline + std::chrono::seconds(5));
    return LastJsonLine(root_ / "world.out");
  }

  std::string domain_, tag_;
  fs::path scenario_ = kScenario;
  std::unique_ptr<ChildProcess> world_;
  std::vector<std::unique_ptr<ChildProcess>> nodes_;
};

// The world reached the goal with no step of closure lost (no robot in
// Enclose) or claimed falsely (a status claiming it), the oracle not caged.
void ExpectCarriedToTheGoal(const YAML::Node& w) {
  ASSERT_TRUE(w["success"]) << "no world summary";
  EXPECT_TRUE(w["success"].as<bool>());
  EXPECT_EQ(w["closure_lost_steps"].as<int>(), 0);
  EXPECT_EQ(w["false_claim_steps"].as<int>(), 0);
  EXPECT_FALSE(w["escaped"].as<bool>());
  EXPECT_TRUE(w["closure_achieved"].as<bool>());
}

TEST_F(WorldTest, ThreeNodesCarryTheObjectToTheGoalAndTheRecordingReplays) {
  StartWorld(91);
  const fs::path trace = root_ / "trace1.jsonl";
  Node(1, "node1", {"--trace", trace.string()});
  for (int id = 2; id <= 3; ++id) Node(id, "node" + std::to_string(id));
  const fs::path recording = root_ / "recording";
  ChildProcess recorder(
      {recording.string(), "--team", kScenario.string(), "--domain", domain_, "--loopback", tag_},
      root_ / "record.out", "record", root_ / "record.err");
  ASSERT_TRUE(recorder.started());
  const YAML::Node w = WorldResult(std::chrono::seconds(150));
  ExpectCarriedToTheGoal(w);
  EXPECT_LT(w["time_to_goal"].as<double>(), 20.0);
  const int steps = static_cast<int>(std::lround(w["time"].as<double>() * 10));
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    EXPECT_EQ(nodes_[id - 1]->WaitUntil(Clock::now() + std::chrono::seconds(5)), 0);
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    EXPECT_NEAR(s["frames"].as<int>(), steps, 2);  // one per control step
    EXPECT_EQ(s["dropped"].as<int>(), 0);
    EXPECT_EQ(s["truth_refused"].as<int>(), 0);
    EXPECT_EQ(s["neighbours"].size(), 2u);
    EXPECT_EQ(s["lost"].size(), 0u);
    EXPECT_GE(s["received"].as<int>(), 2 * s["frames"].as<int>() - 10);
    // The loop is under test here more than the estimator (whose targets
    // replay_cli_test checks). Seen in 8 runs (640x480, one ray per pixel):
    // 0.06-0.22 cm and 0.13-0.34 deg. Robot 2, which sees no tag while it
    // pushes, was 0.8-1.4 cm and 0.8-1.1 deg while the collar ranges behind
    // the object came out 1-3 cm long (CollarDetector, hidden from below).
    EXPECT_LT(s["object_position_err_cm"]["median"].as<double>(), 0.6);
    EXPECT_LT(s["object_orientation_err_deg"]["median"].as<double>(), 0.8);
    EXPECT_GT(s["modes"]["GoToGoal"].as<int>(), steps / 2);
  }

  // Robot 1's trace: a line per frame, its modes those of the summary, its
  // object estimate where the truth it carries puts the object, and its
  // teammates' statuses heard over DDS: while they enclose (the start) it
  // names them, and it never claims closure while it does.
  {
    const YAML::Node s = LastJsonLine(root_ / "node1.out");
    std::ifstream in(trace);
    std::map<std::string, int> modes;
    int lines = 0, compared = 0, told = 0;
    for (std::string line; std::getline(in, line); ++lines) {
      const YAML::Node x = YAML::Load(line);
      ++modes[x["mode"].as<std::string>()];
      if (x["enclosing"]) {
        ++told;
        if (x["closure"]) {
          EXPECT_FALSE(x["closure"].as<bool>()) << line;
        }
      }
      ASSERT_TRUE(x["truth_self"] && x["truth_object"]) << line;
      if (!x["object"] || !x["object_fresh"].as<bool>()) continue;
      const auto pose = [](const YAML::Node& n) {
        return Pose2(n[0].as<double>(), n[1].as<double>(), n[2].as<double>());
      };
      const Pose2 truth = pose(x["truth_self"]).Inverse() * pose(x["truth_object"]);
      EXPECT_LT((pose(x["object"]).t - truth.t).norm(), 0.05) << line;
      ++compared;
    }
    EXPECT_EQ(lines, s["frames"].as<int>());
    EXPECT_GT(compared, lines / 2);
    EXPECT_GT(told, 0);
    for (const auto& m : s["modes"]) {
      EXPECT_EQ(modes[m.first.as<std::string>()], m.second.as<int>()) << m.first;
    }
  }

  // The recording: every robot's camera at every step, replayed offline with
  // the same verdicts (no false "caged").
  // It renders every robot's camera at every step: on a loaded machine it
  // may still be writing its backlog when the world ends.
  ASSERT_EQ(recorder.WaitUntil(Clock::now() + std::chrono::seconds(90)), 0);
  ASSERT_EQ(Run({"dataset", "check", recording.string()}), 0) << err_.str();
  ASSERT_EQ(Run({"replay", recording.string(), "--json"}), 0) << err_.str();
  const YAML::Node r = YAML::Load(out_.str().substr(out_.str().rfind("{\"summary\"")));
  EXPECT_NEAR(r["summary"]["frames"].as<int>(), 3 * steps, 6);
  EXPECT_EQ(r["summary"]["false_caged"].as<int>(), 0);
  EXPECT_GE(r["summary"]["closure_agreement"].as<double>(), 0.95);
  EXPECT_LT(r["summary"]["object_position_err_cm"]["median"].as<double>(), 2.0);
  for (const char* topic : {"observations.csv", "team_estimate.csv", "status.csv", "cmd_vel.csv"}) {
    EXPECT_GT(fs::file_size(recording / topic), 1000u) << topic;
  }
}

TEST_F(WorldTest, LostAndLateObservationsSlowTheTeamButClosureHolds) {
  StartWorld(92);
  for (int id = 1; id <= 3; ++id) {
    Node(id, "node" + std::to_string(id), {"--fault-drop", "0.2", "--fault-delay", "100"});
  }
  const YAML::Node w = WorldResult(std::chrono::seconds(150));
  ExpectCarriedToTheGoal(w);
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    const int frames = s["frames"].as<int>();
    // About a fifth never sent (binomial: 5 sigma either side at ~130 frames).
    EXPECT_NEAR(s["injected_drops"].as<double>(), 0.2 * frames, 5 * std::sqrt(0.16 * frames));
    EXPECT_EQ(s["published"].as<int>() + s["injected_drops"].as<int>(), frames);
    EXPECT_EQ(s["dropped"].as<int>(), 0);
    EXPECT_EQ(s["neighbours"].size(), 2u);
  }
}

TEST_F(WorldTest, AKilledNodeStopsItsNeighboursAndARestartedOneRejoins) {
  // In real time: lockstep, the two stopped robots would run the world to its
  // end before the restarted node has joined.
  StartWorld(93, {"--real-time"});
  Node(1, "node1");
  Node(2, "node2");
  ChildProcess& third = Node(3, "node3");
  // Past closure (about 1.2 s simulated) and carrying: wait for GoToGoal.
  std::this_thread::sleep_for(std::chrono::seconds(8));
  third.Signal(SIGKILL);
  EXPECT_EQ(third.WaitUntil(Clock::now() + std::chrono::seconds(5)), 128 + SIGKILL);
  std::this_thread::sleep_for(std::chrono::seconds(4));  // the lease (1 s), then stopped
  Node(3, "node3b");
  const YAML::Node w = WorldResult(std::chrono::seconds(180));
  ExpectCarriedToTheGoal(w);
  for (int id = 1; id <= 2; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    ASSERT_EQ(s["lost"].size(), 1u);
    EXPECT_EQ(s["lost"][0].as<int>(), 3);
    ASSERT_TRUE(s["modes"]["Stopped"]) << "never stopped for the lost robot";
    EXPECT_GE(s["modes"]["Stopped"].as<int>(), 3);
    EXPECT_GT(s["modes"]["GoToGoal"].as<int>(), 20);
  }
  const YAML::Node again = LastJsonLine(root_ / "node3b.out");
  ASSERT_TRUE(again["robot"]);
  EXPECT_GT(again["frames"].as<int>(), 20);
  EXPECT_EQ(again["neighbours"].size(), 2u);
  std::ifstream err(root_ / "world.err");
  const std::string text((std::istreambuf_iterator<char>(err)), {});
  EXPECT_THAT(text, HasSubstr("robot 3: "));  // the steps it stood still
}

// The non-essential robot case: six robots cage the octagon so closely that
// any five still do; robot 4 (behind the object, so its body stays out of
// the way) is killed once the team carries the object, and the five left,
// whose ring check still finds closure, carry it to the goal without it.
TEST_F(WorldTest, TheTeamCarriesOnWithoutASpareRobot) {
  StartWorld(96, {"--progress"}, kData / "world_octagon6.yaml");
  for (int id = 1; id <= 6; ++id) Node(id, "node" + std::to_string(id));
  ASSERT_TRUE(WorldReached(2, std::chrono::seconds(120))) << "the world did not reach 2 s";
  nodes_[3]->Signal(SIGKILL);
  const YAML::Node w = WorldResult(std::chrono::seconds(240));
  ExpectCarriedToTheGoal(w);
  for (int id : {1, 2, 3, 5, 6}) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    // A neighbour starved past its 1 s lease on a loaded machine is lost
    // too (and taken back): the killed robot must be among them.
    EXPECT_THAT(s["lost"].as<std::vector<int>>(), Contains(4));
    // Carrying on, not stopped: at most the step the team changed.
    EXPECT_GT(s["modes"]["GoToGoal"].as<int>(), s["frames"].as<int>() * 3 / 4);
    EXPECT_LE(s["modes"]["Stopped"] ? s["modes"]["Stopped"].as<int>() : 0, 3);
  }
}

// A lost robot in the object's path: robot 1 of the same team stands in
// front of the octagon on its way to the goal (+x). The five left still
// cage the object, and stop there rather than push it into the standing
// body (before, they did: 313 steps of claimed but broken closure, and the
// object escaped at 6.1 s simulated).
TEST_F(WorldTest, TheTeamStopsBeforeALostRobotInItsPath) {
  StartWorld(97, {"--progress", "--duration", "8"}, kData / "world_octagon6.yaml");
  for (int id = 1; id <= 6; ++id) Node(id, "node" + std::to_string(id));
  ASSERT_TRUE(WorldReached(2, std::chrono::seconds(120))) << "the world did not reach 2 s";
  nodes_[0]->Signal(SIGKILL);
  const YAML::Node w = WorldResult(std::chrono::seconds(240));
  ASSERT_TRUE(w["success"]) << "no world summary";
  EXPECT_FALSE(w["success"].as<bool>());  // held, short of the goal
  EXPECT_FALSE(w["escaped"].as<bool>());
  EXPECT_EQ(w["closure_lost_steps"].as<int>(), 0);
  for (int id = 2; id <= 6; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    EXPECT_THAT(s["lost"].as<std::vector<int>>(), Contains(1));
    // Held from soon after the loss to the end (6 s simulated, 60 frames).
    EXPECT_GT(s["blocked"].as<int>(), 40);
    std::cout << "robot " << id << ": held in " << s["blocked"] << " of " << s["frames"]
              << " frames\n";
  }
  std::cout << "world: closure lost " << w["closure_lost_steps"] << " steps, min margin "
            << w["min_margin"] << " m, escaped " << w["escaped"] << "\n";
}

// DDS Security end to end: the world with its own credentials and the nodes
// with theirs (`corral keys`) run the loop as without security; the world's
// truth is the one topic no robot may publish (security_test).
TEST_F(WorldTest, ASecureWorldAndTeamCloseTheLoop) {
  const fs::path keys = root_ / "keys";
  ASSERT_EQ(Run({"keys", kScenario.string(), "--out", keys.string()}), 0) << err_.str();
  StartWorld(95, {"--security", keys.string(), "--duration", "3"});
  for (int id = 1; id <= 3; ++id) {
    Node(id, "node" + std::to_string(id), {"--security", keys.string()});
  }
  const YAML::Node w = WorldResult(std::chrono::seconds(120));
  ASSERT_TRUE(w["time"]) << "no world summary";
  EXPECT_NEAR(w["time"].as<double>(), 3.0, 0.15);
  EXPECT_EQ(w["closure_lost_steps"].as<int>(), 0);
  EXPECT_FALSE(w["escaped"].as<bool>());
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    EXPECT_GE(s["frames"].as<int>(), 28);  // one per 0.1 s step
    EXPECT_EQ(s["neighbours"].size(), 2u);
    EXPECT_EQ(s["dropped"].as<int>(), 0);
    // Every neighbour's frame but the last one or two in flight at the end:
    // the nodes start the world's clock only once they have met.
    EXPECT_GE(s["received"].as<int>(), 2 * s["frames"].as<int>() - 4);
    std::cout << "robot " << id << ": received " << s["received"] << " of "
              << 2 * s["frames"].as<int>() << " neighbour frames\n";
  }
}

TEST_F(WorldTest, AWorldWithoutNodesSaysWhichRobotsNeverAnswered) {
  StartWorld(94, {"--join-timeout", "1"});
  EXPECT_EQ(world_->WaitUntil(Clock::now() + std::chrono::seconds(20)), kExitFailure);
  std::ifstream err(root_ / "world.err");
  const std::string text((std::istreambuf_iterator<char>(err)), {});
  EXPECT_THAT(text, HasSubstr("robot(s) 1, 2, 3 did not answer within 1 s"));
}

// Stopped by SIGINT while it waits for its robots, the world's summary says
// it was interrupted (and stderr says when).
TEST_F(WorldTest, AnInterruptedWorldSaysSo) {
  StartWorld(95, {"--join-timeout", "60"});
  std::this_thread::sleep_for(std::chrono::seconds(2));
  world_->Signal(SIGINT);
  EXPECT_EQ(world_->WaitUntil(Clock::now() + std::chrono::seconds(20)), kExitOk);
  const YAML::Node w = LastJsonLine(root_ / "world.out");
  ASSERT_TRUE(w["interrupted"]) << "no \"interrupted\" in the summary";
  EXPECT_TRUE(w["interrupted"].as<bool>());
  EXPECT_FALSE(w["success"].as<bool>());
  std::ifstream err(root_ / "world.err");
  const std::string text((std::istreambuf_iterator<char>(err)), {});
  EXPECT_THAT(text, HasSubstr("interrupted by a signal at 0 s simulated"));
}

TEST_F(WorldTest, BadArgumentsAreRefusedWithTheReason) {
  EXPECT_EQ(Run({"world", (root_ / "none.yaml").string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("none.yaml"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "sim"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("needs --team"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "sim:64x", "--team", kScenario.string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("WIDTHxHEIGHT"));
  EXPECT_EQ(Run({"node", "--id", "7", "--camera", "sim", "--team", kScenario.string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--id 7"));
}

}  // namespace
}  // namespace corral
