// Observation round-trip latency over Cyclone DDS on loopback: a ping side
// converts a FrameDetections (our serialization: ObservationsMessage::Assign),
// writes it, and waits for the pong side to write it back, then checks and
// converts it back (ObservationFilter::Accept). BM_ObservationRoundTrip sends
// one camera frame of 40 bearings (10 tags), BM_MinimalRoundTrip an empty frame
// through the same path: their ratio is the cost of our payload (conversion,
// validation and its CDR serialization) over DDS's own per-message cost. Each
// BM_ObservationConvert times the conversion and checks alone. Each round trip
// runs with both sides in one process (Cyclone delivers locally) and in two
// processes (the pong side is this binary re-executed with --pong, as
// Cyclone's ddsperf ping/pong runs), so the two-process figures compare with
// `ddsperf ping` / `ddsperf pong` on the same machine.
// The parts (BM_Part*, a 40-bearing and an empty frame each): our Assign and
// Accept, and Cyclone's own write (CDR serialisation) and write plus take
// (deserialisation into the loaned sample) in one process, so that the round
// trip's payload cost splits into ours and DDS's.
// Throughput (BM_ObservationThroughputTwoProcess, BM_MinimalThroughputTwoProcess):
// bursts of kBurst frames to the other process, which answers only the last
// of each, so the rate is one-way frames delivered per second (items/s),
// comparable with `ddsperf pub` / `ddsperf sub` at the same payload size.
// The two-process round trips' peer (BM_DdsperfRoundTrip) is ddsperf itself,
// ping and pong, at the CDR size of the same frames.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/topics.h"
#include "ratio_reporter.h"

namespace corral::net {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr const char* kPing = "corral/bench_ping";
constexpr const char* kPong = "corral/bench_pong";

constexpr int kBurst = 64;  // frames per throughput burst

// Reliable like ddsperf's ping/pong (a lost ping would stall the loop); on an
// unloaded loopback best-effort costs the same per message. The history holds
// a whole burst, so none is overwritten before it is read.
QosOptions BenchQos() {
  QosOptions qos = ObservationsQosOptions();
  qos.reliable = true;
  qos.history_depth = kBurst;
  qos.deadline = milliseconds(0);
  qos.lifespan = milliseconds(0);
  return qos;
}

// `tags` AprilTags of 4 corners each: 4 * tags bearings with covariance.
FrameDetections BenchFrame(int tags) {
  FrameDetections frame;
  frame.observer = 1;
  frame.stamp = std::chrono::seconds(1);
  for (int t = 0; t < tags; ++t) {
    Detection d;
    d.kind = Detection::Kind::kTag;
    d.target = t;
    d.family = "tag36h11";
    for (int k = 0; k < 4; ++k) {
      const double a = 0.1 * (4 * t + k);
      const Eigen::Vector3d b = Eigen::Vector3d(std::cos(a), std::sin(a), -0.5).normalized();
      d.bearings.push_back(b);
      d.bearing_covariances.push_back(1e-5 * (Eigen::Matrix3d::Identity() - b * b.transpose()));
      d.pixels.emplace_back(500 + 10 * k, 300 + 10 * t);
    }
    d.quality = 80;
    frame.detections.push_back(d);
  }
  return frame;
}

// A frame's CDR size to within alignment padding [bytes]: per bearing 3 + 9
// doubles and its pixel 2, per detection some 64 bytes, per frame 24.
size_t PayloadBytes(const FrameDetections& frame) {
  size_t bytes = 24;
  for (const Detection& d : frame.detections) bytes += d.bearings.size() * (12 + 2) * 8 + 64;
  return bytes;
}

// One side of the ping-pong: writes on `out`, reads `in`.
struct Side {
  Participant participant;
  Topic<corral_Observations> out_topic, in_topic;
  Writer<corral_Observations> writer;
  Reader<corral_Observations> reader;
  WaitSet waitset;
};

std::optional<Side> MakeSide(uint32_t domain_id, const char* out, const char* in,
                             std::string* error) {
  auto p = Participant::Create(domain_id, error);
  if (!p) return std::nullopt;
  auto out_topic = Topic<corral_Observations>::Create(*p, error, out);
  auto in_topic = Topic<corral_Observations>::Create(*p, error, in);
  if (!out_topic || !in_topic) return std::nullopt;
  auto writer = Writer<corral_Observations>::Create(*p, *out_topic, error, BenchQos());
  auto reader = Reader<corral_Observations>::Create(*p, *in_topic, error, BenchQos());
  if (!writer || !reader) return std::nullopt;
  auto waitset = WaitSet::Create(*p, error);
  if (!waitset || !waitset->Attach(reader->condition(), 1, error)) return std::nullopt;
  return Side{std::move(*p),      std::move(*out_topic), std::move(*in_topic),
              std::move(*writer), std::move(*reader),    std::move(*waitset)};
}

bool WaitMatched(const Side& side, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (side.writer.MatchedReaders() < 1 || side.reader.MatchedWriters() < 1) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(milliseconds(5));
  }
  return true;
}

