// The subcommands of the `corral` tool as functions that tests can call:
// each takes its parsed options and the streams to write to, and returns the
// process exit status.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "corral/calib/calibrate.h"
#include "corral/control/closure.h"
#include "corral/scene/scene.h"
#include "corral/scene/scene_closure.h"
#include "corral/sim/world.h"

namespace corral {

// Exit statuses shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a result could not be produced or was wrong
inline constexpr int kExitRefused = 2;  // an input (a scene document) was refused

struct ClosureCommand {
  std::filesystem::path file;
  bool json = false;  // one JSON line per document instead of a table
  // A figure per answered document, .png or .svg; with several documents in
  // the file, OUT-<k>.<ext> for document k.
  std::optional<std::filesystem::path> plot;
  int plot_robot = -1;  // the robot whose I_i / J_i the figure shows (id); -1 the most at risk
  PolygonMethod method = PolygonMethod::kExact;
};

// `corral closure`: the decentralized test and the oracle on every document.
// kExitRefused when any document was refused (the others are still answered),
// kExitFailure when a figure could not be written.
int RunClosure(const ClosureCommand& command, std::ostream& out, std::ostream& err);

struct DemoCommand {
  // Scene files (*.yaml); empty: the source tree's examples/, else ./examples.
  std::filesystem::path examples;
  std::filesystem::path out_dir = "corral-demo";  // one PNG per scene
  PolygonMethod method = PolygonMethod::kExact;
};

// `corral demo`: the closure test on every example scene, with a figure each;
// checks every verdict the scenes' `expect:` names (kExitFailure on a
// mismatch). kExitRefused, before any scene is run, when out_dir names a
// file or cannot be made or written (MakeOutputFolder).
int RunDemo(const DemoCommand& command, std::ostream& out, std::ostream& err);

struct SimulateCommand {
  std::filesystem::path file;  // a scenario file (a scene with a goal, docs/design.md, Formats)
  bool json = false;           // one JSON line per document instead of a summary
  uint64_t seed = 1;           // the first seed; trial k uses seed + k
  int trials = 1;
  std::optional<std::filesystem::path> plot;   // trajectories (first trial), .png or .svg
  std::optional<std::filesystem::path> video;  // the first trial from above, .mp4 via ffmpeg
  bool progress = false;                       // progress on stderr even when it is not a terminal
};

// `corral simulate`: runs every scenario document (trials seeds each) and
// reports success, time to goal, closure-lost steps, escapes, margins and
// mode shares. kExitRefused when a document was refused, kExitFailure when
// a figure or video could not be written; a run that misses its goal is a
// result, not a failure (exit 0).
int RunSimulate(const SimulateCommand& command, std::ostream& out, std::ostream& err);

struct RenderCommand {
  std::filesystem::path file;      // one scenario document with a polygonal object
  std::filesystem::path out;       // the dataset folder to create
  double fps = 10.0;               // rendered instants per second [Hz]
  std::optional<double> duration;  // [s]; default the scenario's
  int width = 640;                 // [px]
  int height = 480;
  int supersampling = 2;       // k x k rays per pixel
  double noise_sigma = 1.0;    // [grey levels]
  double blur_sigma = 0.5;     // [px]
  double vignetting = 0.15;    // relative brightness loss at the image corners
  double exposure = 1.0;       // gain
  double floor_jitter = 0.15;  // relative brightness jitter of the floor's cells
  double floor_cell = 0.25;    // the floor checkerboard's cell [m]
  uint64_t seed = 1;
  bool progress = false;  // progress on stderr even when it is not a terminal
  // "ours" (the ray caster in sim/renderer.h) or "povray" (POV-Ray 3.7 through
  // its equidistant fisheye, sim/povray.h).
  std::string renderer = "ours";
  double fisheye_angle = 200;  // povray: the lens's field of view [deg]
  // povray: a camchain (what `corral calibrate` wrote) whose cam0 every
  // sensor.yaml gets; empty: the true lens, exactly (Kannala-Brandt, k = 0).
  std::filesystem::path calibration;
  int threads = 1;  // povray: its render threads
};

// `corral render-board`: a checkerboard target at `views` poses in front of
// the POV-Ray fisheye lens, one PNG per view in a new folder `out`, with the
// true lens as a camchain (true_camchain.yaml) beside them.
struct RenderBoardCommand {
  std::filesystem::path target;  // Kalibr target YAML (checkerboard)
  std::filesystem::path out;     // the folder to create (never overwritten)
  int views = 24;
  int width = 640;  // [px]
  int height = 480;
  double fisheye_angle = 200;  // [deg]
  double max_off_axis = 70;    // the farthest board centre from the optical axis [deg]
  double noise_sigma = 1.0;    // [grey levels]
  double blur_sigma = 0.5;     // [px]
  double vignetting = 0.15;    // relative brightness loss at the image circle's edge
  uint64_t seed = 1;
  int threads = 1;
};
int RunRenderBoard(const RenderBoardCommand& command, std::ostream& out, std::ostream& err);

// `corral render`: runs the scenario in closed loop and renders every robot's
// down-looking omnidirectional camera (unified model, xi = 1, mounted as the
// team file says) at `fps` into a dataset (docs/design.md, Formats) with the complete
// team.yaml, ground truth and annotations.csv (the exact pixel of every
// visible tag corner and collar centre). The same command and scenario give
// the same bytes. With renderer "povray" the frames come from POV-Ray (area
// light, room, furniture, the robot's own body and mast) through an
// equidistant fisheye on the same mount, with vignetting, blur and noise
// added after; progress on stderr.
int RunRender(const RenderCommand& command, std::ostream& out, std::ostream& err);

// The tag detector's settings on the command line of detect, replay and
// node (one set of flags, turned into TagDetector::Options in one place).
struct TagFlags {
  int decimate = 1;  // the AprilTag library's quad_decimate: 2 is faster, loses far tags
  // Tag tracking (TagDetector::Options::tracking): each frame searched
  // around the tags of the one before, every 10th whole; false: every frame
  // whole.
  bool tracking = true;
  // Frames a tracked tag stays tracked though not found (Tracking::keep_lost);
  // absent: the detector's default [frames].
  std::optional<int> keep_lost;
  // Threads searching the tag views (TagDetector::Options::view_threads);
  // the tags do not depend on it.
  int threads = 1;
  // Quad finding where the grey levels span this fraction of the frame's
  // spread (TagDetector::Options::relative_white_black_diff) [1].
  double contrast = 0.15;
};

struct DetectCommand {
  std::filesystem::path camera;  // a sensor.yaml or a Kalibr camchain (its cam0)
  std::vector<std::filesystem::path> images;
  std::optional<std::filesystem::path> team;  // team.yaml: collars, goal marker, tag family
  int robot = -1;                   // the observer (its collar is not looked for); -1 none
  std::string family = "tag36h11";  // without a team
  // Tracking only when the images are one camera's frames in order.
  TagFlags tags = [] {
    TagFlags f;
    f.tracking = false;
    return f;
  }();
  bool json = false;
  std::optional<std::filesystem::path> draw;  // overlay PNGs, one per image
  // "X,Y,W,H": print the HSV range of the dominant colour in this pixel
  // region of the one image, for a collar's `hsv:` in team.yaml.
  std::optional<std::string> learn_colour;
};

// `corral detect`: tags (and with a team, collars and the goal marker) in
// every image; one JSON line per image as docs/design.md, Formats, lists them (an unreadable
// or refused image gets {"image", "error"}). kExitRefused when any input was
// refused, the others are still answered.
int RunDetect(const DetectCommand& command, std::ostream& out, std::ostream& err);

struct ReplayCommand {
  // Empty: the source tree's datasets/sample; FILE.mcap: imported first.
  std::filesystem::path dataset;
  int robot = -1;  // score this robot only; -1 all
  bool json = false;
  std::optional<std::filesystem::path> plot;   // errors and verdicts against time, PNG
  std::optional<std::filesystem::path> video;  // camera views beside a top-down view, MP4
  double share_delay = 0.0;                    // neighbours' detections arrive late [s]
  // EstimatorOptions::skip_search_when_warm_agrees: the previous estimate
  // seeds each solve that every detection agrees with (large teams).
  bool warm_seed = false;
  TagFlags tags;
  bool expect_tags = true;  // EyesOptions::expect_tags
  int prefetch = 4;         // frames decoded ahead on a second thread; 0: on the replay's own
  bool progress = false;    // a progress bar on stderr even when it is not a terminal
};

// `corral replay`: the recorded dataset through every robot's perception,
// estimation, closure test and controller (open loop), scored against ground
// truth: one line (JSON line, docs/design.md, Formats) per robot and a summary.
// kExitRefused for an unusable dataset, kExitFailure when a picture could
// not be written.
int RunReplay(const ReplayCommand& command, std::ostream& out, std::ostream& err);

struct NodeCommand {
  int id = 0;  // the robot
  // dataset:DIR, sim / sim:WIDTHxHEIGHT (default 640x480: rendered from
  // `corral world`'s truth), v4l2:DEVICE (a live camera, e.g. /dev/video0)
  // or ros2:TOPIC (a ROS 2 image topic: sensor_msgs/Image, or
  // CompressedImage when TOPIC ends in /compressed).
  std::string camera;
  // Default DIR/team.yaml; required with sim, v4l2, ros2.
  std::optional<std::filesystem::path> team;
  // v4l2, ros2: the camera's sensor.yaml (calibration, T_BS, rate;
  // docs/design.md, Formats).
  std::optional<std::filesystem::path> sensor;
  // Also speak ROS 2 (net/ros2.h): the command as geometry_msgs/Twist on
  // <ns>/cmd_vel, the estimates as PoseWithCovarianceStamped, the status on
  // /diagnostics.
  bool ros2 = false;
  std::optional<std::string> ros_namespace;  // default /robot<ID>
  // A ROS 2 nav_msgs/Odometry topic whose twist is the robot's own velocity
  // in the estimator's motion model.
  std::optional<std::string> odom;
  uint32_t domain = 0;  // DDS domain id
  // Cyclone configured for this machine alone (127.0.0.1, no multicast),
  // discovering only participants with the same tag; absent: CYCLONEDDS_URI.
  std::optional<std::string> loopback_tag;
  // DDS Security with robot<ID>'s credentials from this folder (`corral keys`).
  std::optional<std::filesystem::path> security;
  std::optional<int64_t> start_ns;  // wall-clock start (Unix epoch) shared by a team's nodes
  double speed = 1.0;               // dataset seconds per wall-clock second
  // sim: stop after this long without a new world truth; ros2: without an
  // image (an error before the first) [s].
  double world_timeout = 30.0;
  // Fault injection for tests where netem is not available: this fraction of
  // the robot's own observations is never sent, the rest held back this long.
  double fault_drop = 0.0;
  double fault_delay_ms = 0.0;
  // The whole tag searches on a worker thread, joining tracking this many
  // frames after the frame they search (EyesOptions::tag_search_lag); 0: in
  // the frame, which then waits for them [frames]. 1 takes the whole
  // searches out of the frame's latency and costs a tag seen only now and
  // then (far, steep) one frame each time it is found again; 3 cost the
  // sample's robots 3-11 of 100 frames with the object.
  int tag_search_lag = 1;
  // A live camera's frames come in order: always tracked. Two threads
  // halve a whole search's time.
  TagFlags tags = [] {
    TagFlags f;
    f.threads = 2;
    return f;
  }();
  // A neighbour's detections are used from this long after their stamp
  // (RobotPipelineOptions::share_delay); as ReplayCommand::share_delay [s].
  double share_delay = 0.0;
  bool warm_seed = false;   // as ReplayCommand::warm_seed
  bool expect_tags = true;  // as ReplayCommand::expect_tags
  // One JSON line per control step into this file (docs/design.md, Formats:
  // node trace): mode, command, constraints, estimates, goal and truth.
  std::optional<std::filesystem::path> trace;
  bool json = false;
};

// `corral node`: one robot's camera, perception, shared observations,
// estimator and controller on a DDS network, until its recording ends, the
// world's run ends or SIGINT/SIGTERM (then a summary line, exit 0);
// kExitFailure when the camera fails (a frame unreadable, the world silent).
// While a reader of corral/camera is matched (`corral record --camera
// network`), each frame also goes out as PNG, after its command.
int RunNode(const NodeCommand& command, std::ostream& out, std::ostream& err);

struct WorldCommand {
  std::filesystem::path file;               // one scenario document (docs/design.md, Formats)
  uint32_t domain = 0;                      // DDS domain id
  std::optional<std::string> loopback_tag;  // as NodeCommand's
  // DDS Security with the world's credentials from this folder (`corral keys`).
  std::optional<std::filesystem::path> security;
  uint64_t seed = 1;
  std::optional<double> duration;  // overrides the scenario's [s]
  double join_timeout = 60.0;      // for every robot's first command [s]
  // For a robot's command in each control step [s]: one that misses it
  // stands still for that step (and a robot whose node is lost, at once).
  double step_timeout = 2.0;
  bool real_time = false;  // at most one simulated second per second (for people watching)
  std::optional<std::filesystem::path> plot;  // trajectories, .png or .svg
  bool json = false;
  bool progress = false;  // progress on stderr even when it is not a terminal
};

// `corral world`: the simulator as a DDS participant. Each control step it
// publishes WorldTruth, waits for every robot's status and command of that
// stamp (nodes with --camera sim render their own camera from the truth),
// applies the commands and steps the physics; at the end it publishes
// done and prints SimulationJson (or PrintSimulation) of the run, judged by
// the oracle on the truth. kExitFailure when a robot never joined.
int RunWorld(const WorldCommand& command, std::ostream& out, std::ostream& err);

struct RecordCommand {
  std::filesystem::path out;   // the dataset folder to write (must not exist)
  std::filesystem::path team;  // the team file or scenario of the run
  // sim / sim:WIDTHxHEIGHT, as the nodes'; or network: the frames live nodes
  // send on corral/camera.
  std::string camera = "sim";
  uint32_t domain = 0;
  std::optional<std::string> loopback_tag;        // as NodeCommand's
  std::optional<std::filesystem::path> security;  // credentials (the monitor's identity)
  std::optional<double> duration;  // stop after this long [s]; default: the world's end
  double world_timeout = 30.0;     // stop after this long without a new truth (network: frame) [s]
  bool progress = false;
  // Also the finished dataset as MCAP (as `corral dataset export`); must not exist.
  std::optional<std::filesystem::path> mcap;
};

// `corral record`: a run on a DDS network into a dataset (docs/design.md, Formats) that
// `corral replay` reads: every robot's camera (simulated: at every world
// truth, rendered as its node renders it, the same image, with ground truth;
// network: the PNG frames live nodes send while it listens, and ground truth
// only if a world publishes it), and every topic as CSV beside them
// (observations.csv, team_estimate.csv, status.csv, cmd_vel.csv).
// Written atomically when the world says the run is over (or at the
// duration, the timeout or SIGINT/SIGTERM); kExitFailure when no truth came.
int RunRecord(const RecordCommand& command, std::ostream& out, std::ostream& err);

struct MonitorCommand {
  uint32_t domain = 0;
  std::optional<std::string> loopback_tag;  // as NodeCommand's
  std::optional<double> duration;           // stop after this long [s]; default: SIGINT
  bool json = false;                        // one line per robot at the end instead of the view
  // DDS Security with the monitor credentials from this folder (`corral keys`).
  std::optional<std::filesystem::path> security;
};

// `corral monitor`: the team's modes, closure, margins, observation rates and
// lost robots, redrawn on a terminal (once a second otherwise).
int RunMonitor(const MonitorCommand& command, std::ostream& out, std::ostream& err);

struct KeysCommand {
  std::filesystem::path team;  // a team or scenario file: every document's robots
  std::filesystem::path out;   // the credentials folder to create
  int days = 365;              // validity [days]
  bool force = false;          // replace an existing `out`
};

// `corral keys`: a team CA, each robot's certificate and key, a monitor's,
// and the governance and permissions documents signed by the CA (net's
// security.h layout), written at once. kExitRefused for an unusable team
// file or an existing folder without --force, kExitFailure when writing
// failed; nothing is written then.
int RunKeys(const KeysCommand& command, std::ostream& out, std::ostream& err);

struct ExtrinsicsCommand {
  std::filesystem::path camera;  // the robot's sensor.yaml (its T_BS is rewritten)
  std::filesystem::path target;  // Kalibr target YAML
  std::filesystem::path views;   // views: [{image, target_pose: [x, y, yaw]}]
  double initial_height = 0.4;   // [m]
  bool json = false;
};

// `corral calibrate-extrinsics`: the mount height and yaw of a down-looking
// camera from views of a target lying flat at known robot-frame poses;
// writes T_BS into the sensor.yaml atomically.
int RunCalibrateExtrinsics(const ExtrinsicsCommand& command, std::ostream& out, std::ostream& err);

struct DatasetCommand {
  std::filesystem::path dir;  // a recorded dataset (docs/design.md, Formats)
  bool json = false;
};

// `corral dataset check`: every problem on stderr as FILE:LINE: MESSAGE;
// kExitFailure when there is any.
int RunDatasetCheck(const DatasetCommand& command, std::ostream& out, std::ostream& err);
// `corral dataset info`: robots, duration, frame rates and gaps.
int RunDatasetInfo(const DatasetCommand& command, std::ostream& out, std::ostream& err);

struct DatasetExportCommand {
  std::filesystem::path dir;   // a recorded dataset (docs/design.md, Formats)
  std::filesystem::path mcap;  // the MCAP file to write (must not exist)
  bool progress = false;       // a progress bar on stderr even when it is not a terminal
};

// `corral dataset export DIR --mcap FILE`: the dataset as a rosbag2-style
// MCAP file (ExportMcap in corral/datasets/mcap.h); kExitRefused for an
// unusable dataset or an existing FILE.
int RunDatasetExport(const DatasetExportCommand& command, std::ostream& out, std::ostream& err);

struct DatasetImportCommand {
  std::filesystem::path file;                 // an MCAP recording
  std::filesystem::path out;                  // the dataset folder to write (must not exist)
  std::optional<std::filesystem::path> team;  // team.yaml or a scenario
  std::vector<std::string> cameras;           // ID=sensor.yaml, or one sensor.yaml for all
  bool progress = false;
};

// `corral dataset import FILE --out DIR`: an MCAP recording into a dataset
// (ImportMcap); kExitRefused for bad input, with nothing written.
int RunDatasetImport(const DatasetImportCommand& command, std::ostream& out, std::ostream& err);

// The JSON line of one run (no newline): {"name", "seed", "success",
// "time_to_goal", "time", "steps", "closure_lost_steps", "false_claim_steps",
// "escaped", "closure_achieved", "time_to_closure", "min_margin",
// "max_contact_depth",
// "risky", "risks", "robots": [{"id", "model", "modes": {"Enclose",
// "MaintainClosure", "GoToGoal"}, "switches"}], "steps_per_s"}; times in
// seconds (null when not reached), margins and depths in metres.
std::string SimulationJson(const SimResult& result);
// The same as a few lines for a person: outcome, closure, modes per robot.
void PrintSimulation(const SimResult& result, std::ostream& out);
// The line of several trials: {"name", "trials", "first_seed", "successes",
// "success_rate", "time_to_goal": {"mean", "max"}, "closure_lost_steps"
// and "false_claim_steps": {"worst", "trials"}, "escapes", "min_margin",
// "max_contact_depth" (the deepest), "robots" (mean shares, mean switches),
// "steps_per_s"}.
std::string TrialsJson(const TrialsSummary& summary);

// The JSON line (docs/design.md, Formats) for one answered scene (no newline):
// {"name", "caged", "exact", "exact_interval", "robots": [{"id", "left",
// "right", "satisfied", "margin"}]}, robots in counter-clockwise order,
// margins in metres.
std::string ClosureJson(const Scene& scene, const SceneClosure& closure);

struct CalibrateCommand {
  std::string model = "omni";  // omni (unified + radtan) or ds (double sphere)
  // The unified model's distortion terms: select (by cross-validation),
  // all, radial, k1 or none (DistortionTerms).
  std::string distortion = "select";
  std::filesystem::path target;  // Kalibr target YAML
  std::vector<std::filesystem::path> images;
  std::filesystem::path out = "camchain.yaml";  // Kalibr camchain, written atomically
  // A robot's sensor.yaml whose model and calibration keys are replaced by
  // the fit's (SensorYamlWithCamera), atomically; T_BS and the rest kept.
  std::optional<std::filesystem::path> sensor;
  std::optional<std::filesystem::path> report;  // PNG: coverage, residuals, per-image RMS
  bool json = false;  // the JSON line (docs/design.md, Formats) on stdout; the summary to stderr
};

// `corral calibrate`: detects the target in every image ([k/N] on stderr),
// calibrates, prints the summary and writes the camchain (and report).
// kExitRefused for bad input (unknown model, bad target file, unreadable
// image, mixed image sizes), kExitFailure when the calibration fails (too
// few usable images, degenerate views) or a file cannot be written; nothing
// is written unless the calibration succeeded.
int RunCalibrate(const CalibrateCommand& command, std::ostream& out, std::ostream& err);

// The JSON line of `corral calibrate --json` (no newline): {"model",
// "rms_px", "images_used" (count), "images_rejected": [{"image", "reason"}],
// "intrinsics" (camchain order), "distortion", "stddev": {"intrinsics",
// "distortion"}, "distortion_terms" (the unified model's terms fitted, e.g.
// "k1 k2"; absent for double sphere)}; pixels. images[i] and rejections[i] ("" when used) per input
// image.
std::string CalibrationJson(const CalibrationResult& result, const std::vector<std::string>& images,
                            const std::vector<std::string>& rejections);

// The `corral` command line (CLI11): parses argv and runs the subcommand.
int RunMain(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace corral
