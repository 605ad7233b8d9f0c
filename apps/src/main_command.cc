// The `corral` command line: one Add function per CLI11 subcommand, whose
// Subcommand runs the matching RunX() on the options parsed.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "corral/apps/commands.h"
#include "tag_flags.h"

namespace corral {

namespace {

// A subcommand on the command line: its CLI11 app, and the run of the
// options it parsed into (the options are owned by the run).
struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int(std::ostream& out, std::ostream& err)> run;
};

// --method of closure and demo, bound to `name`.
void AddMethod(CLI::App* app, std::string* name) {
  app->add_option("--method", *name,
                  "Pair test for circular and polygonal robots: exact (C_OBJ overlap by Minkowski "
                  "sums) or virtual (the paper's Prop. 3, point robots at the closest points; "
                  "conservative)")
      ->check(CLI::IsMember({"exact", "virtual"}))
      ->capture_default_str();
}

// The pair test --method names (one AddMethod accepted).
PolygonMethod MethodNamed(const std::string& name) {
  return name == "virtual" ? PolygonMethod::kVirtualPoints : PolygonMethod::kExact;
}

// --size WxH of render and render-board into width and height [px]; false,
// with the reason on err, unless 16 <= W, H <= 8192.
bool ParseSize(const std::string& size, int* width, int* height, std::ostream& err) {
  if (std::sscanf(size.c_str(), "%dx%d", width, height) != 2 || *width < 16 || *height < 16 ||
      *width > 8192 || *height > 8192) {
    err << "--size: '" << size << "' is not WxH with 16 <= W, H <= 8192\n";
    return false;
  }
  return true;
}

// --domain, --loopback and --security of the DDS commands.
void AddNetworkFlags(CLI::App* app, uint32_t* domain, std::optional<std::string>* loopback_tag,
                     std::optional<std::filesystem::path>* security,
                     const std::string& security_help) {
  app->add_option("--domain", *domain, "DDS domain id")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app->add_option("--loopback", *loopback_tag,
                  "TAG: Cyclone on 127.0.0.1 only, seeing only nodes with this tag");
  app->add_option("--security", *security, security_help);
}

// `corral closure`.
Subcommand AddClosure(CLI::App* app) {
  auto closure = std::make_shared<ClosureCommand>();
  CLI::App* sub = app->add_subcommand(
      "closure",
      "Test object closure for every scene (YAML document) of FILE: the decentralized test of "
      "each robot and the exact oracle. Exit status 2 when a document was refused.");
  sub->add_option("FILE", closure->file, "Scene file (YAML, one or more documents)")->required();
  sub->add_flag("--json", closure->json,
                "One JSON line per document: name, caged, exact, exact_interval, "
                "robots[] (id, left, right, satisfied, margin [m])");
  sub->add_option("--plot", closure->plot,
                  "Write a figure OUT.png or OUT.svg (OUT-<k>.<ext> per document when "
                  "the file holds several)");
  sub->add_option("--plot-robot", closure->plot_robot,
                  "Robot id whose I_i / J_i the figure shows [default: the one closest "
                  "to losing closure]");
  auto method = std::make_shared<std::string>("exact");
  AddMethod(sub, method.get());
  return {sub, [closure, method](std::ostream& out, std::ostream& err) {
            closure->method = MethodNamed(*method);
            return RunClosure(*closure, out, err);
          }};
}

// `corral demo`.
Subcommand AddDemo(CLI::App* app) {
  auto demo = std::make_shared<DemoCommand>();
  CLI::App* sub = app->add_subcommand(
      "demo", "Run the closure test on the shipped example scenes and draw a figure of each.");
  sub->add_option("--examples", demo->examples,
                  "Folder of scene files *.yaml [default: the source tree's examples/]");
  sub->add_option("--out", demo->out_dir,
                  "Folder for the figures (PNG), made with its parents if absent; figures of "
                  "the same names in it are replaced")
      ->capture_default_str();
  auto method = std::make_shared<std::string>("exact");
  AddMethod(sub, method.get());
  return {sub, [demo, method](std::ostream& out, std::ostream& err) {
            demo->method = MethodNamed(*method);
            return RunDemo(*demo, out, err);
          }};
}

// `corral simulate`.
Subcommand AddSimulate(CLI::App* app) {
  auto simulate = std::make_shared<SimulateCommand>();
  CLI::App* sub = app->add_subcommand(
      "simulate",
      "Simulate every scenario (YAML document with a goal) of FILE in closed loop: Box2D "
      "physics, each robot's controller on noisy, delayed estimates, the exact oracle on ground "
      "truth every step. Exit status 2 when a document was refused.");
  sub->add_option("SCENARIO", simulate->file, "Scenario file (YAML, one or more documents)")
      ->required();
  sub->add_flag("--json", simulate->json,
                "One JSON line per document: success, time_to_goal [s], "
                "closure_lost_steps, false_claim_steps, escaped, min_margin [m], robots[], "
                "steps_per_s");
  sub->add_option("--seed", simulate->seed, "Seed of the first trial (trial k: seed + k)")
      ->capture_default_str();
  sub->add_option("--trials", simulate->trials,
                  "Runs per document, on consecutive seeds; reports rates and worst cases")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--plot", simulate->plot,
                  "Write the first trial's trajectories with C_OBJ snapshots, OUT.png or "
                  "OUT.svg (OUT-<k>.<ext> per document)");
  sub->add_option("--video", simulate->video,
                  "Write the first trial from above, robots coloured by mode, OUT.mp4 "
                  "(needs the ffmpeg executable)");
  sub->add_flag("--progress", simulate->progress,
                "Progress on stderr even when it is not a terminal");
  return {sub, [simulate](std::ostream& out, std::ostream& err) {
            return RunSimulate(*simulate, out, err);
          }};
}

