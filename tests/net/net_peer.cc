// The other process of multiprocess_test, security_test and node_test: joins
// a loopback domain as robot R (with --security DIR, with DDS Security on and
// robot R's credentials from DIR) and either echoes every valid observation it
// receives as its own (mode echo), publishes random frames at 50 Hz (mode
// publish), does both (mode probe: publishes, and at the end prints on stdout
// how many valid samples it heard from each robot, "heard ID:N ..."), or
// publishes at 50 Hz samples a receiver must refuse, in turn a NaN bearing, an
// observer outside the team (robot 99) and a stamp an hour ahead (mode
// malformed), until --count echoes or --timeout-ms, whichever comes first;
// or only tries to make a writer of the world's truth (mode truth: exit 0 when
// it may). --identity NAME takes NAME's credentials instead of robot R's.
// Exit 0 on success, 1 on error (message on stderr), 2 on bad arguments.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/topics.h"
#include "net/frames.h"

namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

struct Args {
  uint32_t domain = 0;
  std::string tag;
  int robot = 2;
  std::string mode = "echo";
  std::string security;  // a credentials folder; empty = DDS Security off
  std::string identity;  // in it; empty = robot<R>
  int count = 0;         // 0 = until the timeout
  int timeout_ms = 10000;
};

bool Parse(int argc, char** argv, Args* args) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    const char* value = argv[i + 1];
    if (key == "--domain")
      args->domain = static_cast<uint32_t>(std::atoi(value));
    else if (key == "--tag")
      args->tag = value;
    else if (key == "--robot")
      args->robot = std::atoi(value);
    else if (key == "--mode")
      args->mode = value;
    else if (key == "--count")
      args->count = std::atoi(value);
    else if (key == "--timeout-ms")
      args->timeout_ms = std::atoi(value);
    else if (key == "--security")
      args->security = value;
    else if (key == "--identity")
      args->identity = value;
    else
      return false;
  }
  return args->domain > 0 && args->robot > 0 && args->timeout_ms > 0 &&
         (args->mode == "echo" || args->mode == "publish" || args->mode == "probe" ||
          args->mode == "malformed" || args->mode == "truth");
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "net_peer: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace corral;
  using namespace corral::net;
  Args args;
  if (!Parse(argc, argv, &args)) {
    std::fprintf(stderr,
                 "usage: net_peer --domain D --tag T [--robot R] "
                 "[--mode echo|publish|probe|malformed|truth] [--count N] [--timeout-ms MS] "
                 "[--security DIR] [--identity NAME]\n");
    return 2;
  }
  std::string error;
  std::optional<Credentials> credentials;
  if (!args.security.empty()) {
    credentials = Credentials::Find(
        args.security, args.identity.empty() ? RobotIdentity(args.robot) : args.identity, &error);
    if (!credentials) return Fail(error);
  }
  std::optional<Domain> domain;
  auto participant =
      JoinDomain(args.domain, args.tag, &domain, &error, credentials ? &*credentials : nullptr);
  if (!participant) return Fail(error);
  if (args.mode == "truth") {
    auto truth = Topic<corral_WorldTruth>::Create(*participant, &error);
    if (!truth || !Writer<corral_WorldTruth>::Create(*participant, *truth, &error)) {
      return Fail(error);
    }
    return 0;
  }
  auto topic = Topic<corral_Observations>::Create(*participant, &error);
  if (!topic) return Fail(error);
  auto writer = Writer<corral_Observations>::Create(*participant, *topic, &error);
  if (!writer) return Fail(error);
  auto reader = Reader<corral_Observations>::Create(*participant, *topic, &error);
  if (!reader) return Fail(error);
  auto waitset = WaitSet::Create(*participant, &error);
  if (!waitset || !waitset->Attach(reader->condition(), 1, &error)) return Fail(error);

  ObservationFilter::Options options;
  options.team = {1, args.robot};
  ObservationFilter filter(options);
  ObservationsMessage message;
  const auto deadline = Clock::now() + milliseconds(args.timeout_ms);
  int echoed = 0;
  uint32_t seq = 0;
  std::map<uint32_t, int> heard;
  while (Clock::now() < deadline && (args.count == 0 || echoed < args.count)) {
    if (args.mode == "publish" || args.mode == "probe") {
      const FrameDetections frame =
          corral::net::testing::RandomFrame(seq, args.robot, {args.robot});
      if (!message.Assign(frame, seq++, &error) || !writer->Write(message.sample(), &error))
        return Fail(error);
      std::this_thread::sleep_for(milliseconds(20));
      if (args.mode == "probe") {
        reader->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (info.valid_data && s.robot_id != static_cast<uint32_t>(args.robot))
            ++heard[s.robot_id];
        });
      }
      continue;
    }
    if (args.mode == "malformed") {
      const FrameDetections frame =
          corral::net::testing::RandomFrame(seq, args.robot, {args.robot});
      if (!message.Assign(frame, seq, &error)) return Fail(error);
      corral_Observations s = message.sample();
      std::vector<corral_Detection> detections(s.detections._buffer,
                                               s.detections._buffer + s.detections._length);
      std::vector<corral_Bearing> bearings(
          detections[0].bearings._buffer,
          detections[0].bearings._buffer + detections[0].bearings._length);
      switch (seq++ % 3) {
        case 0:  // the frame's first tag, its first corner's bearing NaN
          bearings[0].x = std::nan("");
          detections[0].bearings._buffer = bearings.data();
          s.detections._buffer = detections.data();
          break;
        case 1:
          s.robot_id = s.header.robot_id = 99;
          break;
        default:
          s.header.stamp_ns += 3'600'000'000'000;
          break;
      }
      if (!writer->Write(s, &error)) return Fail(error);
      std::this_thread::sleep_for(milliseconds(20));
      continue;
    }
    waitset->Wait(milliseconds(100));
    bool failed = false;
    reader->Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
      if (!info.valid_data || s.robot_id == static_cast<uint32_t>(args.robot)) return;
      // The frames' stamps are not on this clock: accept any stamp here.
      auto frame = filter.Accept(s, std::chrono::nanoseconds(s.header.stamp_ns));
      if (!frame) return;
      frame->observer = args.robot;
      if (!message.Assign(*frame, s.header.seq, &error) || !writer->Write(message.sample(), &error))
        failed = true;
      ++echoed;
    });
    if (failed) return Fail(error);
  }
  if (args.mode == "probe") {
    std::printf("heard");
    for (const auto& [robot, n] : heard) std::printf(" %u:%d", robot, n);
    std::printf("\n");
  }
  if (filter.dropped().Total() > 0)
    return Fail(filter.dropped().BriefReport() + ": " + filter.last_error());
  if (args.count > 0 && echoed < args.count)
    return Fail("echoed " + std::to_string(echoed) + " of " + std::to_string(args.count) +
                " frames before the timeout");
  return 0;
}
