// `corral render`: a closed-loop simulation rendered through every robot's
// omnidirectional camera into a recorded dataset with exact annotations, by
// our renderer or by POV-Ray; `corral render-board`: calibration views
// through the POV-Ray lens.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "corral/apps/commands.h"
#include "corral/calib/target.h"
#include "corral/datasets/dataset.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "corral/sim/povray.h"
#include "corral/sim/renderer.h"
#include "corral/sim/world.h"
#include "scenario_file.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

// A temporary folder, removed with everything in it when the owner goes.
class TempDir {
 public:
  static std::optional<TempDir> Create(const fs::path& parent, const std::string& stem,
                                       std::string* error) {
    std::string pattern = (parent / (stem + "-XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      *error = pattern + ": cannot create a temporary folder";
      return std::nullopt;
    }
    return TempDir(pattern);
  }
  TempDir(TempDir&& o) noexcept : path_(std::move(o.path_)) { o.path_.clear(); }
  TempDir& operator=(TempDir&& o) noexcept {
    std::swap(path_, o.path_);
    return *this;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  // Renames the folder to `to` and leaves it there.
  bool Keep(const fs::path& to, std::string* error) {
    std::error_code ec;
    fs::rename(path_, to, ec);
    if (ec) {
      *error = to.string() + ": " + ec.message();
      return false;
    }
    path_.clear();
    return true;
  }

 private:
  explicit TempDir(fs::path path) : path_(std::move(path)) {}
  fs::path path_;
};

// The sensor.yaml model keys of a camera (docs/design.md, Formats).
CameraSensor SensorOf(const Camera& camera) {
  CameraSensor s;
  const Eigen::VectorXd p = camera.Params();
  const std::string_view model = camera.ModelName();
  s.camera_model = model == "kb" ? "pinhole" : std::string(model);
  s.distortion_model = model == "kb"                           ? "equidistant"
                       : model == "omni" || model == "pinhole" ? "radtan"
                                                               : "none";
  const int n = IntrinsicsCount(s.camera_model);
  for (int i = 0; i < p.size(); ++i) {
    (i < n ? s.intrinsics : s.distortion_coefficients).push_back(p[i]);
  }
  s.width = camera.width;
  s.height = camera.height;
  return s;
}

// Robot `id`'s view through POV-Ray with the tag corners and collars that the
// true lens sees: each corner's exact projection where the corner's face is
// front-facing and the ray to it meets nothing of the team's world nearer
// (the room's furniture, which stands at the walls, is not in that world);
// each collar's mid-band axis point where its ray first meets that collar.
struct PovrayRig {
  fs::path povray;
  PovFisheye lens;
  PovStyle style;
  LensEffects effects;
  int threads = 1;
  std::string tag_family;
  Camera truth;
  Renderer caster;

  bool Render(const RenderWorld& world, int id, uint64_t seed, const fs::path& work,
              RenderedFrame* frame, std::string* error) const {
    if (!RenderPov(povray, PovRobotScene(world, id, lens, style, tag_family), lens, style, work,
                   threads, &frame->image, error)) {
      return false;
    }
    ApplyLensEffects(lens, effects, seed, &frame->image);
    const RenderRobot& me = *std::find_if(world.robots.begin(), world.robots.end(),
                                          [&](auto& r) { return r.id == id; });
    const Eigen::Isometry3d world_from_camera =
        Eigen::Translation3d(me.world_from_robot.t.x(), me.world_from_robot.t.y(), 0) *
        Eigen::AngleAxisd(me.world_from_robot.theta, Eigen::Vector3d::UnitZ()) *
        me.robot_from_camera;
    const Eigen::Vector3d eye = world_from_camera.translation();
    const auto visible = [&](const Eigen::Vector3d& p, Eigen::Vector2d* px) {
      if (!truth.Project(world_from_camera.inverse() * p, px)) return false;
      if (px->x() < 0 || px->y() < 0 || px->x() > lens.width - 1 || px->y() > lens.height - 1) {
        return false;
      }
      const Eigen::Vector3d d = p - eye;
      const auto hit = caster.CastRay(world, eye, d.normalized(), id);
      return !hit || hit->t > d.norm() - 1e-4;
    };
    frame->tag_corners.clear();
    frame->collars.clear();
    if (world.object) {
      const ConvexPolygon poly = world.object->polygon.Transformed(world.object->world_from_object);
      for (const TagCorner& c : ObjectTagCorners(*world.object)) {
        const Vec2 e = poly.Edge(c.face);
        const Eigen::Vector3d normal(e.y(), -e.x(), 0);
        Eigen::Vector2d px;
        if (normal.dot(eye - c.point_in_world) > 0 && visible(c.point_in_world, &px)) {
          frame->tag_corners.push_back({c, px});
        }
      }
    }
    for (const RenderRobot& r : world.robots) {
      if (r.id == id) continue;
      const Eigen::Vector3d p(r.world_from_robot.t.x(), r.world_from_robot.t.y(),
                              (r.collar_z0 + r.collar_z1) / 2);
      Eigen::Vector2d px;
      if (!truth.Project(world_from_camera.inverse() * p, &px)) continue;
      const auto hit = caster.CastRay(world, eye, (p - eye).normalized(), id);
      if (hit && hit->kind == RayHit::Kind::kRobot && hit->id == r.id && hit->collar) {
        frame->collars.push_back({r.id, p, px, 1});
      }
    }
    return true;
  }
};

// The POV-Ray rig of `corral render --renderer povray` for `scenario`, and
// the lens its sensor.yaml files give (--calibration's, else the true one);
// the exit status when it cannot be made, else nothing.
std::optional<int> MakePovrayRig(const RenderCommand& command, const Scenario& scenario,
                                 const Team& team, std::optional<PovrayRig>* rig,
                                 std::optional<Camera>* calibrated, std::ostream& err) {
  std::string error;
  const PovFisheye lens{command.width, command.height, command.fisheye_angle};
  if (!lens.IsValid(&error)) {
    err << "--fisheye-angle: " << error << "\n";
    return kExitRefused;
  }
  if (!command.calibration.empty()) {
    std::vector<NamedCamera> cameras;
    if (!LoadCamchain(command.calibration, &cameras, &error)) {
      err << error << "\n";
      return kExitRefused;
    }
    const Camera& c = cameras.front().camera;
    if (c.width != command.width || c.height != command.height) {
      err << command.calibration.string() << ": " << cameras.front().name << ": resolution "
          << c.width << "x" << c.height << " is not the rendered " << command.width << "x"
          << command.height << "\n";
      return kExitRefused;
    }
    *calibrated = c;
  }
  const auto found = FindPovray(&error);
  if (!found) {
    err << error << "\n";
    return kExitFailure;
  }
  std::vector<Vec2> points;
  for (const Robot& r : scenario.scene.robots) points.push_back(r.pose.t);
  points.push_back(scenario.scene.object_pose.t);
  if (scenario.scene.goal) points.push_back(*scenario.scene.goal);
  RenderOptions cast;
  cast.supersampling = 1;
  cast.tag_family = team.object.tags.family;
  const Camera truth = PovFisheyeCamera(lens);
  rig->emplace(PovrayRig{*found, lens, RoomAround(points, 2.0, team.robots.front().collar.colour),
                         LensEffects{command.vignetting, command.blur_sigma, command.noise_sigma},
                         command.threads, cast.tag_family, truth,
                         Renderer(MakeRenderCamera(truth), cast)});
  return std::nullopt;
}

// Our renderer's options and floor from the command; false with the reason
// on err.
bool MakeRenderOptions(const RenderCommand& command, const Team& team, RenderOptions* options,
                       RenderFloor* floor, std::ostream& err) {
  options->supersampling = command.supersampling;
  options->noise_sigma = command.noise_sigma;
  options->blur_sigma = command.blur_sigma;
  options->vignetting = command.vignetting;
  options->exposure = command.exposure;
  options->tag_family = team.object.tags.family;
  floor->jitter = command.floor_jitter;
  floor->cell = command.floor_cell;
  std::string error;
  if (!options->IsValid(&error)) {
    err << "render options: " << error << "\n";
    return false;
  }
  return true;
}

// Each robot's sensor.yaml: the down-looking mount at --fps, with `lens`'s
// model when given (POV-Ray).
bool AddRobots(const Team& team, const Camera& camera, double fps, const Camera* lens,
               DatasetWriter* writer, std::string* error) {
  for (const RobotLook& look : team.robots) {
    CameraSensor sensor = DownLookingSensor(camera, look, fps);
    if (lens) {
      const CameraSensor model = SensorOf(*lens);
      sensor.camera_model = model.camera_model;
      sensor.intrinsics = model.intrinsics;
      sensor.distortion_model = model.distortion_model;
      sensor.distortion_coefficients = model.distortion_coefficients;
    }
    if (!writer->AddRobot(look.id, sensor, error)) return false;
  }
  return true;
}

// One rendered instant per 1 / fps: the indices of the recorded control
// steps nearest each, without repeats.
std::vector<size_t> PickFrames(const SimResult& run, double fps) {
  std::vector<size_t> picks;
  for (int k = 0;; ++k) {
    const double t = k / fps;
    if (run.frames.empty() || t > run.frames.back().t + 1e-9) break;
    size_t best = 0;
    for (size_t i = 0; i < run.frames.size(); ++i) {
      if (std::abs(run.frames[i].t - t) < std::abs(run.frames[best].t - t)) best = i;
    }
    if (picks.empty() || best != picks.back()) picks.push_back(best);
  }
  return picks;
}

// annotations.csv's rows of robot id's view at `stamp`.
std::string AnnotationRows(Nanoseconds stamp, int id, const RenderedFrame& view) {
  std::string rows;
  const std::string head = std::to_string(stamp.count()) + "," + std::to_string(id) + ",";
  for (const TagCornerAnnotation& a : view.tag_corners) {
    rows += head + "tag," + std::to_string(a.corner.tag_id) + "," +
            std::to_string(a.corner.corner) + "," + Number(a.px.x()) + "," + Number(a.px.y()) +
            "\n";
  }
  for (const CollarAnnotation& a : view.collars) {
    rows += head + "collar," + std::to_string(a.robot_id) + ",-1," + Number(a.px.x()) + "," +
            Number(a.px.y()) + "\n";
  }
  return rows;
}

}  // namespace

int RunRender(const RenderCommand& command, std::ostream& out, std::ostream& err) {
  std::optional<Scenario> scenario = LoadOneScenario(command.file, "render", err);
  if (!scenario) return kExitRefused;
  const Team team = *LoadTeams(command.file)[0].team;  // the scenario parsed, so does the team
  if (!TaggedPolygon(team)) {
    err << command.file.string()
        << ": object: render needs an object with a body (a polygon or a circle)\n";
    return kExitRefused;
  }
  if (command.duration) scenario->duration = *command.duration;
  const Camera camera = DownLookingOmniCamera(command.width, command.height);
  RenderOptions options;
  RenderFloor floor;
  if (!MakeRenderOptions(command, team, &options, &floor, err)) return kExitRefused;
  std::string error;
  const bool povray = command.renderer == "povray";
  if (!povray && command.renderer != "ours") {
    err << "--renderer: '" << command.renderer << "' is not ours or povray\n";
    return kExitRefused;
  }
  std::optional<PovrayRig> rig;
  std::optional<TempDir> work;
  std::optional<Camera> calibrated;
  if (povray) {
    if (const auto status = MakePovrayRig(command, *scenario, team, &rig, &calibrated, err)) {
      return *status;
    }
    work = TempDir::Create(fs::temp_directory_path(), "corral-povray", &error);
    if (!work) {
      err << error << "\n";
      return kExitFailure;
    }
  }
  auto writer = DatasetWriter::Create(command.out, TeamYaml(team), &error);
  if (!writer) {
    err << error << "\n";
    return kExitFailure;
  }
  SimOptions sim;
  sim.record = true;
  sim.oracle = false;  // ground truth is what the dataset records
  const SimResult run = Simulate(*scenario, command.seed, sim);
  const Renderer renderer(MakeRenderCamera(povray ? rig->truth : camera), options);
  const Camera* lens = !povray ? nullptr : calibrated ? &*calibrated : &rig->truth;
  if (!AddRobots(team, camera, command.fps, lens, &*writer, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  const std::vector<size_t> picks = PickFrames(run, command.fps);
  std::string annotations = "#timestamp [ns],robot,kind,target,corner,u,v\n";
  const bool tty = ::isatty(STDERR_FILENO);
  for (size_t k = 0; k < picks.size(); ++k) {
    const Frame& f = run.frames[picks[k]];
    // Control steps accumulate float rounding (4.0999999999 s); a camera
    // stamps to the microsecond.
    const Nanoseconds stamp(std::llround(f.t * 1e6) * 1000);
    std::map<int, Pose2> robots;
    for (size_t i = 0; i < team.robots.size(); ++i) robots[team.robots[i].id] = f.robots[i];
    const RenderWorld world = TeamRenderWorld(team, floor, f.object, robots);
    if (!renderer.WorldValid(world, &error)) {
      err << command.file.string() << ": cannot be rendered: " << error << "\n";
      return kExitRefused;
    }
    writer->AddGroundTruth({stamp, "object", f.object});
    for (size_t i = 0; i < scenario->scene.robots.size(); ++i) {
      const int id = scenario->scene.robots[i].id;
      writer->AddGroundTruth({stamp, "robot" + std::to_string(id), f.robots[i]});
      const uint64_t noise_seed = command.seed * 1000003 + k * 101 + i;
      RenderedFrame view;
      if (povray) {
        if (!rig->Render(world, id, noise_seed, work->path(), &view, &error)) {
          err << error << "\n";
          return kExitFailure;
        }
        err << "[" << (k + 1) << "/" << picks.size() << "] t = " << Number(f.t) << " s robot " << id
            << " (povray)\n";
      } else {
        view = renderer.RenderRobotView(world, id, noise_seed);
      }
      if (!writer->AddFrame(id, stamp, view.image, &error)) {
        err << error << "\n";
        return kExitFailure;
      }
      annotations += AnnotationRows(stamp, id, view);
    }
    if (!povray && (tty || command.progress)) {
      err << "\r[" << (k + 1) << "/" << picks.size() << "] t = " << Number(f.t) << " s"
          << (k + 1 == picks.size() ? "\n" : "") << std::flush;
    }
  }
  if (!writer->AddTextFile("annotations.csv", annotations, &error) || !writer->Finish(&error)) {
    err << error << "\n";
    return kExitFailure;
  }
  out << command.out.string() << ": " << picks.size() << " instants x "
      << scenario->scene.robots.size() << " robots, " << Number(run.time) << " s simulated\n";
  return kExitOk;
}

int RunRenderBoard(const RenderBoardCommand& command, std::ostream& out, std::ostream& err) {
  std::string error;
  CalibrationTarget target;
  if (!LoadTarget(command.target, &target, &error)) {
    err << error << "\n";
    return kExitRefused;
  }
  if (target.type != CalibrationTarget::Type::kCheckerboard) {
    err << command.target.string() << ": target_type: render-board draws checkerboards\n";
    return kExitRefused;
  }
  const PovFisheye lens{command.width, command.height, command.fisheye_angle};
  if (!lens.IsValid(&error)) {
    err << error << "\n";
    return kExitRefused;
  }
  std::error_code ec;
  if (fs::exists(command.out, ec)) {
    err << command.out.string() << ": exists (render-board never overwrites)\n";
    return kExitRefused;
  }
  const std::vector<Eigen::Isometry3d> poses =
      TargetViewPoses(target, lens, command.views, command.seed, command.max_off_axis);
  if (static_cast<int>(poses.size()) < command.views) {
    err << command.target.string() << ": only " << poses.size() << " of " << command.views
        << " board poses keep every corner inside the lens's image; a smaller board or a wider "
           "lens\n";
    return kExitRefused;
  }
  const auto povray = FindPovray(&error);
  if (!povray) {
    err << error << "\n";
    return kExitFailure;
  }
  const fs::path parent = command.out.parent_path().empty() ? "." : command.out.parent_path();
  std::string stem = command.out.filename().string();
  stem.insert(stem.begin(), '.');  // hidden until complete
  auto staging = TempDir::Create(parent, stem, &error);
  if (!staging) {
    err << error << "\n";
    return kExitFailure;
  }
  auto work = TempDir::Create(fs::temp_directory_path(), "corral-povray", &error);
  if (!work) {
    err << error << "\n";
    return kExitFailure;
  }
  PovStyle style;
  const LensEffects effects{command.vignetting, command.blur_sigma, command.noise_sigma};
  for (size_t k = 0; k < poses.size(); ++k) {
    cv::Mat image;
    if (!RenderPov(*povray, PovTargetScene(target, poses[k], lens, style), lens, style,
                   work->path(), command.threads, &image, &error)) {
      err << error << "\n";
      return kExitFailure;
    }
    ApplyLensEffects(lens, effects, command.seed * 7919 + k, &image);
    char name[32];
    std::snprintf(name, sizeof(name), "view_%03zu.png", k);
    if (!cv::imwrite((staging->path() / name).string(), image)) {
      err << (staging->path() / name).string() << ": cannot be written\n";
      return kExitFailure;
    }
    err << "[" << (k + 1) << "/" << poses.size() << "] " << name << "\n";
  }
  if (!SaveCamchain(staging->path() / "true_camchain.yaml", {{"cam0", PovFisheyeCamera(lens)}},
                    &error) ||
      !staging->Keep(command.out, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  out << command.out.string() << ": " << poses.size() << " views of " << command.target.string()
      << " through a " << Number(command.fisheye_angle) << " deg equidistant fisheye\n";
  return kExitOk;
}

}  // namespace corral