// `corral calibrate`.
Subcommand AddCalibrate(CLI::App* app) {
  auto calibrate = std::make_shared<CalibrateCommand>();
  CLI::App* sub = app->add_subcommand(
      "calibrate",
      "Calibrate an omnidirectional or fisheye camera (unified/Mei, double sphere, "
      "Kannala-Brandt or EUCM model) from images of a checkerboard or AprilGrid; writes a Kalibr "
      "camchain. Exit status 2 for bad input, 1 when the "
      "calibration fails.");
  sub->add_option("IMAGES", calibrate->images, "Images of the target (all one size)")->required();
  sub->add_option("--model", calibrate->model,
                  "Camera model: omni, ds, kb (Kannala-Brandt, Kalibr's pinhole-equi) or eucm")
      ->capture_default_str();
  sub->add_option("--distortion", calibrate->distortion,
                  "The omni model's distortion terms: select (chosen by cross-validation over "
                  "the images), all (k1 k2 p1 p2), radial (k1 k2), k1 or none")
      ->capture_default_str();
  sub->add_option("--target", calibrate->target, "Kalibr target YAML (checkerboard)")->required();
  sub->add_option("--out", calibrate->out, "Kalibr camchain YAML to write")->capture_default_str();
  sub->add_option("--sensor", calibrate->sensor,
                  "Also write the fit (model, RMS [px], intrinsics' covariance) into "
                  "this existing sensor.yaml, keeping its T_BS and other keys");
  sub->add_option("--report", calibrate->report,
                  "Report PNG: corner coverage, residual vectors, per-image RMS [px]");
  sub->add_flag("--json", calibrate->json,
                "One JSON line: model, rms_px, images_used, images_rejected, "
                "intrinsics, distortion, stddev, distortion_terms (summary to stderr)");
  return {sub, [calibrate](std::ostream& out, std::ostream& err) {
            return RunCalibrate(*calibrate, out, err);
          }};
}

