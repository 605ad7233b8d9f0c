// `corral node` as users run it: three processes, one per robot of the
// shipped sample, on Cyclone DDS bound to loopback with a domain id and tag
// of this test's own, sharing observations, watched by `corral monitor`; a
// node stopped by SIGTERM; malformed samples from another process; the team
// with DDS Security, hidden from a monitor without credentials; and bad
// arguments. Every child is killed if the test fails or overruns.
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "child_process.h"
#include "command_test.h"
#include "corral/net/loopback.h"
#include "file_edit.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;
using testing::ChildProcess;
using testing::LastJsonLine;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

using NodeTest = testing::CommandTest;

// The sample's three robots as `corral node` processes on (domain, tag),
// starting together `ahead` from now at double speed (the sample's 10 s in
// 5), each with `extra` arguments; output in DIR/node<ID>.out.
std::vector<std::unique_ptr<ChildProcess>> StartSampleTeam(const fs::path& dir,
                                                           const std::string& domain,
                                                           const std::string& tag,
                                                           std::chrono::milliseconds ahead,
                                                           const std::vector<std::string>& extra,
                                                           const std::string& speed = "2") {
  const auto start = std::chrono::system_clock::now().time_since_epoch() + ahead;
  const std::string start_ns =
      std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(start).count());
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (int id = 1; id <= 3; ++id) {
    std::vector<std::string> args = {"--id",       std::to_string(id),
                                     "--camera",   "dataset:" + kSample.string(),
                                     "--domain",   domain,
                                     "--loopback", tag,
                                     "--start-ns", start_ns,
                                     "--speed",    speed,
                                     "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    nodes.push_back(
        std::make_unique<ChildProcess>(args, dir / ("node" + std::to_string(id) + ".out")));
    EXPECT_TRUE(nodes.back()->started());
  }
  return nodes;
}

TEST_F(NodeTest, ThreeRobotsShareObservationsOverDds) {
  const std::string domain = std::to_string(net::TestDomainId(81));
  const std::string tag = net::TestTag(81);
  // A monitor that outlives the nodes (2.5 s + 5 s), so it also sees them go.
  ChildProcess monitor({"--domain", domain, "--loopback", tag, "--duration", "10", "--json"},
                       root_ / "monitor.out", "monitor");
  ASSERT_TRUE(monitor.started());
  // A common start 2.5 s ahead, so that every node has discovered the others.
  const auto nodes = StartSampleTeam(root_, domain, tag, std::chrono::milliseconds(2500), {});
  const auto deadline = Clock::now() + std::chrono::seconds(45);
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    ASSERT_EQ(nodes[id - 1]->WaitUntil(deadline), 0);
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    EXPECT_EQ(s["frames"].as<int>(), 100);
    EXPECT_EQ(s["published"].as<int>(), 100);
    // Both neighbours' frames (100 each), less what went by before discovery
    // and what a node's keep-last-4 history overwrote while a loaded machine
    // kept it from reading (178 of 200 seen under the full suite).
    EXPECT_GE(s["received"].as<int>(), 150);
    EXPECT_EQ(s["dropped"].as<int>(), 0);
    EXPECT_EQ(s["neighbours"].size(), 2u);
    EXPECT_GE(s["object_frames"].as<int>(), 90);
    EXPECT_LT(s["object_position_err_cm"]["median"].as<double>(), 2.0);
    EXPECT_LT(s["object_orientation_err_deg"]["median"].as<double>(), 1.0);
    EXPECT_GT(s["caged_frames"].as<int>(), 50);
    // Carrying while the goal is known (seen, shared, from the team file, or
    // carried through the robot's own motion since), holding closure while
    // it is not.
    auto count = [](const YAML::Node& n) { return n ? n.as<int>() : 0; };
    EXPECT_GT(count(s["goal"]["sighted"]), 0);
    const int known = count(s["goal"]["sighted"]) + count(s["goal"]["shared"]) +
                      count(s["goal"]["team_file"]) + count(s["goal"]["carried"]);
    EXPECT_LE(count(s["modes"]["GoToGoal"]), known);
    EXPECT_GT(count(s["modes"]["GoToGoal"]) + count(s["modes"]["MaintainClosure"]), 50);
    EXPECT_EQ(known + count(s["goal"]["none"]), 100);
    EXPECT_FALSE(s["stopped"].as<bool>());
  }
  ASSERT_EQ(monitor.WaitUntil(deadline), 0);
  std::ifstream in(root_ / "monitor.out");
  std::string line;
  int robots = 0;
  while (std::getline(in, line)) {
    const YAML::Node m = YAML::Load(line);
    SCOPED_TRACE(line);
    ++robots;
    EXPECT_GE(m["observations"].as<int>(), 90);
    EXPECT_GE(m["statuses"].as<int>(), 90);
    EXPECT_GE(m["estimates"].as<int>(), 90);
    // The object's tags are in view to the end: the orientation is fresh.
    EXPECT_LT(m["orientation_age_s"].as<double>(), 0.5);
    // The sample ends carrying the object; a node whose neighbour ended
    // first has stopped for it.
    EXPECT_THAT(m["mode"].as<std::string>(),
                ::testing::AnyOf("GoToGoal", "MaintainClosure", "Stopped"));
    EXPECT_TRUE(m["lost"].as<bool>());  // the nodes ended before the monitor
  }
  EXPECT_EQ(robots, 3);
}

