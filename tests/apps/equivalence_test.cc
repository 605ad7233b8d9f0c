// The offline replay runs what the live node runs: the shipped sample
// through the replay (the library `corral replay` calls) and through one
// `corral node --camera dataset:` per robot on loopback DDS, paced together
// from a shared start and using a neighbour's detections one frame after
// their stamp in both, gives the same detections, the same estimates to
// numerical noise and the same decisions, frame by frame. The test listens
// on the nodes' own topics (observations, estimates, statuses) and reads
// each node's trace for the teammates' statuses it had when it decided.
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "child_process.h"
#include "command_test.h"
#include "corral/net/estimate.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/pipeline/replay.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using testing::ChildProcess;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

// What one node said about one of its frames.
struct Heard {
  std::optional<FrameDetections> detections;
  std::optional<net::EstimateView> estimate;
  std::optional<net::StatusView> status;
};

using EquivalenceTest = testing::CommandTest;

// The differences between a replayed and a live estimate, for a failure.
std::string DescribeDifference(const TeamEstimate& replayed, const net::EstimateView& live) {
  std::ostringstream s;
  s << ": object " << replayed.object.has_value() << "/" << live.object.has_value();
  if (replayed.object && live.object) {
    s << " off by " << (replayed.object->position - live.object->pose.t).norm() << " m, "
      << std::abs(replayed.object->theta - live.object->pose.theta) << " rad";
  }
  s << "; neighbours " << replayed.neighbours.size() << "/" << live.neighbours.size();
  for (size_t i = 0; i < std::min(replayed.neighbours.size(), live.neighbours.size()); ++i) {
    s << " " << replayed.neighbours[i].estimate.robot.id << "/" << live.neighbours[i].robot
      << " off by "
      << (replayed.neighbours[i].estimate.robot.pose.t - live.neighbours[i].estimate.pose.t).norm();
  }
  return s.str();
}

// (robot, stamp) -> the teammates in Enclose by the statuses a node had at
// that step, from its `--trace` file.
using Enclosing = std::map<std::pair<int, int64_t>, std::vector<int>>;
void ReadTrace(int robot, const fs::path& file, Enclosing* enclosing) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    const YAML::Node j = YAML::Load(line);
    std::vector<int>& ids = (*enclosing)[{robot, std::llround(j["t"].as<double>() * 1e9)}];
    if (j["enclosing"]) ids = j["enclosing"].as<std::vector<int>>();
  }
}