// `corral calibrate-extrinsics`.
Subcommand AddCalibrateExtrinsics(CLI::App* app) {
  auto extrinsics = std::make_shared<ExtrinsicsCommand>();
  CLI::App* sub = app->add_subcommand(
      "calibrate-extrinsics",
      "Estimate a down-looking camera's mount height and yaw on its robot from views of a "
      "target lying flat at known robot-frame poses; writes T_BS into the sensor.yaml.");
  sub->add_option("--camera", extrinsics->camera, "The robot's sensor.yaml (rewritten)")
      ->required();
  sub->add_option("--target", extrinsics->target, "Kalibr target YAML")->required();
  sub->add_option("--views", extrinsics->views,
                  "YAML: views: [{image: PATH, target_pose: [x [m], y [m], yaw "
                  "[rad]]}], paths relative to the file")
      ->required();
  sub->add_option("--height", extrinsics->initial_height, "Initial guess of the mount height [m]")
      ->capture_default_str();
  sub->add_flag("--json", extrinsics->json,
                "One JSON line: height, height_stddev [m], yaw, yaw_stddev [rad], "
                "rms_px, corners, views");
  return {sub, [extrinsics](std::ostream& out, std::ostream& err) {
            return RunCalibrateExtrinsics(*extrinsics, out, err);
          }};
}

// `corral render`.
Subcommand AddRender(CLI::App* app) {
  auto render = std::make_shared<RenderCommand>();
  auto size = std::make_shared<std::string>("640x480");
  CLI::App* sub = app->add_subcommand(
      "render",
      "Simulate SCENARIO in closed loop and render every robot's omnidirectional camera into a "
      "dataset DIR with ground truth and annotations.csv (exact tag-corner and collar pixels).");
  sub->add_option("SCENARIO", render->file, "Scenario file (one YAML document)")->required();
  sub->add_option("--out", render->out, "Dataset folder to create (never overwritten)")->required();
  sub->add_option("--fps", render->fps, "Rendered frames per second [Hz]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--duration", render->duration,
                  "Simulated time [s] (default: the "
                  "scenario's)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--size", *size, "Image size WxH [px]")->capture_default_str();
  sub->add_option("--supersampling", render->supersampling, "k x k rays per pixel")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  sub->add_option("--noise", render->noise_sigma, "Image noise sigma [grey levels]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--blur", render->blur_sigma, "Gaussian blur sigma [px]; 0 none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--vignetting", render->vignetting, "Brightness loss at the corners [0, 1)")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
  sub->add_option("--exposure", render->exposure, "Gain on every channel")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option(
         "--floor-jitter", render->floor_jitter,
         "Relative brightness jitter of the floor's cells (texture; 0 a plain checkerboard)")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  sub->add_option("--floor-cell", render->floor_cell, "The floor checkerboard's cell [m]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--seed", render->seed, "Seed of the simulation and the noise")
      ->capture_default_str();
  sub->add_flag("--progress", render->progress,
                "Progress on stderr even when it is not a terminal");
  sub->add_option("--renderer", render->renderer,
                  "ours, or povray: POV-Ray 3.7 (Debian's povray, run as a subprocess) through an "
                  "equidistant fisheye on the same mount, with an area light, a furnished room, "
                  "the robot's own body and mast; --noise, --blur and --vignetting (relative to "
                  "the image circle) are added after, --supersampling, --exposure and "
                  "--floor-jitter are ours only")
      ->check(CLI::IsMember({"ours", "povray"}))
      ->capture_default_str();
  sub->add_option("--fisheye-angle", render->fisheye_angle,
                  "povray: the lens's field of view across its image circle, whose "
                  "diameter is the image height [deg]")
      ->capture_default_str();
  sub->add_option("--calibration", render->calibration,
                  "povray: the camchain `corral calibrate` wrote (cam0), written as every "
                  "sensor.yaml; default the true lens (Kannala-Brandt, k1..k4 = 0)");
  sub->add_option("--threads", render->threads, "povray: render threads")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  return {sub, [render, size](std::ostream& out, std::ostream& err) {
            if (!ParseSize(*size, &render->width, &render->height, err)) return kExitRefused;
            return RunRender(*render, out, err);
          }};
}

