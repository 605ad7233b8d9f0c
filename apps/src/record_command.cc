// `corral record`: a team's run, heard on the DDS network, into a dataset.
// Simulated (--camera sim): images never travel on the network, so every
// robot's camera is rendered here from the world's truth exactly as its node
// renders it (same camera, options and noise seed: the same pixels). Live
// (--camera network): the nodes send their frames on corral/camera while this
// recorder listens, written as they came. The topics go to CSV.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <set>
#include <thread>
#include <variant>

#include "corral/apps/commands.h"
#include "corral/base/blocking_queue.h"
#include "corral/datasets/mcap.h"
#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/loopback.h"
#include "corral/net/observations.h"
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

// Every sample the run produces is kept: a history deep enough for a slow
// recorder (rendering) between takes.
template <class T>
net::QosOptions Deep() {
  net::QosOptions o = net::TopicTraits<T>::Qos();
  o.history_depth = 256;
  return o;
}

// Writes the recorded instants (ground truth, and every camera rendered from
// it when simulated) and the frames received on a thread of its own, so that
// the loop taking samples never falls behind (commands live 200 ms).
class FrameWriter {
 public:
  FrameWriter(DatasetWriter& writer, const std::map<int, SimCamera>& cameras, bool progress,
              std::ostream& err)
      : writer_(writer), cameras_(cameras), progress_(progress), err_(err) {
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
      for (const auto& [id, camera] : cameras_) {
        cv::Mat image;
        if (!camera.Render(t.stamp, t.object, t.robots, &image, &error_) ||
            !writer_.AddFrame(id, t.stamp, image, &error_)) {
          break;
        }
        ++frames_;
      }
      if (progress_)
        err_ << "\r" << frames_ << " frames, " << ToSeconds(t.stamp) << " s" << std::flush;
    }
  }

  DatasetWriter& writer_;
  const std::map<int, SimCamera>& cameras_;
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
  std::vector<TeamDocument> teams = LoadTeams(command.team);
  if (teams.empty() || !teams[0].team) {
    err << (teams.empty() ? command.team.string() + ": no team document"
                          : teams[0].error->Message())
        << "\n";
    return kExitRefused;
  }
  const Team& team = *teams[0].team;
  std::vector<int> ids;
  std::map<int, SimCamera> cameras;
  for (const RobotLook& look : team.robots) {
    ids.push_back(look.id);
    if (network) continue;
    std::optional<SimCamera> c =
        SimCamera::Create(team, look.id, spec->width, spec->height, SimCameraOptions(team), &error);
    if (!c) {
      err << command.team.string() << ": " << error << "\n";
      return kExitRefused;
    }
    cameras.emplace(look.id, std::move(*c));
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
  auto writer = DatasetWriter::Create(command.out, TeamYaml(team), &error, 1);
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

  using namespace corral::net;
  std::optional<Domain> domain;
  auto participant = JoinDomain(command.domain, command.loopback_tag, &domain, &error,
                                credentials ? &*credentials : nullptr);
  auto truth_topic =
      participant ? Topic<corral_WorldTruth>::Create(*participant, &error) : std::nullopt;
  auto truths = truth_topic ? Reader<corral_WorldTruth>::Create(*participant, *truth_topic, &error,
                                                                Deep<corral_WorldTruth>())
                            : std::nullopt;
  auto obs_topic = truths ? Topic<corral_Observations>::Create(*participant, &error) : std::nullopt;
  auto observations = obs_topic ? Reader<corral_Observations>::Create(
                                      *participant, *obs_topic, &error, Deep<corral_Observations>())
                                : std::nullopt;
  auto est_topic =
      observations ? Topic<corral_TeamEstimate>::Create(*participant, &error) : std::nullopt;
  auto estimates = est_topic ? Reader<corral_TeamEstimate>::Create(*participant, *est_topic, &error,
                                                                   Deep<corral_TeamEstimate>())
                             : std::nullopt;
  auto status_topic =
      estimates ? Topic<corral_RobotStatus>::Create(*participant, &error) : std::nullopt;
  auto statuses = status_topic
                      ? Reader<corral_RobotStatus>::Create(*participant, *status_topic, &error,
                                                           Deep<corral_RobotStatus>())
                      : std::nullopt;
  auto cmd_topic =
      statuses ? Topic<corral_VelocityCommand>::Create(*participant, &error) : std::nullopt;
  auto commands = cmd_topic ? Reader<corral_VelocityCommand>::Create(
                                  *participant, *cmd_topic, &error, Deep<corral_VelocityCommand>())
                            : std::nullopt;
  auto image_topic =
      commands && network ? Topic<corral_CameraImage>::Create(*participant, &error) : std::nullopt;
  QosOptions image_qos = TopicTraits<corral_CameraImage>::Qos();
  image_qos.history_depth = 32;  // frames are large; the writer thread keeps up
  auto images = image_topic ? Reader<corral_CameraImage>::Create(*participant, *image_topic, &error,
                                                                 image_qos)
                            : std::nullopt;
  if (!commands || (network && !images)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }

  // One CSV per topic at the top level: a row per sample (per bearing for
  // observations).
  std::string obs_csv = "#timestamp [ns],observer,kind,target,point,u,v,bx,by,bz,range,quality\n";
  std::string est_csv =
      "#timestamp [ns],robot,entity,x,y,theta,var_x,var_y,var_theta,stamp [ns],fresh\n";
  std::string status_csv =
      "#timestamp [ns],robot,mode,closure,active_constraint,margins,blocked_by\n";
  std::string cmd_csv = "#timestamp [ns],robot,vx,vy,omega\n";
  ObservationFilter::Options filter_options;
  filter_options.team = ids;
  filter_options.future_tolerance = std::chrono::hours(24 * 365);  // stamps are the world's
  ObservationFilter filter(filter_options);
  int refused = 0, instants = 0;
  Nanoseconds last{-1};
  bool done = false;

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  FrameWriter renderer(*writer, cameras, progress, err);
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
      images->Take(
          [&](const corral_CameraImage& s, const dds_sample_info_t& info) {
            if (!info.valid_data) return;
            std::optional<ImageView> v = ReadImage(s, ids, &error);
            if (!v) {
              ++refused;
              return;
            }
            heard = Steady::now();
            renderer.Push(std::move(*v));
          },
          32);
    }
    std::vector<TruthView> batch;
    truths->Take(
        [&](const corral_WorldTruth& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::optional<TruthView> v = ReadTruth(s, ids, &error);
          if (!v) {
            ++refused;
          } else if (v->stamp > last || (v->done && v->stamp == last)) {
            batch.push_back(std::move(*v));
          }
        },
        256);
    for (TruthView& t : batch) {
      if (!network) heard = Steady::now();
      done = done || t.done;
      if (t.stamp <= last) continue;  // a resend of the current instant
      last = t.stamp;
      instants += !t.done;
      renderer.Push(std::move(t));
    }
    observations->Take(
        [&](const corral_Observations& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<FrameDetections> f = filter.Accept(s, Nanoseconds(0));
          if (!f) return;
          const std::string head =
              std::to_string(f->stamp.count()) + "," + std::to_string(f->observer) + ",";
          for (const Detection& d : f->detections) {
            const char* kind = d.kind == Detection::Kind::kTag      ? "tag"
                               : d.kind == Detection::Kind::kCollar ? "collar"
                                                                    : "goal";
            for (size_t k = 0; k < d.bearings.size(); ++k) {
              obs_csv += head + kind + "," + std::to_string(d.target) + "," + std::to_string(k) +
                         "," + Num(d.pixels[k].x()) + "," + Num(d.pixels[k].y()) + "," +
                         Num(d.bearings[k].x()) + "," + Num(d.bearings[k].y()) + "," +
                         Num(d.bearings[k].z()) + "," + (d.range ? Num(*d.range) : "") + "," +
                         Num(d.quality) + "\n";
            }
          }
        },
        256);
    estimates->Take(
        [&](const corral_TeamEstimate& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<EstimateView> v = ReadEstimate(s, ids, &error);
          if (!v) {
            ++refused;
            return;
          }
          const std::string head =
              std::to_string(v->stamp.count()) + "," + std::to_string(v->robot) + ",";
          auto row = [&](const std::string& entity, const PoseView& p, Nanoseconds stamp,
                         bool fresh) {
            est_csv += head + entity + "," + Num(p.pose.t.x()) + "," + Num(p.pose.t.y()) + "," +
                       Num(p.pose.theta) + "," + Num(p.covariance(0, 0)) + "," +
                       Num(p.covariance(1, 1)) + "," + Num(p.covariance(2, 2)) + "," +
                       std::to_string(stamp.count()) + "," + (fresh ? "1" : "0") + "\n";
          };
          for (const NeighbourView& n : v->neighbours) {
            row("robot" + std::to_string(n.robot), n.estimate, n.stamp, n.heading_observed);
          }
          if (v->object) row("object", *v->object, v->object_theta_stamp, v->object_fresh);
        },
        256);
    statuses->Take(
        [&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<StatusView> v = ReadStatus(s, ids, &error);
          if (!v) {
            ++refused;
            return;
          }
          std::string margins;
          for (const auto& [n, m] : v->margins) {
            if (!margins.empty()) margins += ' ';
            margins += std::to_string(n) + ":" + Num(m);
          }
          status_csv += std::to_string(v->stamp.count()) + "," + std::to_string(v->robot) + "," +
                        v->mode + "," + (v->closure_satisfied ? "1" : "0") + "," +
                        std::to_string(v->active_constraint) + "," + margins + "," +
                        std::to_string(v->blocked_by) + "\n";
        },
        256);
    commands->Take(
        [&](const corral_VelocityCommand& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          const std::optional<CommandView> v = ReadCommand(s, ids, &error);
          if (!v) {
            ++refused;
            return;
          }
          cmd_csv += std::to_string(v->stamp.count()) + "," + std::to_string(v->robot) + "," +
                     Num(v->u.x()) + "," + Num(v->u.y()) + "," + Num(v->omega) + "\n";
        },
        256);
    if (batch.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (const std::string why = renderer.Close(); !why.empty()) {
    err << why << "\n";
    return kExitFailure;
  }
  if (progress) err << "\n";
  if (network ? renderer.frames() == 0 : instants == 0) {
    err << "no " << (network ? "camera frame" : "world truth") << " heard on domain "
        << command.domain
        << (network ? " (are the robots' `corral node`s running?)"
                    : " (is `corral world` running?)")
        << "; nothing written\n";
    return kExitFailure;
  }
  for (const auto& [name, text] :
       {std::pair{"observations.csv", &obs_csv}, std::pair{"team_estimate.csv", &est_csv},
        std::pair{"status.csv", &status_csv}, std::pair{"cmd_vel.csv", &cmd_csv}}) {
    if (!writer->AddTextFile(name, *text, &error)) {
      err << error << "\n";
      return kExitFailure;
    }
  }
  if (!writer->Finish(&error)) {
    err << error << "\n";
    return kExitFailure;
  }
  if (network) {
    out << command.out.string() << ": " << renderer.frames() << " frames of "
        << renderer.robots().size() << " robot(s)";
    for (int id : ids) {
      if (!renderer.robots().count(id)) out << ", none from robot " << id;
    }
    if (instants > 0) out << ", " << instants << " world truths";
  } else {
    out << command.out.string() << ": " << instants << " instants x " << cameras.size()
        << " robots (" << renderer.frames() << " frames), " << ToSeconds(last) << " s";
  }
  out << (filter.dropped().Total() + refused > 0
              ? ", " + std::to_string(filter.dropped().Total() + refused) + " samples refused"
              : "")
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
