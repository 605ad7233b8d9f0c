// `corral record`: a team's run, heard on the DDS network, into a dataset.
// Simulated (--camera sim): images never travel on the network, so every
// robot's camera is rendered here from the world's truth through the source
// its node sees through (MakeSimSource: the same camera, options and noise
// seed, so the same pixels). Live
// (--camera network): the nodes send their frames on corral/camera while this
// recorder listens, written as they came. The topics go to CSV.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <utility>
#include <variant>

#include "corral/apps/commands.h"
#include "corral/base/blocking_queue.h"
#include "corral/datasets/mcap.h"
#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
#include "corral/net/robot_endpoints.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/net/world_truth.h"
#include "corral/pipeline/frame_source.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "corral/viz/output_path.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Steady = std::chrono::steady_clock;

std::string Format(const char* format, double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}
std::string Num(double v) { return Format("%.9g", v); }

// Writes the recorded instants (ground truth, and every camera rendered from
// it when simulated) and the frames received on a thread of its own, so that
// the loop taking samples never falls behind (commands live 200 ms).
class FrameWriter {
 public:
  // Each simulated camera becomes the FrameSource its node sees through
  // (MakeSimSource), fed the instants recorded.
  FrameWriter(DatasetWriter& writer, std::map<int, SimCamera> cameras, bool progress,
              std::ostream& err)
      : writer_(writer), progress_(progress), err_(err) {
    for (auto& [id, camera] : cameras) {
      RobotCamera& c = cameras_[id];  // a map's element stays where it is
      // The instant is always waiting when the writer asks: no timeout.
      c.source = MakeSimSource(
          std::move(camera), [&next = c.next] { return std::exchange(next, std::nullopt); },
          std::chrono::milliseconds(0));
    }
    thread_ = std::thread([this] { Run(); });
  }
  ~FrameWriter() { Close(); }

  void Push(net::TruthView truth) { queue_.Push(std::move(truth)); }
  void Push(net::ImageView image) { queue_.Push(std::move(image)); }
  // Writes what is queued and stops; the error, if any (empty: all written).
  std::string Close() {
    queue_.Close();
    if (thread_.joinable()) thread_.join();
    return error_;
  }
  int frames() const { return frames_; }
  // The robots whose frames were received (network).
  const std::set<int>& robots() const { return robots_; }

 private:
  using Job = std::variant<net::TruthView, net::ImageView>;
  void Run() {
    while (std::optional<Job> job = queue_.Pop()) {
      if (!error_.empty()) continue;  // drain after a failure
      if (auto* image = std::get_if<net::ImageView>(&*job)) {
        // A robot's first frame brings its sensor; a frame older than its
        // robot's last (reordered in transit) is not kept.
        if (robots_.insert(image->robot).second &&
            !writer_.AddRobot(image->robot, image->sensor, &error_)) {
          continue;
        }
        Nanoseconds& last = last_frame_.try_emplace(image->robot, Nanoseconds::min()).first->second;
        if (image->stamp <= last) continue;
        if (writer_.AddPngFrame(image->robot, image->stamp, image->png, &error_)) {
          last = image->stamp;
          ++frames_;
        }
        if (progress_) err_ << "\r" << frames_ << " frames" << std::flush;
        continue;
      }
      const net::TruthView& t = std::get<net::TruthView>(*job);
      writer_.AddGroundTruth({t.stamp, "object", t.object});
      for (const auto& [id, pose] : t.robots) {
        writer_.AddGroundTruth({t.stamp, "robot" + std::to_string(id), pose});
      }
      if (t.done) continue;  // the world's last state: no robot camera took it
      for (auto& [id, camera] : cameras_) {
        camera.next = TruthInstant{t.stamp, t.object, t.robots, false};
        SourceFrame frame;
        if (!camera.source->Next([] { return true; }, &frame, &error_) ||
            !writer_.AddFrame(id, frame.stamp, frame.image, &error_)) {
          if (error_.empty()) error_ = "robot " + std::to_string(id) + ": no frame rendered";
          break;
        }
        ++frames_;
      }
      if (progress_)
        err_ << "\r" << frames_ << " frames, " << ToSeconds(t.stamp) << " s" << std::flush;
    }
  }

  // A robot's camera source and the instant it renders next.
  struct RobotCamera {
    std::optional<TruthInstant> next;
    std::unique_ptr<FrameSource> source;
  };

  DatasetWriter& writer_;
  std::map<int, RobotCamera> cameras_;
  const bool progress_;
  std::ostream& err_;
  // Unbounded: the loop taking samples never waits for the writer.
  BlockingQueue<Job> queue_{BlockingQueue<Job>::kUnbounded};
  std::string error_;
  int frames_ = 0;
  std::set<int> robots_;
  std::map<int, Nanoseconds> last_frame_;
  std::thread thread_;
};