// `corral render-board`.
Subcommand AddRenderBoard(CLI::App* app) {
  auto board = std::make_shared<RenderBoardCommand>();
  auto size = std::make_shared<std::string>("640x480");
  CLI::App* sub = app->add_subcommand(
      "render-board",
      "Render a checkerboard TARGET at --views poses in front of the POV-Ray fisheye lens of "
      "`corral render --renderer povray` into a new folder of PNGs (view_000.png, ...) with the "
      "true lens as true_camchain.yaml; `corral calibrate` takes the PNGs.");
  sub->add_option("TARGET", board->target, "Kalibr target YAML (checkerboard)")->required();
  sub->add_option("--out", board->out, "Folder to create (never overwritten)")->required();
  sub->add_option("--views", board->views, "Board poses")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub->add_option("--size", *size, "Image size WxH [px]")->capture_default_str();
  sub->add_option("--fisheye-angle", board->fisheye_angle,
                  "The lens's field of view across its image circle [deg]")
      ->capture_default_str();
  sub->add_option("--max-off-axis", board->max_off_axis,
                  "The farthest board centre from the optical axis [deg]")
      ->check(CLI::Range(0.0, 150.0))
      ->capture_default_str();
  sub->add_option("--noise", board->noise_sigma, "Image noise sigma [grey levels]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--blur", board->blur_sigma, "Gaussian blur sigma [px]; 0 none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--vignetting", board->vignetting,
                  "Brightness loss at the image circle's edge [0, 1)")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
  sub->add_option("--seed", board->seed, "Seed of the poses and the noise")->capture_default_str();
  sub->add_option("--threads", board->threads, "povray render threads")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  return {sub, [board, size](std::ostream& out, std::ostream& err) {
            if (!ParseSize(*size, &board->width, &board->height, err)) return kExitRefused;
            return RunRenderBoard(*board, out, err);
          }};
}

// `corral detect`.
Subcommand AddDetect(CLI::App* app) {
  auto detect = std::make_shared<DetectCommand>();
  CLI::App* sub = app->add_subcommand(
      "detect",
      "Find AprilTags (and with --team the robots' collars and the goal marker) in images of one "
      "camera: bearings in the camera frame, one line or JSON line per image.");
  sub->add_option("IMAGES", detect->images, "Images of the camera (its size)")->required();
  sub->add_option("--camera", detect->camera, "sensor.yaml or Kalibr camchain (cam0)")->required();
  sub->add_option("--team", detect->team,
                  "team.yaml: tag family, collar colours and bands, goal marker");
  sub->add_option("--robot", detect->robot,
                  "The camera's robot (its own collar is not looked for; its camera "
                  "mount when CAM has no T_BS)");
  sub->add_option("--family", detect->family,
                  "Tag family without --team, NAME[:BORDER]: tag36h11, tag25h9, tag16h5 (or "
                  "Kalibr's t36h11, t25h9, t16h5), and the black border's width in bits, 1 "
                  "(the AprilTag layout) or 2 (as Kalibr prints its aprilgrid), e.g. "
                  "t36h11:2")
      ->capture_default_str();
  AddTagFlags(sub, &detect->tags);
  sub->add_flag("--tracking", detect->tags.tracking,
                "The images are one camera's frames in order: search each around the "
                "last one's tags and collars (every 10th frame, and when one is lost, whole)");
  sub->add_flag("--json", detect->json,
                "One JSON line per image: image, tags (family, id, corners_px, bearings), "
                "collars (robot, center_px, bearing, range), goal");
  sub->add_option("--draw", detect->draw, "Write an overlay PNG per image into OUT_DIR");
  sub->add_option("--learn-colour", detect->learn_colour,
                  "X,Y,W,H: print the HSV range of the colour in this region of the one "
                  "image, for a collar's hsv: in team.yaml");
  return {sub,
          [detect](std::ostream& out, std::ostream& err) { return RunDetect(*detect, out, err); }};
}

// `corral replay`.
// --warm-seed, on replay and node alike.
constexpr const char* kWarmSeedHelp =
    "Seed each estimate from the previous one when every detection agrees with it, and search "
    "afresh only every 0.5 s when some do not (the search costs O(N^3) in the team's size N; for "
    "teams of more than 8 robots)";
// --no-tag-expect, on replay and node alike.
constexpr const char* kNoTagExpectHelp =
    "A frame that tracks no tag searches every view, not only around where the robot's estimate "
    "puts the object's tags (slower; a tag the estimate misplaces is found at once, not at the "
    "next whole search, within 10 frames)";