// Writes back every sample it takes whose seq + 1 is a multiple of `every`
// (1: all), unchanged, until `stop` or `until`.
void Pong(const Side& side, const std::atomic<bool>& stop, Clock::time_point until,
          uint32_t every) {
  while (!stop && Clock::now() < until) {
    side.waitset.Wait(milliseconds(50));
    side.reader.Take(
        [&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (info.valid_data && (s.header.seq + 1) % every == 0) side.writer.Write(s);
        },
        kBurst);
  }
}

// The ping loop: one round trip per iteration, with its own deadline.
void PingPong(benchmark::State& state, const Side& ping, const FrameDetections& frame) {
  ObservationFilter::Options options;
  options.team = {1};
  ObservationFilter filter(options);
  ObservationsMessage message;
  std::string error;
  std::vector<double> rtt_us;
  uint32_t seq = 0;
  for (auto _ : state) {
    const auto start = Clock::now();
    if (!message.Assign(frame, seq, &error) || !ping.writer.Write(message.sample(), &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
    bool back = false;
    const auto deadline = start + milliseconds(1000);
    while (!back && Clock::now() < deadline) {
      ping.waitset.Wait(milliseconds(100));
      ping.reader.Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
        if (!info.valid_data || s.header.seq != seq) return;
        auto got = filter.Accept(s, frame.stamp);
        benchmark::DoNotOptimize(got);
        back = got.has_value();
      });
    }
    if (!back) {
      state.SkipWithError("no pong within 1 s");
      break;
    }
    rtt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - start).count());
    ++seq;
  }
  if (rtt_us.empty()) return;
  std::sort(rtt_us.begin(), rtt_us.end());
  state.counters["p50_us"] = rtt_us[rtt_us.size() / 2];
  state.counters["p90_us"] = rtt_us[rtt_us.size() * 9 / 10];
  size_t bearings = 0;
  for (const Detection& d : frame.detections) bearings += d.bearings.size();
  state.counters["bearings"] = static_cast<double>(bearings);
}

void InProcess(benchmark::State& state, int tags) {
  std::string error;
  LoopbackOptions loopback;
  loopback.tag = TestTag(201);
  const uint32_t id = TestDomainId(201);
  auto domain = Domain::Create(id, LoopbackConfig(loopback), &error);
  std::optional<Side> ping, pong;
  if (domain) ping = MakeSide(id, kPing, kPong, &error);
  if (ping) pong = MakeSide(id, kPong, kPing, &error);
  if (!pong || !WaitMatched(*ping, milliseconds(5000)) || !WaitMatched(*pong, milliseconds(5000))) {
    state.SkipWithError(("setup: " + error).c_str());
    return;
  }
  std::atomic<bool> stop{false};
  std::thread pong_thread(Pong, std::cref(*pong), std::cref(stop),
                          Clock::now() + std::chrono::minutes(5), 1u);
  PingPong(state, *ping, BenchFrame(tags));
  stop = true;
  pong_thread.join();
}

// The pong side in a child process: this binary re-executed with --pong.
class PongProcess {
 public:
  PongProcess(uint32_t domain_id, const std::string& tag, uint32_t every) {
    const std::string id = std::to_string(domain_id), n = std::to_string(every);
    pid_ = fork();
    if (pid_ == 0) {
      execl("/proc/self/exe", "net_bench", "--pong", id.c_str(), tag.c_str(), n.c_str(), nullptr);
      _exit(127);
    }
  }
  ~PongProcess() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
  }
  PongProcess(const PongProcess&) = delete;
  PongProcess& operator=(const PongProcess&) = delete;

 private:
  pid_t pid_ = -1;
};