// The recorder's readers: every topic of the run, deep enough for a slow
// recorder (rendering) between takes, and with --camera network the camera
// images. Members are destroyed in the reverse of their creation.
struct RecordReaders {
  std::optional<net::Domain> domain;
  std::optional<net::Participant> participant;
  std::optional<net::TeamReaders> team;
};

// Joins command.domain and creates the readers; false with *error.
bool OpenRecordReaders(const RecordCommand& command, bool network,
                       const net::Credentials* credentials, RecordReaders* r, std::string* error) {
  r->participant =
      net::JoinDomain(command.domain, command.loopback_tag, &r->domain, error, credentials);
  if (!r->participant) return false;
  net::TeamReadersOptions o;
  o.history_depth = 256;  // every sample the run produces is kept
  o.commands = o.world_truth = true;
  o.images = network;
  o.image_history_depth = 32;  // frames are large; the writer thread keeps up
  r->team = net::TeamReaders::Open(*r->participant, o, error);
  return r->team.has_value();
}

// One CSV per topic at the top level of the dataset: a row per sample (per
// bearing for observations), and the count of samples refused.
class TopicCsvs {
 public:
  explicit TopicCsvs(std::vector<int> ids) : ids_(std::move(ids)), filter_(FilterOptions(ids_)) {}

  // Takes what the readers received of the four topics.
  void Take(const net::TeamReaders& r) {
    std::string error;
    r.observations().Take(
        [&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          if (const std::optional<FrameDetections> f = filter_.Accept(s, Nanoseconds(0))) {
            AddObservations(*f);
          }
        },
        256);
    r.estimates().Take(
        [&](const corral_TeamEstimate& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<net::EstimateView> v = net::ReadEstimate(s, ids_, &error);
          v ? AddEstimate(*v) : void(++refused_);
        },
        256);
    r.status().Take(
        [&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<net::StatusView> v = net::ReadStatus(s, ids_, &error);
          v ? AddStatus(*v) : void(++refused_);
        },
        256);
    r.commands().Take(
        [&](const corral_VelocityCommand& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<net::CommandView> v = net::ReadCommand(s, ids_, &error);
          if (!v) {
            ++refused_;
            return;
          }
          cmd_csv_ += std::to_string(v->stamp.count()) + "," + std::to_string(v->robot) + "," +
                      Num(v->u.x()) + "," + Num(v->u.y()) + "," + Num(v->omega) + "\n";
        },
        256);
  }

  // Adds the four files to `writer`; false with *error.
  bool AddTo(DatasetWriter& writer, std::string* error) const {
    for (const auto& [name, text] :
         {std::pair{"observations.csv", &obs_csv_}, std::pair{"team_estimate.csv", &est_csv_},
          std::pair{"status.csv", &status_csv_}, std::pair{"cmd_vel.csv", &cmd_csv_}}) {
      if (!writer.AddTextFile(name, *text, error)) return false;
    }
    return true;
  }

  // Samples refused: malformed, or dropped by the observation filter.
  int refused() const { return static_cast<int>(filter_.dropped().Total()) + refused_; }

 private:
  static net::ObservationFilter::Options FilterOptions(const std::vector<int>& ids) {
    net::ObservationFilter::Options o;
    o.team = ids;
    o.future_tolerance = std::chrono::hours(24 * 365);  // stamps are the world's
    return o;
  }

  void AddObservations(const FrameDetections& f) {
    const std::string head =
        std::to_string(f.stamp.count()) + "," + std::to_string(f.observer) + ",";
    for (const Detection& d : f.detections) {
      const char* kind = d.kind == Detection::Kind::kTag      ? "tag"
                         : d.kind == Detection::Kind::kCollar ? "collar"
                                                              : "goal";
      for (size_t k = 0; k < d.bearings.size(); ++k) {
        obs_csv_ += head + kind + "," + std::to_string(d.target) + "," + std::to_string(k) + "," +
                    Num(d.pixels[k].x()) + "," + Num(d.pixels[k].y()) + "," +
                    Num(d.bearings[k].x()) + "," + Num(d.bearings[k].y()) + "," +
                    Num(d.bearings[k].z()) + "," + (d.range ? Num(*d.range) : "") + "," +
                    Num(d.quality) + "\n";
      }
    }
  }