Subcommand AddReplay(CLI::App* app) {
  auto replay = std::make_shared<ReplayCommand>();
  CLI::App* sub = app->add_subcommand(
      "replay",
      "Run a recorded dataset (default: datasets/sample) through every robot's perception, "
      "multi-eyed stereo, closure test and controller (open loop), scored against ground truth.");
  sub->add_option("DATASET", replay->dataset,
                  "Dataset folder (docs/design.md, Formats), or an MCAP file that "
                  "`corral dataset export` wrote (imported on the fly)");
  sub->add_option("--robot", replay->robot, "Score this robot only (default: all)");
  sub->add_flag("--json", replay->json,
                "One JSON line per robot: robot, frames, position_err_cm, "
                "orientation_err_deg (median, p95), bound_coverage, closure_agreement, "
                "false_caged, fps; then {\"summary\": ...}");
  sub->add_option("--plot", replay->plot,
                  "PNG: the object's errors with the orientation bound, and closure "
                  "verdicts against the oracle, over time per robot");
  sub->add_option("--video", replay->video,
                  "OUT.mp4: each robot's camera with detections beside a top-down view of "
                  "its estimates (needs the ffmpeg executable; checked before the replay, "
                  "written whole or not at all)");
  sub->add_flag("--warm-seed", replay->warm_seed, kWarmSeedHelp);
  sub->add_option("--share-delay", replay->share_delay,
                  "Neighbours' detections reach a robot this late [s]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddTagFlags(sub, &replay->tags);
  sub->add_flag("!--no-tracking", replay->tags.tracking,
                "Search every frame whole for tags and collars, not only around the last "
                "frame's (same detections, slower)");
  sub->add_flag("!--no-tag-expect", replay->expect_tags, kNoTagExpectHelp);
  sub->add_option("--prefetch", replay->prefetch,
                  "Decode this many frames ahead on a second thread [frames]; 0: decode on the "
                  "replay's own thread (one core)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--progress", replay->progress,
                "Progress on stderr even when it is not a terminal");
  return {sub,
          [replay](std::ostream& out, std::ostream& err) { return RunReplay(*replay, out, err); }};
}

// `corral node`.
Subcommand AddNode(CLI::App* app) {
  auto node = std::make_shared<NodeCommand>();
  CLI::App* sub = app->add_subcommand(
      "node",
      "Run one robot on a DDS network: its camera through its own detectors, its observations "
      "published and its neighbours' received, its own estimator and controller.");
  sub->add_option("--id", node->id, "The robot's id")->required();
  sub->add_option("--camera", node->camera,
                  "dataset:DIR (the robot's recording in DIR), sim / sim:WIDTHxHEIGHT (default "
                  "640x480): rendered from the truth `corral world` publishes, v4l2:DEVICE "
                  "(a live camera, e.g. v4l2:/dev/video0) or ros2:TOPIC (a ROS 2 camera "
                  "driver's sensor_msgs/Image topic, e.g. ros2:/robot3/image_raw; "
                  "CompressedImage png/jpeg when TOPIC ends in /compressed)")
      ->required();
  sub->add_option("--team", node->team,
                  "team.yaml or the scenario (default: the dataset's; required with sim, "
                  "v4l2 and ros2)");
  sub->add_option("--sensor", node->sensor,
                  "v4l2, ros2: the camera's sensor.yaml (its calibration, T_BS and rate)");
  sub->add_flag("--ros2", node->ros2,
                "Also publish for ROS 2: the command as geometry_msgs/Twist on NS/cmd_vel, "
                "the estimates as PoseWithCovarianceStamped on NS/object/pose and "
                "NS/robot<J>/pose, the status as DiagnosticArray on /diagnostics");
  sub->add_option("--ros-namespace", node->ros_namespace,
                  "NS: the ROS 2 namespace of --ros2's topics and frame ids (default /robot<ID>)");
  sub->add_option("--odom", node->odom,
                  "TOPIC: a ROS 2 nav_msgs/Odometry topic whose twist (the robot's body "
                  "velocity) enters the estimator's motion model");
  AddNetworkFlags(sub, &node->domain, &node->loopback_tag, &node->security,
                  "DIR: DDS Security on, with robot<ID>'s credentials from DIR (corral keys)");
  sub->add_option("--start-ns", node->start_ns,
                  "Wall-clock start, ns since the Unix epoch, the same for every node");
  sub->add_option("--speed", node->speed, "Dataset seconds per second")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  sub->add_option("--world-timeout", node->world_timeout,
                  "sim: stop after this long without a new world truth; ros2: without an "
                  "image (an error before the first) [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--tag-search-lag", node->tag_search_lag,
                  "The whole tag searches on a worker thread, their tags tracked this many "
                  "frames after the frame they search; 0: in the frame, which then waits "
                  "[frames]")
      ->check(CLI::Range(0, 10))
      ->capture_default_str();
  AddTagFlags(sub, &node->tags);
  sub->add_flag("!--no-tag-expect", node->expect_tags, kNoTagExpectHelp);
  sub->add_flag("--warm-seed", node->warm_seed, kWarmSeedHelp);
  sub->add_option("--share-delay", node->share_delay,
                  "Use a neighbour's detections only from this long after their stamp, as "
                  "`corral replay --share-delay` does [s]")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  sub->add_option("--fault-drop", node->fault_drop,
                  "Testing: never send this fraction of own observations")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--fault-delay", node->fault_delay_ms,
                  "Testing: send own observations this late [ms]")
      ->check(CLI::Range(0.0, 10000.0));
  sub->add_option("--trace", node->trace,
                  "FILE: one JSON line per control step: t, mode, u, closure, the "
                  "constraints g_left/g_right and vouched_left/vouched_right [m], goal, "
                  "object, neighbours, and with --camera sim the truth");
  sub->add_flag("--json", node->json,
                "A summary JSON line at the end: robot, frames, published, received, "
                "dropped, neighbours, object_frames, errors, frame_to_command_ms, stages_ms, "
                "whole_tag_searches, seed_searches, lost, blocked, stopped_for_lost, goal, modes, "
                "stopped");
  return {sub, [node](std::ostream& out, std::ostream& err) { return RunNode(*node, out, err); }};
}