TEST_F(NodeTest, SigtermStopsCleanlyWithASummary) {
  const fs::path out = root_ / "node.out";
  ChildProcess node(
      {"--id", "2", "--camera", "dataset:" + kSample.string(), "--domain",
       std::to_string(net::TestDomainId(82)), "--loopback", net::TestTag(82), "--json"},
      out);
  ASSERT_TRUE(node.started());
  // Mid-run: the 10 s recording plays in real time; its start (DDS, the
  // detectors) took about 2.2 s under the full suite on a loaded machine.
  std::this_thread::sleep_for(std::chrono::milliseconds(4000));
  node.Signal(SIGTERM);
  ASSERT_EQ(node.WaitUntil(Clock::now() + std::chrono::seconds(10)), 0);
  const YAML::Node s = LastJsonLine(out);
  ASSERT_TRUE(s["stopped"]);
  EXPECT_TRUE(s["stopped"].as<bool>());
  EXPECT_GT(s["frames"].as<int>(), 0);
  EXPECT_LT(s["frames"].as<int>(), 100);
}

TEST_F(NodeTest, MalformedSamplesFromAnotherProcessAreCountedAndNeverUsed) {
  const std::string domain = std::to_string(net::TestDomainId(84));
  const std::string tag = net::TestTag(84);
  // Robot 2's name on samples a receiver must refuse, 50 a second.
  ChildProcess peer(testing::Program{CORRAL_NET_PEER},
                    {"--domain", domain, "--tag", tag, "--robot", "2", "--mode", "malformed",
                     "--timeout-ms", "9000"},
                    root_ / "peer.out");
  ASSERT_TRUE(peer.started());
  ChildProcess node({"--id", "1", "--camera", "dataset:" + kSample.string(), "--domain", domain,
                     "--loopback", tag, "--speed", "2", "--json"},
                    root_ / "node.out");
  ASSERT_TRUE(node.started());
  ASSERT_EQ(node.WaitUntil(Clock::now() + std::chrono::seconds(40)), 0);
  const YAML::Node s = LastJsonLine(root_ / "node.out");
  ASSERT_TRUE(s["robot"]);
  EXPECT_EQ(s["received"].as<int>(), 0);
  // Of ~250 samples in 5 s less discovery, each kind in turn.
  for (const char* reason : {"non_finite", "unknown_robot", "future_stamp"}) {
    ASSERT_TRUE(s["dropped_by"][reason]) << reason;
    EXPECT_GE(s["dropped_by"][reason].as<int>(), 20) << reason;
  }
  EXPECT_EQ(s["dropped"].as<int>(), s["dropped_by"]["non_finite"].as<int>() +
                                        s["dropped_by"]["unknown_robot"].as<int>() +
                                        s["dropped_by"]["future_stamp"].as<int>());
  // Its own camera alone, untouched by them.
  EXPECT_GE(s["object_frames"].as<int>(), 90);
  EXPECT_LT(s["object_position_err_cm"]["median"].as<double>(), 2.0);
  EXPECT_LT(s["object_orientation_err_deg"]["median"].as<double>(), 1.0);
}

