// Scenario files for `corral simulate` (DESIGN.md §5): a scene with a goal,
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