// `corral world`.
Subcommand AddWorld(CLI::App* app) {
  auto world = std::make_shared<WorldCommand>();
  CLI::App* sub = app->add_subcommand(
      "world",
      "Run a scenario's simulator as a DDS participant: it publishes the world's truth each "
      "control step, waits for every robot's command (one `corral node --camera sim` per "
      "robot), applies them, and prints the run as `corral simulate` does.");
  sub->add_option("SCENARIO", world->file, "Scenario file (one document)")->required();
  AddNetworkFlags(sub, &world->domain, &world->loopback_tag, &world->security,
                  "DIR: DDS Security on, with the world's credentials from DIR (corral keys)");
  sub->add_option("--seed", world->seed, "Random seed")->capture_default_str();
  sub->add_option("--duration", world->duration, "Override the scenario's duration [s]")
      ->check(CLI::PositiveNumber);
  sub->add_option("--join-timeout", world->join_timeout,
                  "Wait this long for every robot's first command [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--step-timeout", world->step_timeout,
                  "Wait this long for a robot's command each step; then it stands still [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_flag("--real-time", world->real_time,
                "At most one simulated second per second (for people watching)");
  sub->add_option("--plot", world->plot, "Trajectories figure, .png or .svg");
  sub->add_flag("--json", world->json, "The JSON line of `corral simulate` at the end");
  sub->add_flag("--progress", world->progress, "Progress on stderr even when it is not a terminal");
  return {sub,
          [world](std::ostream& out, std::ostream& err) { return RunWorld(*world, out, err); }};
}

