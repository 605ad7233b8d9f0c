// Scenario files for `corral simulate` (docs/design.md, Formats): a scene with a goal,
// plus the controller, robot models, sensing noise, physics and an optional
// adversary, every one of them with a default.
#pragma once

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "corral/control/controller.h"
#include "corral/scene/scene.h"

namespace corral {

// How a robot's base turns u_i into motion (robots[].model).
struct RobotModel {
  enum class Kind { kHolonomic, kUnicycle };
  Kind kind = Kind::kHolonomic;  // holonomic: q_dot = u (Section 4)
  // Unicycles use all of them; holonomic robots only max_speed and max_accel
  // (defaults: unlimited, the paper's q_dot = u).
  UnicycleLimits limits;
};

const char* ToString(RobotModel::Kind kind);

// What each robot's sensing adds to the truth (noise:). The default is ideal
// sensing: no noise, no latency, the orientation measured every control step.
struct SensingNoise {
  double position_sigma = 0.0;    // per axis, robots' and object's positions [m]
  double theta_sigma = 0.0;       // object (and robot) orientation [rad]
  double latency = 0.0;           // every estimate describes the world this long ago [s]
  double orientation_rate = 0.0;  // object orientation updates [Hz]; 0: every control step
  // Robots farther than this [m] are not seen (a decentralized team's local
  // view); the default sees the whole team.
  double range = std::numeric_limits<double>::infinity();
  // The live pipeline's visibility (occlusion: true): robot i estimates robot
  // k only while a chain of robots that see each other links them (each
  // robot shares what it sees), a sight line from a camera to a collar being
  // blocked by the object's prism or another robot's. The heights are the
  // team file's defaults [m].
  bool occlusion = false;
  double camera_height = 0.45;
  double collar_height = 0.185;
  double object_height = 0.2;
  double robot_height = 0.3;
  // Each control step each sight line is missed with this probability (a
  // detector's dropout).
  double dropout = 0.0;
  // The goal marker is seen by a robot within goal_range [m] whose sight line
  // to it clears the object and the robots; a robot knows the goal from the
  // first sighting by a robot linked to it (shared sightings, carried through
  // its own motion) and until then holds (u_T = 0). Infinity: always known.
  double goal_range = std::numeric_limits<double>::infinity();
  // Until it knows the goal from a sighting, a robot places the scenario's
  // goal, read relative to the object's start pose, through its first
  // estimate of the object (`corral node`'s goal_from_team_file), so the goal
  // it carries toward is off by that estimate's error; false: it holds.
  bool goal_from_team_file = false;
  // False: a robot knows the goal from its own sightings alone, as in a
  // team that shares none.
  bool goal_shared = true;
  // A constant error of each robot's estimate of each other robot, drawn once
  // per run and ordered pair, this sigma per axis [m].
  double bias_sigma = 0.0;
};

// An object that drives itself (adversary:, the paper's Extension 5): toward
// the widest angular gap between the robots and away from the nearest ones.
struct AdversaryOptions {
  double speed = 0.1;         // desired speed [m/s]
  double spin = 0.0;          // desired angular speed [rad/s] (stirs the orientation)
  double max_accel = 2.0;     // the acceleration its drive can apply [m/s^2]
  double avoid_radius = 0.3;  // robots nearer than this [m] push its heading away
};

// What a scenario may ask of the simulator: Box2D steps at most this often
// [Hz], and at most this many of them in one run (duration x physics_rate),
// so that a run ends within hours at worst.
inline constexpr double kMaxPhysicsRate = 1e4;
inline constexpr double kMaxPhysicsSteps = 1e7;

struct Scenario {
  Scene scene;  // scene.goal is set
  ControllerOptions controller;
  double control_rate = 20.0;      // [Hz]; controller.control_period = 1 / rate
  std::vector<RobotModel> models;  // per scene.robots entry
  SensingNoise noise;
  std::optional<AdversaryOptions> adversary;
  double duration = 60.0;       // [s]
  double goal_tolerance = 0.1;  // success: the object this close to the goal [m]
  double physics_rate = 100.0;  // Box2D steps [Hz]; a multiple of control_rate
  double object_mass = 1.0;     // [kg]
  double friction = 0.3;        // object-floor Coulomb coefficient mu
  double start_jitter = 0.0;    // each robot starts uniformly within this radius [m], per seed
};

// One document of a scenario file: a scenario or the error that refused it.
struct ScenarioDocument {
  int document = 0;  // 1-based
  std::optional<Scenario> scenario;
  std::optional<SceneError> error;
  std::vector<SceneError> warnings;
};

// Parses every document as a scene (ParseScenes) and then its scenario keys;
// a document without `goal` is refused. Errors name the file, the document,
// the field and the reason, as the scene loader's do.
std::vector<ScenarioDocument> ParseScenarios(std::string_view text, const std::string& file);
std::vector<ScenarioDocument> LoadScenarios(const std::filesystem::path& path);

}  // namespace corral