  void AddEstimate(const net::EstimateView& v) {
    const std::string head = std::to_string(v.stamp.count()) + "," + std::to_string(v.robot) + ",";
    auto row = [&](const std::string& entity, const net::PoseView& p, Nanoseconds stamp,
                   bool fresh) {
      est_csv_ += head + entity + "," + Num(p.pose.t.x()) + "," + Num(p.pose.t.y()) + "," +
                  Num(p.pose.theta) + "," + Num(p.covariance(0, 0)) + "," +
                  Num(p.covariance(1, 1)) + "," + Num(p.covariance(2, 2)) + "," +
                  std::to_string(stamp.count()) + "," + (fresh ? "1" : "0") + "\n";
    };
    for (const net::NeighbourView& n : v.neighbours) {
      row("robot" + std::to_string(n.robot), n.estimate, n.stamp, n.heading_observed);
    }
    if (v.object) row("object", *v.object, v.object_theta_stamp, v.object_fresh);
  }

  void AddStatus(const net::StatusView& v) {
    std::string margins;
    for (const auto& [n, m] : v.margins) {
      if (!margins.empty()) margins += ' ';
      margins += std::to_string(n) + ":" + Num(m);
    }
    status_csv_ += std::to_string(v.stamp.count()) + "," + std::to_string(v.robot) + "," + v.mode +
                   "," + (v.closure_satisfied ? "1" : "0") + "," +
                   std::to_string(v.active_constraint) + "," + margins + "," +
                   std::to_string(v.blocked_by) + "\n";
  }

  std::vector<int> ids_;
  net::ObservationFilter filter_;
  int refused_ = 0;
  std::string obs_csv_ = "#timestamp [ns],observer,kind,target,point,u,v,bx,by,bz,range,quality\n";
  std::string est_csv_ =
      "#timestamp [ns],robot,entity,x,y,theta,var_x,var_y,var_theta,stamp [ns],fresh\n";
  std::string status_csv_ =
      "#timestamp [ns],robot,mode,closure,active_constraint,margins,blocked_by\n";
  std::string cmd_csv_ = "#timestamp [ns],robot,vx,vy,omega\n";
};

// What the recorder heard: world truths (instants, the last stamp) and
// truths or images refused.
struct Heard {
  int refused = 0, instants = 0;
  Nanoseconds last{-1};
};