// `corral record`.
Subcommand AddRecord(CLI::App* app) {
  auto record = std::make_shared<RecordCommand>();
  CLI::App* sub = app->add_subcommand(
      "record",
      "Record a run heard on a DDS network into a dataset `corral replay` reads: every robot's "
      "camera (simulated: rendered from every world truth as its node renders it, with ground "
      "truth; network: the frames the nodes send while a recorder listens) and every topic as "
      "CSV. Written at once when the world's run ends, the team falls silent, --duration "
      "passes or on SIGINT.");
  sub->add_option("DIR", record->out, "The dataset folder to write (must not exist)")->required();
  sub->add_option("--team", record->team, "The team file or scenario of the run")->required();
  sub->add_option("--camera", record->camera,
                  "sim or sim:WIDTHxHEIGHT, as the nodes'; or network: the frames live nodes send")
      ->capture_default_str();
  AddNetworkFlags(sub, &record->domain, &record->loopback_tag, &record->security,
                  "DDS Security credentials from `corral keys` (the monitor's identity)");
  sub->add_option("--duration", record->duration, "Stop after this long [s]")
      ->check(CLI::PositiveNumber);
  sub->add_option("--world-timeout", record->world_timeout,
                  "Stop after this long without a new world truth (network: frame) [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--mcap", record->mcap,
                  "FILE.mcap: also the finished dataset as MCAP, as `corral dataset "
                  "export` writes it (must not exist)");
  sub->add_flag("--progress", record->progress,
                "Progress on stderr even when it is not a terminal");
  return {sub,
          [record](std::ostream& out, std::ostream& err) { return RunRecord(*record, out, err); }};
}

// `corral monitor`.
Subcommand AddMonitor(CLI::App* app) {
  auto monitor = std::make_shared<MonitorCommand>();
  CLI::App* sub = app->add_subcommand(
      "monitor",
      "Watch a team on a DDS network: each robot's mode, closure, margins, observation rate, "
      "and robots lost.");
  AddNetworkFlags(sub, &monitor->domain, &monitor->loopback_tag, &monitor->security,
                  "DIR: DDS Security on, with the monitor credentials from DIR (corral keys)");
  sub->add_option("--duration", monitor->duration, "Stop after this long [s]")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--json", monitor->json,
                "At the end, one JSON line per robot: robot, observations, statuses, "
                "obs_rate_hz, mode, closure, lost");
  return {sub, [monitor](std::ostream& out, std::ostream& err) {
            return RunMonitor(*monitor, out, err);
          }};
}

// `corral keys`.
Subcommand AddKeys(CLI::App* app) {
  auto keys = std::make_shared<KeysCommand>();
  CLI::App* sub = app->add_subcommand(
      "keys",
      "Make a team's DDS Security credentials in DIR: a team CA, a certificate and key per robot "
      "of TEAM (publishing its own topics), one for `corral world` (the only one that may publish "
      "the world's truth) and a subscribe-only monitor, governance and permissions signed by the "
      "CA, covering the corral/* topics on domains 0-230. Exit status 2 for a bad team file or an "
      "existing DIR.");
  sub->add_option("TEAM", keys->team, "Team or scenario file (YAML): its robots' ids")->required();
  sub->add_option("--out", keys->out, "Credentials folder to create")->required();
  sub->add_option("--days", keys->days, "Validity of certificates and permissions [days]")
      ->check(CLI::Range(1, 36500))
      ->capture_default_str();
  sub->add_flag("--force", keys->force, "Replace an existing DIR");
  return {sub, [keys](std::ostream& out, std::ostream& err) { return RunKeys(*keys, out, err); }};
}