// The ping side here, the pong side in another process answering one frame in
// `every`; nothing when the other process was not discovered.
std::optional<Side> TwoProcessSetup(benchmark::State& state, uint32_t every,
                                    std::optional<Domain>* domain,
                                    std::optional<PongProcess>* pong) {
  std::string error;
  LoopbackOptions loopback;
  loopback.tag = TestTag(202 + static_cast<int>(every));
  const uint32_t id = TestDomainId(202 + static_cast<int>(every));
  *domain = Domain::Create(id, LoopbackConfig(loopback), &error);
  std::optional<Side> ping;
  if (*domain) ping = MakeSide(id, kPing, kPong, &error);
  if (!ping) {
    state.SkipWithError(("setup: " + error).c_str());
    return std::nullopt;
  }
  pong->emplace(id, loopback.tag, every);
  if (!WaitMatched(*ping, milliseconds(10000))) {
    state.SkipWithError("the pong process was not discovered within 10 s");
    return std::nullopt;
  }
  return ping;
}

void TwoProcess(benchmark::State& state, int tags) {
  std::optional<Domain> domain;
  std::optional<PongProcess> pong;
  const std::optional<Side> ping = TwoProcessSetup(state, 1, &domain, &pong);
  if (ping) PingPong(state, *ping, BenchFrame(tags));
}

// One burst of kBurst frames per iteration, back-to-back (convert and write
// each, as a node does), then the answer to its last one.
void Throughput(benchmark::State& state, int tags) {
  std::optional<Domain> domain;
  std::optional<PongProcess> pong;
  const std::optional<Side> ping = TwoProcessSetup(state, kBurst, &domain, &pong);
  if (!ping) return;
  const FrameDetections frame = BenchFrame(tags);
  ObservationsMessage message;
  std::string error;
  uint32_t seq = 0;
  for (auto _ : state) {
    for (int k = 0; k < kBurst; ++k, ++seq) {
      if (!message.Assign(frame, seq, &error) || !ping->writer.Write(message.sample(), &error)) {
        state.SkipWithError(error.c_str());
        return;
      }
    }
    bool back = false;
    const auto deadline = Clock::now() + milliseconds(2000);
    while (!back && Clock::now() < deadline) {
      ping->waitset.Wait(milliseconds(100));
      ping->reader.Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
        back = back || (info.valid_data && s.header.seq == seq - 1);
      });
    }
    if (!back) {
      state.SkipWithError("a burst's last frame was not answered within 2 s");
      return;
    }
  }
  state.SetItemsProcessed(state.iterations() * kBurst);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * kBurst * PayloadBytes(frame)));
}