// Takes the truths (or, network, the images) into `renderer` and the topics
// into `csvs` until the world's run ends, --duration passes, nothing new
// comes for --world-timeout or a signal.
Heard Listen(const RecordCommand& command, bool network, const std::vector<int>& ids,
             const net::TeamReaders& r, FrameWriter* renderer, TopicCsvs* csvs, std::ostream& err) {
  Heard h;
  std::string error;
  bool done = false;
  const auto started = Steady::now();
  auto heard = started;
  while (!g_stop && !done) {
    const auto now = Steady::now();
    if (command.duration && now - started > std::chrono::duration<double>(*command.duration)) {
      break;
    }
    if (now - heard > std::chrono::duration<double>(command.world_timeout)) {
      err << "no new " << (network ? "frame" : "world truth") << " for " << command.world_timeout
          << " s; recording what came\n";
      break;
    }
    if (network) {
      r.images().Take(
          [&](const corral_CameraImage& s, const dds_sample_info_t& info) {
            if (!info.valid_data) return;
            std::optional<net::ImageView> v = net::ReadImage(s, ids, &error);
            if (!v) {
              ++h.refused;
              return;
            }
            heard = Steady::now();
            renderer->Push(std::move(*v));
          },
          32);
    }
    std::vector<net::TruthView> batch;
    r.truth().Take(
        [&](const corral_WorldTruth& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::optional<net::TruthView> v = net::ReadTruth(s, ids, &error);
          if (!v) {
            ++h.refused;
          } else if (v->stamp > h.last || (v->done && v->stamp == h.last)) {
            batch.push_back(std::move(*v));
          }
        },
        256);
    for (net::TruthView& t : batch) {
      if (!network) heard = Steady::now();
      done = done || t.done;
      if (t.stamp <= h.last) continue;  // a resend of the current instant
      h.last = t.stamp;
      h.instants += !t.done;
      renderer->Push(std::move(t));
    }
    csvs->Take(r);
    if (batch.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return h;
}

// The team of command.team with, unless network, a simulated camera per
// robot; false (the reason on err) when it is refused.
bool LoadRecordTeam(const RecordCommand& command, bool network, const CameraSpec* spec,
                    std::optional<Team>* team, std::vector<int>* ids,
                    std::map<int, SimCamera>* cameras, std::ostream& err) {
  std::vector<TeamDocument> teams = LoadTeams(command.team);
  if (teams.empty() || !teams[0].team) {
    err << (teams.empty() ? command.team.string() + ": no team document"
                          : teams[0].error->Message())
        << "\n";
    return false;
  }
  *team = *teams[0].team;
  std::string error;
  for (const RobotLook& look : (*team)->robots) {
    ids->push_back(look.id);
    if (network) continue;
    std::optional<SimCamera> c = SimCamera::Create(**team, look.id, spec->width, spec->height,
                                                   SimCameraOptions(**team), &error);
    if (!c) {
      err << command.team.string() << ": " << error << "\n";
      return false;
    }
    cameras->emplace(look.id, std::move(*c));
  }
  return true;
}

}  // namespace

int RunRecord(const RecordCommand& command, std::ostream& out, std::ostream& err) {
  const bool network = command.camera == "network";
  std::string error;
  if (!CheckOutputPath(command.mcap, "--mcap", {".mcap"}, err)) return kExitRefused;
  if (command.mcap && std::filesystem::exists(*command.mcap)) {
    err << "--mcap " << command.mcap->string() << ": exists (nothing is overwritten)\n";
    return kExitRefused;
  }
  const std::optional<CameraSpec> spec =
      network ? std::nullopt : ParseCameraSpec(command.camera, &error);
  if (!network && (!spec || spec->kind != CameraSpec::Kind::kSim)) {
    err << "--camera " << command.camera << ": not sim, sim:WIDTHxHEIGHT or network\n";
    return kExitRefused;
  }
  std::optional<Team> team;
  std::vector<int> ids;
  std::map<int, SimCamera> cameras;
  if (!LoadRecordTeam(command, network, spec ? &*spec : nullptr, &team, &ids, &cameras, err)) {
    return kExitRefused;
  }
  // The camera rate is the world's control rate (one truth per step).
  double rate_hz = 20.0;
  if (const auto s = LoadScenarios(command.team); s.size() == 1 && s[0].scenario) {
    rate_hz = s[0].scenario->control_rate;
  }
  std::optional<net::Credentials> credentials;
  if (!LoadCredentials(command.security, net::kMonitorIdentity, command.domain, &credentials,
                       err)) {
    return kExitRefused;
  }
  // Fast PNG: the recorder renders every robot's camera and must keep up.
  auto writer = DatasetWriter::Create(command.out, TeamYaml(*team), &error, 1);
  if (!writer) {
    err << error << "\n";
    return kExitFailure;
  }
  for (const auto& [id, camera] : cameras) {
    if (!writer->AddRobot(id, camera.Sensor(rate_hz), &error)) {
      err << error << "\n";
      return kExitFailure;
    }
  }
  RecordReaders r;
  if (!OpenRecordReaders(command, network, credentials ? &*credentials : nullptr, &r, &error)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }

  TopicCsvs csvs(ids);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  const size_t rendered = cameras.size();  // robots rendered here
  FrameWriter renderer(*writer, std::move(cameras), progress, err);
  const Heard heard = Listen(command, network, ids, *r.team, &renderer, &csvs, err);
  if (const std::string why = renderer.Close(); !why.empty()) {
    err << why << "\n";
    return kExitFailure;
  }
  if (progress) err << "\n";
  if (network ? renderer.frames() == 0 : heard.instants == 0) {
    err << "no " << (network ? "camera frame" : "world truth") << " heard on domain "
        << command.domain
        << (network ? " (are the robots' `corral node`s running?)"
                    : " (is `corral world` running?)")
        << "; nothing written\n";
    return kExitFailure;
  }
  if (!csvs.AddTo(*writer, &error) || !writer->Finish(&error)) {
    err << error << "\n";
    return kExitFailure;
  }
  if (network) {
    out << command.out.string() << ": " << renderer.frames() << " frames of "
        << renderer.robots().size() << " robot(s)";
    for (int id : ids) {
      if (!renderer.robots().count(id)) out << ", none from robot " << id;
    }
    if (heard.instants > 0) out << ", " << heard.instants << " world truths";
  } else {
    out << command.out.string() << ": " << heard.instants << " instants x " << rendered
        << " robots (" << renderer.frames() << " frames), " << ToSeconds(heard.last) << " s";
  }
  const int refused = heard.refused + csvs.refused();
  out << (refused > 0 ? ", " + std::to_string(refused) + " samples refused" : "")
      << (g_stop ? ", stopped by a signal" : "") << "\n";
  // The dataset as MCAP too, once it is complete (as `corral dataset export`).
  if (command.mcap) {
    McapTransferSummary summary;
    if (!ExportMcap(command.out, *command.mcap, McapExportOptions{}, &summary, &error)) {
      err << error << "\n";
      return kExitFailure;
    }
    out << command.mcap->string() << ": " << summary.frames << " frames, " << summary.bytes
        << " bytes\n";
  }
  return kExitOk;
}

}  // namespace corral