// `corral dataset check|info|export|import`: one Subcommand per leaf.
std::vector<Subcommand> AddDataset(CLI::App* app) {
  auto dataset = std::make_shared<DatasetCommand>();
  CLI::App* dataset_app = app->add_subcommand(
      "dataset", "Validate, summarize, export or import a dataset (docs/design.md, Formats).");
  dataset_app->require_subcommand(1, 1);
  CLI::App* check_app = dataset_app->add_subcommand(
      "check",
      "Check every file of DIR: team.yaml, each robot's sensor.yaml, data.csv and frames, "
      "groundtruth.csv. Each problem on stderr as FILE:LINE: MESSAGE; exit status 1 when any.");
  CLI::App* info_app = dataset_app->add_subcommand(
      "info", "Summarize DIR: robots, duration [s], frame rates [Hz], gaps, cameras.");
  for (CLI::App* sub : {check_app, info_app}) {
    sub->add_option("DIR", dataset->dir, "Dataset folder")->required();
    sub->add_flag("--json", dataset->json, "One JSON line instead of text");
  }
  auto dataset_export = std::make_shared<DatasetExportCommand>();
  CLI::App* export_app = dataset_app->add_subcommand(
      "export",
      "Write DIR as an MCAP file (rosbag2's storage, profile ros2, ros2msg schemas, cdr "
      "messages) that Foxglove and `ros2 bag` open: per robot /robot<ID>/image_raw/compressed "
      "(the PNG frames unchanged) and /robot<ID>/camera_info, ground truth on "
      "/groundtruth/<entity> (PoseStamped), team.yaml and the sensors as attachments. Written "
      "atomically; exit status 2 for an unusable DIR or an existing FILE.");
  export_app->add_option("DIR", dataset_export->dir, "Dataset folder")->required();
  export_app->add_option("--mcap", dataset_export->mcap, "MCAP file to write (must not exist)")
      ->required();
  export_app->add_flag("--progress", dataset_export->progress,
                       "Progress on stderr even when it is not a terminal");
  auto dataset_import = std::make_shared<DatasetImportCommand>();
  CLI::App* import_app = dataset_app->add_subcommand(
      "import",
      "Turn an MCAP recording (rosbag2's, or an export's) into a dataset: one image topic per "
      "robot, /robot<ID>/image_raw (Image mono8, rgb8, bgr8) or /robot<ID>/image_raw/compressed "
      "(png, jpeg), optional /groundtruth/<entity> PoseStamped. An export's file needs no "
      "--team or --camera. Exit status 2 for bad input, with nothing written.");
  import_app->add_option("FILE", dataset_import->file, "MCAP file")->required();
  import_app->add_option("--out", dataset_import->out, "Dataset folder to write (must not exist)")
      ->required();
  import_app->add_option("--team", dataset_import->team,
                         "Team file or scenario (default: the file's corral/team.yaml)");
  import_app->add_option(
      "--camera", dataset_import->cameras,
      "ID=sensor.yaml for robot ID, or one sensor.yaml for every robot "
      "(default: the file's sensors, else a pinhole camera_info on the team file's "
      "camera mount)");
  import_app->add_flag("--progress", dataset_import->progress,
                       "Progress on stderr even when it is not a terminal");
  return {{check_app, [dataset](std::ostream& out,
                                std::ostream& err) { return RunDatasetCheck(*dataset, out, err); }},
          {info_app, [dataset](std::ostream& out,
                               std::ostream& err) { return RunDatasetInfo(*dataset, out, err); }},
          {export_app,
           [dataset_export](std::ostream& out, std::ostream& err) {
             return RunDatasetExport(*dataset_export, out, err);
           }},
          {import_app, [dataset_import](std::ostream& out, std::ostream& err) {
             return RunDatasetImport(*dataset_import, out, err);
           }}};
}

}  // namespace

int RunMain(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Corral: decentralized multi-robot manipulation via caging (object closure).",
               "corral"};
  app.set_version_flag("--version", std::string("corral ") + CORRAL_VERSION);
  app.require_subcommand(1, 1);
  std::vector<Subcommand> subcommands = {AddClosure(&app),
                                         AddDemo(&app),
                                         AddSimulate(&app),
                                         AddCalibrate(&app),
                                         AddCalibrateExtrinsics(&app),
                                         AddRender(&app),
                                         AddRenderBoard(&app),
                                         AddDetect(&app),
                                         AddReplay(&app),
                                         AddNode(&app),
                                         AddWorld(&app),
                                         AddRecord(&app),
                                         AddMonitor(&app),
                                         AddKeys(&app)};
  for (Subcommand& s : AddDataset(&app)) subcommands.push_back(std::move(s));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err);
  }
  for (const Subcommand& s : subcommands) {
    if (s.app->parsed()) return s.run(out, err);
  }
  return kExitFailure;  // require_subcommand(1, 1) makes CLI11 refuse first
}

}  // namespace corral