// Alone on its domain, robot 1's camera still shows both neighbours (the
// sample's), but nobody runs them: it hears no one, says so, and never
// claims closure on them nor carries the object.
TEST_F(NodeTest, ALoneNodeNeverClaimsClosureOnNeighboursItHasNotHeard) {
  const fs::path out = root_ / "node.out";
  ChildProcess node({"--id", "1", "--camera", "dataset:" + kSample.string(), "--domain",
                     std::to_string(net::TestDomainId(85)), "--loopback", net::TestTag(85),
                     "--speed", "4", "--json"},
                    out);
  ASSERT_TRUE(node.started());
  ASSERT_EQ(node.WaitUntil(Clock::now() + std::chrono::seconds(40)), 0);
  const YAML::Node s = LastJsonLine(out);
  ASSERT_TRUE(s["robot"]);
  EXPECT_EQ(s["frames"].as<int>(), 100);
  EXPECT_EQ(s["received"].as<int>(), 0);
  EXPECT_EQ(s["neighbours"].size(), 0u);  // heard: frames received, not robots estimated
  EXPECT_GE(s["object_frames"].as<int>(), 90);
  EXPECT_EQ(s["caged_frames"].as<int>(), 0);
  EXPECT_FALSE(s["modes"]["GoToGoal"]);
  EXPECT_FALSE(s["modes"]["MaintainClosure"]);
  ASSERT_TRUE(s["stopped_for_unheard"]);
  EXPECT_GT(s["stopped_for_unheard"].as<int>(), 0);
  ASSERT_TRUE(s["unheard"]);
  ASSERT_EQ(s["unheard"].size(), 2u);
  EXPECT_EQ(s["unheard"][0].as<int>(), 2);
  EXPECT_EQ(s["unheard"][1].as<int>(), 3);
  // The same in words.
  ASSERT_EQ(
      Run({"node", "--id", "1", "--camera", "dataset:" + kSample.string(), "--domain",
           std::to_string(net::TestDomainId(85)), "--loopback", net::TestTag(85), "--speed", "4"}),
      kExitOk)
      << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("0 received"));
  EXPECT_THAT(out_.str(), HasSubstr("heard 0 neighbour(s)"));
  EXPECT_THAT(out_.str(), HasSubstr("closure in 0,"));
  EXPECT_THAT(out_.str(), HasSubstr("never heard from robot 2 robot 3"));
}

// --warm-seed: the previous estimate seeds the steps every detection agrees
// with; without it, every step searches.
TEST_F(NodeTest, AWarmSeedSkipsTheSeedSearchWhereTheDetectionsAgree) {
  std::map<bool, YAML::Node> summary;
  for (const bool warm : {false, true}) {
    const fs::path out = root_ / (warm ? "warm.out" : "cold.out");
    std::vector<std::string> args = {"--id",       "1",
                                     "--camera",   "dataset:" + kSample.string(),
                                     "--domain",   std::to_string(net::TestDomainId(86)),
                                     "--loopback", net::TestTag(86),
                                     "--speed",    "4",
                                     "--json"};
    if (warm) args.push_back("--warm-seed");
    ChildProcess node(args, out);
    ASSERT_TRUE(node.started());
    ASSERT_EQ(node.WaitUntil(Clock::now() + std::chrono::seconds(40)), 0);
    summary[warm] = LastJsonLine(out);
    ASSERT_TRUE(summary[warm]["seed_searches"]) << warm;
  }
  const int frames = summary[false]["frames"].as<int>();
  EXPECT_EQ(frames, 100);
  EXPECT_EQ(summary[false]["seed_searches"].as<int>(), frames);
  const int warm = summary[true]["seed_searches"].as<int>();
  EXPECT_GE(warm, 1);
  EXPECT_LT(warm, frames / 2);
  // The same estimates either way, to the summary's object error.
  EXPECT_NEAR(summary[true]["object_position_err_cm"]["median"].as<double>(),
              summary[false]["object_position_err_cm"]["median"].as<double>(), 0.05);
}

// Lines of `corral monitor --json`, one per robot it saw.
std::vector<YAML::Node> MonitorLines(const fs::path& out) {
  std::ifstream in(out);
  std::vector<YAML::Node> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(YAML::Load(line));
  }
  return lines;
}