TEST_F(EquivalenceTest, ReplayAndOneNodePerRobotAgreeFrameByFrame) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  std::vector<TeamDocument> teams = LoadTeams(kSample / "team.yaml");
  ASSERT_TRUE(!teams.empty() && teams[0].team);
  const std::vector<int> ids = dataset->Robots();

  // The replay, as the nodes below are configured: tags searched in the
  // frame on one thread, neighbours' detections one frame (0.1 s) late, dT's
  // period the camera's.
  ReplayOptions options;
  options.share_delay = 0.1;
  options.eyes.tag_search_lag = 0;
  options.eyes.tags.view_threads = 1;
  options.controller.control_period = 1.0 / dataset->Sensor(ids[0]).rate_hz;
  options.keep_steps = true;
  options.frames.prefetch = 0;
  std::string error;
  const std::optional<ReplayReport> replay = Replay(*dataset, *teams[0].team, options, {}, &error);
  ASSERT_TRUE(replay) << error;

  // The nodes, paced at a quarter speed (a frame's work has 0.4 s to reach
  // the neighbours before their next frame) from a start 8 s ahead: every
  // node discovers every other before the first frame, whose detections
  // would otherwise be lost and leave the estimators' motion priors apart.
  const std::string domain = std::to_string(net::TestDomainId(89));
  const std::string tag = net::TestTag(89);
  std::optional<net::Domain> dds;
  std::optional<net::Participant> participant =
      net::JoinDomain(static_cast<uint32_t>(std::stoul(domain)), tag, &dds, &error);
  ASSERT_TRUE(participant) << error;
  auto deep = [](net::QosOptions o) {
    o.history_depth = 64;  // the test takes every few ms; nothing is replaced before
    return o;
  };
  auto obs_topic = net::Topic<corral_Observations>::Create(*participant, &error);
  ASSERT_TRUE(obs_topic) << error;
  auto obs = net::Reader<corral_Observations>::Create(*participant, *obs_topic, &error,
                                                      deep(net::ObservationsQosOptions()));
  auto est_topic = net::Topic<corral_TeamEstimate>::Create(*participant, &error);
  ASSERT_TRUE(est_topic) << error;
  auto est = net::Reader<corral_TeamEstimate>::Create(*participant, *est_topic, &error,
                                                      deep(net::EstimateQosOptions()));
  auto status_topic = net::Topic<corral_RobotStatus>::Create(*participant, &error);
  ASSERT_TRUE(status_topic) << error;
  auto status = net::Reader<corral_RobotStatus>::Create(*participant, *status_topic, &error,
                                                        deep(net::StatusQosOptions()));
  ASSERT_TRUE(obs && est && status) << error;

  const auto start = std::chrono::system_clock::now().time_since_epoch() + std::chrono::seconds(8);
  const std::string start_ns =
      std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(start).count());
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (int id : ids) {
    nodes.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{"--id",
                                 std::to_string(id),
                                 "--camera",
                                 "dataset:" + kSample.string(),
                                 "--domain",
                                 domain,
                                 "--loopback",
                                 tag,
                                 "--start-ns",
                                 start_ns,
                                 "--speed",
                                 "0.25",
                                 "--share-delay",
                                 "0.1",
                                 "--tag-search-lag",
                                 "0",
                                 "--tag-threads",
                                 "1",
                                 "--json",
                                 "--trace",
                                 (root_ / ("trace" + std::to_string(id))).string()},
        root_ / ("node" + std::to_string(id) + ".out")));
    ASSERT_TRUE(nodes.back()->started());
  }
  std::map<std::pair<int, int64_t>, Heard> heard;  // (robot, stamp)
  net::ObservationFilter::Options filter_options;
  filter_options.team = ids;
  filter_options.future_tolerance = std::chrono::hours(1);
  net::ObservationFilter filter(filter_options);
  // The sample's 10 s at a quarter speed, and the start: 70 s at most.
  const auto deadline = Clock::now() + std::chrono::seconds(70);
  size_t running = nodes.size();
  while (running > 0 && Clock::now() < deadline) {
    obs->Take(
        [&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          if (std::optional<FrameDetections> f = filter.Accept(s, Nanoseconds(0))) {
            heard[{f->observer, f->stamp.count()}].detections = std::move(f);
          }
        },
        64);
    est->Take(
        [&](const corral_TeamEstimate& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::string why;
          if (auto v = net::ReadEstimate(s, ids, &why))
            heard[{v->robot, v->stamp.count()}].estimate = v;
        },
        64);
    status->Take(
        [&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::string why;
          if (auto v = net::ReadStatus(s, ids, &why))
            heard[{v->robot, v->stamp.count()}].status = v;
        },
        64);
    running = 0;
    for (auto& n : nodes) running += n->WaitUntil(Clock::now()) < 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  for (size_t k = 0; k < nodes.size(); ++k) {
    EXPECT_EQ(nodes[k]->WaitUntil(Clock::now() + std::chrono::seconds(5)), 0)
        << "node " << ids[k] << " did not end on time";
    // Every neighbour frame arrived (a lost one would part the estimates
    // for a reason outside the robots), but for a neighbour's last, which
    // may come after this node has ended.
    const YAML::Node summary =
        testing::LastJsonLine(root_ / ("node" + std::to_string(ids[k]) + ".out"));
    ASSERT_TRUE(summary["received"]) << "node " << ids[k];
    size_t others = 0;
    for (int id : ids) others += id == ids[k] ? 0 : dataset->Frames(id).size() - 1;
    EXPECT_GE(summary["received"].as<size_t>(), others) << "node " << ids[k];
  }
  Enclosing live_enclosing;
  for (int id : ids) ReadTrace(id, root_ / ("trace" + std::to_string(id)), &live_enclosing);

  // Frame by frame: every replayed step the test heard the node publish.
  int compared = 0, detections_equal = 0, estimates_equal = 0, decisions_equal = 0;
  int statuses_late = 0;
  for (const ReplayStep& step : replay->steps) {
    const auto h = heard.find({step.robot, step.stamp.count()});
    if (h == heard.end() || !h->second.detections || !h->second.estimate || !h->second.status) {
      continue;
    }
    ++compared;
    const std::string where =
        "robot " + std::to_string(step.robot) + " at " + std::to_string(step.stamp.count());
    // Detections: the same kinds, targets and pixels.
    const std::vector<Detection>& a = step.detections.detections;
    const std::vector<Detection>& b = h->second.detections->detections;
    bool same = a.size() == b.size();
    for (size_t i = 0; same && i < a.size(); ++i) {
      same = a[i].kind == b[i].kind && a[i].target == b[i].target &&
             a[i].pixels.size() == b[i].pixels.size();
      for (size_t j = 0; same && j < a[i].pixels.size(); ++j) {
        same = (a[i].pixels[j] - b[i].pixels[j]).norm() < 1e-6;
      }
    }
    detections_equal += same;
    EXPECT_TRUE(same) << where << ": " << a.size() << " detections replayed, " << b.size()
                      << " live";
    // Estimates: the object and every neighbour, to numerical noise.
    const net::EstimateView& live = *h->second.estimate;
    bool close = step.estimate.object.has_value() == live.object.has_value() &&
                 step.estimate.neighbours.size() == live.neighbours.size();
    if (close && live.object) {
      close = (step.estimate.object->position - live.object->pose.t).norm() < 1e-6 &&
              std::abs(step.estimate.object->theta - live.object->pose.theta) < 1e-6;
    }
    for (size_t i = 0; close && i < live.neighbours.size(); ++i) {
      const NeighbourEstimate& n = step.estimate.neighbours[i];
      close = n.estimate.robot.id == live.neighbours[i].robot &&
              (n.estimate.robot.pose.t - live.neighbours[i].estimate.pose.t).norm() < 1e-6;
    }
    estimates_equal += close;
    EXPECT_TRUE(close) << where << DescribeDifference(step.estimate, live);
    // Decisions: the mode, and the closure claim on the same teammates'
    // statuses. A status is published after its step, so under load a
    // teammate's newest may reach a node after the node's next step, which
    // then decides on the one before; the replay always has the newest.
    // Such a step must still make no claim while its statuses say Enclose.
    const net::StatusView& s = *h->second.status;
    const std::string mode = step.control ? ToString(step.control->mode) : "Stopped";
    const bool claim = step.control && step.control->closure_achieved;
    const auto e = live_enclosing.find({step.robot, step.stamp.count()});
    const bool same_statuses = e != live_enclosing.end() && e->second == step.enclosing;
    statuses_late += !same_statuses;
    bool decided = mode == s.mode;
    if (same_statuses) {
      decided = decided && claim == s.closure_satisfied;
    } else if (e != live_enclosing.end() && !e->second.empty()) {
      decided = decided && !s.closure_satisfied;
    }
    // At the recording's last instant a neighbour whose node has already
    // ended is lost to this one, which then stops (the lost-neighbour
    // policy): the only live decision the replay cannot have.
    if (step.stamp == replay->steps.back().stamp && std::string(s.mode) == "Stopped") {
      decided = true;
    }
    decisions_equal += decided;
    EXPECT_TRUE(decided) << where << ": replay " << mode << (claim ? " (closure)" : "") << ", live "
                         << s.mode << (s.closure_satisfied ? " (closure)" : "")
                         << (same_statuses ? "" : " on a teammate's earlier status");
  }
  // Best-effort topics on loopback: nearly every frame of the three robots heard.
  EXPECT_GE(compared, static_cast<int>(0.9 * replay->steps.size()));
  EXPECT_EQ(detections_equal, compared);
  EXPECT_EQ(estimates_equal, compared);
  EXPECT_EQ(decisions_equal, compared);
  EXPECT_LE(statuses_late, compared / 10);
  std::cerr << "compared " << compared << " of " << replay->steps.size() << " replayed steps, "
            << statuses_late << " decided on a teammate's earlier status\n";
}

}  // namespace
}  // namespace corral