// The conversion and checks alone, both ways, without DDS: the share of our
// code in BM_ObservationRoundTrip.
void BM_ObservationConvert(benchmark::State& state) {
  const FrameDetections frame = BenchFrame(10);
  ObservationFilter::Options options;
  options.team = {1};
  ObservationFilter filter(options);
  ObservationsMessage message;
  std::string error;
  for (auto _ : state) {
    if (!message.Assign(frame, 0, &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
    auto back = filter.Accept(message.sample(), frame.stamp);
    benchmark::DoNotOptimize(back);
  }
}
BENCHMARK(BM_ObservationConvert)->Unit(benchmark::kMicrosecond);

// The round trip's parts, one at a time, for a frame of state.range(0) tags
// (10: BM_ObservationRoundTrip's 40 bearings, 0: the minimal frame): a round
// trip runs each twice, once per side, but for our Assign and Accept, once.
// BM_PartAssign: our conversion and checks into the C sample.
void BM_PartAssign(benchmark::State& state) {
  const FrameDetections frame = BenchFrame(static_cast<int>(state.range(0)));
  ObservationsMessage message;
  std::string error;
  for (auto _ : state) {
    if (!message.Assign(frame, 0, &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
    benchmark::DoNotOptimize(message.sample());
  }
}
BENCHMARK(BM_PartAssign)->ArgName("tags")->Arg(0)->Arg(10)->Unit(benchmark::kMicrosecond);

// BM_PartAccept: the receiver's checks and conversion back, with the
// FrameDetections' allocation.
void BM_PartAccept(benchmark::State& state) {
  const FrameDetections frame = BenchFrame(static_cast<int>(state.range(0)));
  ObservationFilter::Options options;
  options.team = {1};
  ObservationFilter filter(options);
  ObservationsMessage message;
  std::string error;
  if (!message.Assign(frame, 0, &error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  for (auto _ : state) {
    auto back = filter.Accept(message.sample(), frame.stamp);
    benchmark::DoNotOptimize(back);
  }
}
BENCHMARK(BM_PartAccept)->ArgName("tags")->Arg(0)->Arg(10)->Unit(benchmark::kMicrosecond);

// Cyclone's own per-message work in one process, no network: BM_PartWrite
// writes to a topic no reader matches (the CDR serialisation and the
// writer's bookkeeping); BM_PartWriteTake writes to a reader of the same
// participant and takes the sample (serialisation, local delivery, the
// take's deserialisation into a loaned sample with its sequences, and the
// loan's return).
struct LocalSide {
  std::optional<Domain> domain;
  std::optional<Participant> participant;
  std::optional<Topic<corral_Observations>> topic;
  std::optional<Writer<corral_Observations>> writer;
  std::optional<Reader<corral_Observations>> reader;
};

bool MakeLocal(bool with_reader, LocalSide* side, std::string* error) {
  LoopbackOptions loopback;
  loopback.tag = TestTag(240 + with_reader);
  const uint32_t id = TestDomainId(240 + with_reader);
  side->domain = Domain::Create(id, LoopbackConfig(loopback), error);
  if (side->domain) side->participant = Participant::Create(id, error);
  if (side->participant) {
    side->topic = Topic<corral_Observations>::Create(*side->participant, error, kPing);
  }
  if (side->topic) {
    side->writer =
        Writer<corral_Observations>::Create(*side->participant, *side->topic, error, BenchQos());
  }
  if (side->writer && with_reader) {
    side->reader =
        Reader<corral_Observations>::Create(*side->participant, *side->topic, error, BenchQos());
    if (!side->reader) return false;
    const auto deadline = Clock::now() + milliseconds(5000);
    while (side->writer->MatchedReaders() < 1) {
      if (Clock::now() > deadline) {
        *error = "the local reader was not matched within 5 s";
        return false;
      }
      std::this_thread::sleep_for(milliseconds(5));
    }
  }
  return side->writer.has_value();
}

// Writes one frame of state.range(0) tags per iteration; with a reader,
// receive(side) then takes it and returns whether a sample came (it is
// retried up to 1000 times).
template <typename Receive>
void LocalWrites(benchmark::State& state, bool with_reader, Receive receive) {
  const FrameDetections frame = BenchFrame(static_cast<int>(state.range(0)));
  LocalSide side;
  ObservationsMessage message;
  std::string error;
  if (!MakeLocal(with_reader, &side, &error) || !message.Assign(frame, 0, &error)) {
    state.SkipWithError(("setup: " + error).c_str());
    return;
  }
  for (auto _ : state) {
    if (!side.writer->Write(message.sample(), &error)) {
      state.SkipWithError(error.c_str());
      break;
    }
    if (!with_reader) continue;
    bool got = false;
    for (int tries = 0; !got && tries < 1000; ++tries) got = receive(side);
    if (!got) {
      state.SkipWithError("the local reader received nothing");
      break;
    }
  }
}

void BM_PartWrite(benchmark::State& state) {
  LocalWrites(state, false, [](LocalSide&) { return true; });
}

void BM_PartWriteTake(benchmark::State& state) {
  LocalWrites(state, true, [](LocalSide& side) {
    return side.reader->Take([](const corral_Observations& s, const dds_sample_info_t&) {
      benchmark::DoNotOptimize(s.detections._length);
    }) > 0;
  });
}

// BM_PartWriteTake's peer, the take as a loan (Cyclone allocates the
// sample's sequences in each take and frees them with the loan).
void BM_PartWriteTakeLoaned(benchmark::State& state) {
  LocalWrites(state, true, [](LocalSide& side) {
    void* samples[1] = {nullptr};
    dds_sample_info_t info;
    const dds_return_t got = dds_take(side.reader->get(), samples, &info, 1, 1);
    if (got <= 0) return false;
    benchmark::DoNotOptimize(
        static_cast<const corral_Observations*>(samples[0])->detections._length);
    dds_return_loan(side.reader->get(), samples, got);
    return true;
  });
}
BENCHMARK(BM_PartWriteTakeLoaned)->ArgName("tags")->Arg(0)->Arg(10)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PartWrite)->ArgName("tags")->Arg(0)->Arg(10)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PartWriteTake)->ArgName("tags")->Arg(0)->Arg(10)->Unit(benchmark::kMicrosecond);

// Runs `args` (argv[0] the program) with CYCLONEDDS_URI set to `config`,
// its standard output into *out when given; its exit status, -1 when it
// could not be started or was killed.
int RunWithConfig(const std::vector<std::string>& args, const std::string& config,
                  std::string* out) {
  std::vector<std::string> env_text{"CYCLONEDDS_URI=" + config};
  for (char** e = environ; *e; ++e) {
    if (std::strncmp(*e, "CYCLONEDDS_URI=", 15) != 0) env_text.emplace_back(*e);
  }
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  for (const std::string& e : env_text) envp.push_back(const_cast<char*>(e.c_str()));
  argv.push_back(nullptr);
  envp.push_back(nullptr);
  int pipe_fds[2] = {-1, -1};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (out && pipe(pipe_fds) == 0) {
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  } else {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (pipe_fds[1] >= 0) close(pipe_fds[1]);
  if (spawned != 0) {
    if (pipe_fds[0] >= 0) close(pipe_fds[0]);
    return -1;
  }
  if (out) {
    char buffer[4096];
    ssize_t n;
    while ((n = read(pipe_fds[0], buffer, sizeof buffer)) > 0) out->append(buffer, n);
    close(pipe_fds[0]);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

constexpr int kDdsperfSeconds = 4;  // each run; its first second (discovery) is not counted

// The peer of the two-process round trips: Cyclone's ddsperf (Debian
// cyclonedds-tools) as ping and as pong, two processes on the same loopback
// configuration, reliable, its KS topic at `payload` bytes, each ping sent
// when the pong is back (its waitset mode, as PingPong waits). ddsperf prints
// half the round trip (its one-way latency: (now - sent) / 2, from the
// sample's source timestamp), so an iteration's time, one run, is twice its
// mean over the seconds after the first, weighted by their counts, and
// p50_us twice its median. Only the real-time ratio compares: ddsperf's CPU
// is its processes', not this thread's.
void DdsperfRoundTrip(benchmark::State& state, size_t payload) {
#ifndef CORRAL_DDSPERF
  state.SkipWithError("ddsperf not found when configured (Debian cyclonedds-tools)");
  return;
#else
  LoopbackOptions loopback;
  loopback.tag = TestTag(210);
  const std::string config = LoopbackConfig(loopback);
  const std::string domain = std::to_string(TestDomainId(210));
  const std::string seconds = std::to_string(kDdsperfSeconds);
  double count = 0;
  std::vector<double> p50_us;
  for (auto _ : state) {
    std::string ping_out;
    int pong_status = 0;
    std::thread pong([&] {
      pong_status = RunWithConfig({CORRAL_DDSPERF, "-D", std::to_string(kDdsperfSeconds + 1), "-i",
                                   domain, "pong", "waitset"},
                                  config, nullptr);
    });
    const int ping_status = RunWithConfig({CORRAL_DDSPERF, "-D", seconds, "-i", domain, "ping",
                                           "size", std::to_string(payload), "waitset"},
                                          config, &ping_out);
    pong.join();
    if (ping_status != 0 || pong_status != 0) {
      state.SkipWithError("ddsperf ping or pong failed");
      return;
    }
    // "[pid] T  host:pid size S mean Xus min Yus 50% Zus 90% ... cnt N"
    double run_sum = 0, run_count = 0;
    std::istringstream lines(ping_out);
    for (std::string line; std::getline(lines, line);) {
      double t = 0, mean = 0, median = 0, cnt = 0;
      const char* m = std::strstr(line.c_str(), " mean ");
      const char* p = std::strstr(line.c_str(), " 50% ");
      const char* c = std::strstr(line.c_str(), " cnt ");
      const char* after_pid = std::strchr(line.c_str(), ']');
      if (!m || !p || !c || !after_pid || std::sscanf(after_pid + 1, "%lf", &t) != 1 ||
          std::sscanf(m, " mean %lfus", &mean) != 1 ||
          std::sscanf(p, " 50%% %lfus", &median) != 1 || std::sscanf(c, " cnt %lf", &cnt) != 1 ||
          t < 1.5 || cnt <= 0) {
        continue;
      }
      run_sum += 2 * mean * cnt;
      run_count += cnt;
      p50_us.push_back(2 * median);
    }
    if (run_count == 0) {
      state.SkipWithError("ddsperf ping reported no round trips after its first second");
      return;
    }
    state.SetIterationTime(run_sum / run_count * 1e-6);
    count += run_count;
  }
  std::sort(p50_us.begin(), p50_us.end());
  state.counters["bytes"] = static_cast<double>(payload);
  state.counters["roundtrips"] = count;
  if (!p50_us.empty()) state.counters["p50_us"] = p50_us[p50_us.size() / 2];
#endif
}

void BM_ObservationRoundTrip(benchmark::State& state) { InProcess(state, 10); }
void BM_MinimalRoundTrip(benchmark::State& state) { InProcess(state, 0); }
void BM_ObservationRoundTripTwoProcess(benchmark::State& state) { TwoProcess(state, 10); }
void BM_MinimalRoundTripTwoProcess(benchmark::State& state) { TwoProcess(state, 0); }
void BM_ObservationThroughputTwoProcess(benchmark::State& state) { Throughput(state, 10); }
void BM_MinimalThroughputTwoProcess(benchmark::State& state) { Throughput(state, 0); }
BENCHMARK(BM_ObservationRoundTrip)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MinimalRoundTrip)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ObservationRoundTripTwoProcess)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MinimalRoundTripTwoProcess)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ObservationThroughputTwoProcess)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MinimalThroughputTwoProcess)->UseRealTime()->Unit(benchmark::kMicrosecond);
// At the 40-bearing frame's CDR size and at ddsperf's minimal one (12 bytes).
void BM_DdsperfRoundTrip(benchmark::State& state) {
  DdsperfRoundTrip(state, static_cast<size_t>(state.range(0)));
}
BENCHMARK(BM_DdsperfRoundTrip)
    ->ArgName("bytes")
    ->Arg(static_cast<int64_t>(PayloadBytes(BenchFrame(10))))
    ->Arg(12)
    ->UseManualTime()
    ->Iterations(2)
    ->Unit(benchmark::kMicrosecond);

// --pong DOMAIN TAG EVERY: echo one frame in EVERY until SIGTERM, the
// parent's death, or 10 minutes.
int RunPong(uint32_t domain_id, const std::string& tag, uint32_t every) {
  std::string error;
  LoopbackOptions loopback;
  loopback.tag = tag;
  auto domain = Domain::Create(domain_id, LoopbackConfig(loopback), &error);
  std::optional<Side> pong;
  if (domain) pong = MakeSide(domain_id, kPong, kPing, &error);
  if (!pong) {
    std::fprintf(stderr, "net_bench --pong: %s\n", error.c_str());
    return 1;
  }
  static std::atomic<bool> stop{false};
  signal(SIGTERM, [](int) { stop = true; });
  const pid_t parent = getppid();
  std::thread watchdog([parent] {
    while (!stop && getppid() == parent) std::this_thread::sleep_for(milliseconds(100));
    stop = true;
  });
  Pong(*pong, stop, Clock::now() + std::chrono::minutes(10), every);
  stop = true;
  watchdog.join();
  return 0;
}

}  // namespace
}  // namespace corral::net