TEST_F(NodeTest, SecureTeamIsHiddenFromAMonitorWithoutCredentials) {
  const fs::path keys = root_ / "keys";
  ASSERT_EQ(Run({"keys", (kSample / "team.yaml").string(), "--out", keys.string()}), kExitOk)
      << err_.str();
  const std::string domain = std::to_string(net::TestDomainId(83));
  const std::string tag = net::TestTag(83);
  ChildProcess secure({"--domain", domain, "--loopback", tag, "--security", keys.string(),
                       "--duration", "10", "--json"},
                      root_ / "secure.out", "monitor");
  ChildProcess plain({"--domain", domain, "--loopback", tag, "--duration", "10", "--json"},
                     root_ / "plain.out", "monitor");
  ASSERT_TRUE(secure.started() && plain.started());
  // 4 s ahead: the handshakes (3 nodes, 2 monitors) come on top of discovery.
  const auto nodes = StartSampleTeam(root_, domain, tag, std::chrono::milliseconds(4000),
                                     {"--security", keys.string()});
  const auto deadline = Clock::now() + std::chrono::seconds(45);
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    ASSERT_EQ(nodes[id - 1]->WaitUntil(deadline), 0);
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["robot"]);
    // Both neighbours heard, most of their frames: the wiring, not the
    // throughput, is under test (ThreeRobotsShareObservationsOverDds).
    EXPECT_GE(s["received"].as<int>(), 100);
    EXPECT_EQ(s["neighbours"].size(), 2u);
  }
  ASSERT_EQ(secure.WaitUntil(deadline), 0);
  ASSERT_EQ(plain.WaitUntil(deadline), 0);
  const std::vector<YAML::Node> seen = MonitorLines(root_ / "secure.out");
  EXPECT_EQ(seen.size(), 3u);
  for (const YAML::Node& m : seen) {
    EXPECT_GE(m["observations"].as<int>(), 50);
    EXPECT_GE(m["statuses"].as<int>(), 50);
  }
  EXPECT_TRUE(MonitorLines(root_ / "plain.out").empty()) << "a monitor without credentials saw";
}

// Recording a live run: `corral record --camera network` hears the frames
// the nodes send while it listens (their recordings stand in for live
// cameras) and writes them as they came: the same pixels, the same sensors,
// a dataset that replays (unscored: a live run has no ground truth), and
// with --mcap the same as MCAP.
TEST_F(NodeTest, ALiveRunIsRecordedFromTheFramesTheNodesSend) {
  const std::string domain = std::to_string(net::TestDomainId(84));
  const std::string tag = net::TestTag(84);
  const fs::path recording = root_ / "recording";
  const fs::path mcap = root_ / "recording.mcap";
  ChildProcess recorder(
      {recording.string(), "--team", (kSample / "team.yaml").string(), "--camera", "network",
       "--domain", domain, "--loopback", tag, "--world-timeout", "10", "--mcap", mcap.string()},
      root_ / "record.out", "record", root_ / "record.err");
  ASSERT_TRUE(recorder.started());
  // At the recording's own rate (every node encodes its frames as well), 5 s
  // ahead: five participants discover each other on a loaded machine. The
  // recorder waits 10 s for a frame (from its start, then after each frame).
  const auto nodes = StartSampleTeam(root_, domain, tag, std::chrono::milliseconds(5000), {}, "1");
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  int sent = 0;
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    ASSERT_EQ(nodes[id - 1]->WaitUntil(deadline), 0);
    const YAML::Node s = LastJsonLine(root_ / ("node" + std::to_string(id) + ".out"));
    ASSERT_TRUE(s["images_sent"]) << "no frame sent to the recorder";
    EXPECT_EQ(s["images_sent"].as<int>() + s["images_skipped"].as<int>(), 100);
    EXPECT_GE(s["images_sent"].as<int>(), 80);  // a node skips frames rather than fall behind
    sent += s["images_sent"].as<int>();
    EXPECT_GE(s["received"].as<int>(), 150);  // sending frames does not starve the loop
  }
  ASSERT_EQ(recorder.WaitUntil(deadline), 0);
  ASSERT_EQ(Run({"dataset", "check", recording.string()}), 0) << err_.str();
  int recorded = 0;
  for (int id = 1; id <= 3; ++id) {
    SCOPED_TRACE("robot " + std::to_string(id));
    const fs::path cam = "robot" + std::to_string(id) + "/mav0/cam0";
    std::ifstream a(kSample / cam / "sensor.yaml"), b(recording / cam / "sensor.yaml");
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
              std::string(std::istreambuf_iterator<char>(b), {}));
    for (const auto& entry : fs::directory_iterator(recording / cam / "data")) {
      ++recorded;
      if (recorded % 10) continue;  // every tenth frame decoded and compared
      const cv::Mat got = cv::imread(entry.path().string(), cv::IMREAD_UNCHANGED);
      const cv::Mat want =
          cv::imread((kSample / cam / "data" / entry.path().filename()).string(), cv::IMREAD_COLOR);
      ASSERT_FALSE(want.empty()) << entry.path() << " is not a frame of the sample";
      ASSERT_EQ(got.size(), want.size());
      EXPECT_EQ(cv::norm(got, want, cv::NORM_INF), 0.0) << entry.path();
    }
  }
  EXPECT_EQ(recorded, sent);  // reliable: everything sent was written
  for (const char* topic : {"observations.csv", "team_estimate.csv", "status.csv", "cmd_vel.csv"}) {
    EXPECT_GT(fs::file_size(recording / topic), 1000u) << topic;
  }
  ASSERT_EQ(Run({"replay", recording.string(), "--json"}), 0) << err_.str();
  const YAML::Node r = YAML::Load(out_.str().substr(out_.str().rfind("{\"summary\"")));
  EXPECT_EQ(r["summary"]["frames"].as<int>(), recorded);
  EXPECT_GT(r["summary"]["caged_frames"].as<int>(), 150);
  EXPECT_TRUE(r["summary"]["closure_agreement"].IsNull());
  // --mcap: the same recording as MCAP, which imports back to every frame.
  ASSERT_EQ(Run({"dataset", "import", mcap.string(), "--out", (root_ / "back").string()}), 0)
      << err_.str();
  ASSERT_EQ(Run({"dataset", "check", (root_ / "back").string()}), 0) << err_.str();
  int imported = 0;
  for (int id = 1; id <= 3; ++id) {
    const fs::path data = root_ / "back" / ("robot" + std::to_string(id)) / "mav0/cam0/data";
    for (const auto& entry : fs::directory_iterator(data)) imported += entry.is_regular_file();
  }
  EXPECT_EQ(imported, recorded);
}

TEST_F(NodeTest, BadArgumentsAreRefusedWithTheReason) {
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "usb0"}), kExitRefused);
  EXPECT_THAT(err_.str(),
              HasSubstr("not dataset:DIR, sim, sim:WIDTHxHEIGHT, v4l2:DEVICE or ros2:TOPIC"));
  // A live camera needs its team and calibration, and a device that opens.
  const std::string team = (kSample / "team.yaml").string();
  const std::string sensor = (kSample / "robot1/mav0/cam0/sensor.yaml").string();
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "v4l2:/dev/video0"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("needs --team"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "v4l2:/dev/video0", "--team", team}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("needs --sensor"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "v4l2:" + (root_ / "video9").string(), "--team",
                 team, "--sensor", sensor}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("video9: cannot be opened as a V4L2 camera"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "v4l2:/dev/video0", "--team", team, "--sensor",
                 (root_ / "none.yaml").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("none.yaml"));
  // A sensor.yaml whose T_BS is not a rigid transform: refused with the
  // reason before the camera is opened, never a failed precondition.
  {
    std::string yaml = testing::ReadText(sensor);
    const std::string rigid = "data: [1, -0, -0, 0,";
    ASSERT_NE(yaml.find(rigid), std::string::npos);
    yaml.replace(yaml.find(rigid), rigid.size(), "data: [2, -0, -0, 0,");
    std::ofstream(root_ / "scaled.yaml") << yaml;
  }
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "v4l2:" + (root_ / "video9").string(), "--team",
                 team, "--sensor", (root_ / "scaled.yaml").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("scaled.yaml:7: T_BS.data: the rotation is not orthonormal"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "dataset:" + kSample.string(), "--trace",
                 (root_ / "no" / "such" / "trace.jsonl").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("trace.jsonl: cannot be written"));
  EXPECT_EQ(Run({"node", "--id", "9", "--camera", "dataset:" + kSample.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--id 9"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "dataset:" + (root_ / "none").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("none"));
}

}  // namespace
}  // namespace corral