int main(int argc, char** argv) {
  if (argc == 5 && std::string(argv[1]) == "--pong") {
    return corral::net::RunPong(static_cast<uint32_t>(std::atoi(argv[2])), argv[3],
                                static_cast<uint32_t>(std::max(1, std::atoi(argv[4]))));
  }
  // The 40-bearing frame over the empty one, the two-process round trips
  // over ddsperf's at the same payload, and the take into the reader's own
  // samples over the loan.
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>& measured) {
    std::vector<std::pair<std::string, std::string>> pairs;
    for (const std::string& name : measured) {
      if (name.rfind("BM_Observation", 0) == 0 && name.find("Convert") == std::string::npos) {
        pairs.emplace_back(name, "BM_Minimal" + name.substr(std::string("BM_Observation").size()));
      }
      if (name.rfind("BM_DdsperfRoundTrip/", 0) == 0) {
        const bool minimal = name == "BM_DdsperfRoundTrip/bytes:12";
        pairs.emplace_back(
            minimal ? "BM_MinimalRoundTripTwoProcess" : "BM_ObservationRoundTripTwoProcess", name);
      }
      if (name.rfind("BM_PartWriteTake/", 0) == 0) {
        pairs.emplace_back(name, "BM_PartWriteTakeLoaned/" + name.substr(name.find('/') + 1));
      }
    }
    return pairs;
  });
}
