// Reads and validates scene files with yaml-cpp (docs/design.md, Formats).
#include "corral/scene/scene.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <utility>

#include "corral/scene/scenario.h"
#include "corral/scene/team.h"

namespace corral {
namespace {

// Keys that scenario and team files add to a scene (docs/design.md, Formats); a scene
// reader ignores them without a warning.
const std::set<std::string> kScenarioKeys = {
    "controller", "duration",     "noise",        "adversary",      "object_mass",
    "friction",   "start_jitter", "physics_rate", "goal_tolerance", "goal_marker"};
const std::set<std::string> kRobotLookKeys = {"model", "limits", "height", "collar", "camera"};

// Collar colours in robot order, far apart in hue (team files' default):
// eight, then three more in the hue gaps they leave (lime, violet, magenta).
constexpr Rgb kCollarPalette[] = {{220, 40, 40},  {40, 90, 220},  {230, 180, 30}, {40, 170, 80},
                                  {170, 60, 200}, {30, 190, 200}, {240, 120, 30}, {120, 80, 40},
                                  {150, 210, 40}, {110, 60, 220}, {220, 40, 160}};
constexpr size_t kPaletteSize = std::size(kCollarPalette);
// The palette's second round wears its colours on the body's top 14 cm: on
// a 0.3 m body seen from 0.45 m, a band whose angular height over its
// depression is 2.4 times the default band's, which the collar detector
// tells apart.
constexpr double kTopBandHeight = 0.14;  // [m]
// Two bands of one colour look alike when their (z1 - z0) / (camera height -
// mid-band height) differ by less than this factor (the collar detector's
// default shape tolerance, max_height_ratio).
constexpr double kBandShapeFactor = 1.5;

const std::set<std::string> kTagFamilies = {"tag36h11", "tag25h9", "tag16h5"};

// Thrown inside this file only, and turned into the document's SceneError.
struct Refusal {
  SceneError error;
};

// One `---`-separated piece of the file and the line it starts on (0-based).
struct Chunk {
  std::string text;
  int first_line = 0;
  bool explicit_start = false;  // begins with `---`
};

bool IsDocumentStart(std::string_view line) {
  return line.substr(0, 3) == "---" && (line.size() == 3 || line[3] == ' ' || line[3] == '\t' ||
                                        line[3] == '\r' || line[3] == '\n');
}

// True when the text holds only blank lines, comments and directives.
bool IsBlank(std::string_view text) {
  std::istringstream in{std::string(text)};
  std::string line;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first != std::string::npos && line[first] != '#' && line[first] != '%') return false;
  }
  return true;
}

// Splits at document-start markers: YAML forbids `---` at column 0 inside
// content, so each piece parses on its own and a syntax error in one document
// cannot take the others with it.
std::vector<Chunk> SplitDocuments(std::string_view text) {
  std::vector<Chunk> chunks(1);
  int line_number = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    end = end == std::string_view::npos ? text.size() : end + 1;
    const std::string_view line = text.substr(pos, end - pos);
    if (IsDocumentStart(line)) {
      if (chunks.size() == 1 && !chunks[0].explicit_start && IsBlank(chunks[0].text)) {
        chunks[0].explicit_start = true;  // leading comments and directives join it
      } else {
        chunks.push_back({"", line_number, true});
      }
    }
    chunks.back().text += line;
    ++line_number;
    pos = end;
  }
  if (!chunks[0].explicit_start && IsBlank(chunks[0].text)) chunks.erase(chunks.begin());
  return chunks;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

class DocumentParser {
 public:
  // With `scenario`, the scenario keys are read into it (and a goal is
  // required); with `team`, the look keys; without, they are accepted silently.
  DocumentParser(std::string file, int document, int first_line, std::vector<SceneError>* warnings,
                 Scenario* scenario = nullptr, Team* team = nullptr)
      : file_(std::move(file)),
        document_(document),
        first_line_(first_line),
        warnings_(warnings),
        scenario_(scenario),
        team_(team) {}

  Scene Parse(const YAML::Node& root) {
    Scene scene;
    if (!root.IsMap()) Fail(root, "", "a scene document must be a mapping with object and robots");
    const auto keys =
        Keys(root, "", {"name", "object", "robots", "rotation", "goal", "expect"}, kScenarioKeys);
    scene.name = keys.count("name") ? Scalar(root["name"], "name")
                                    : std::filesystem::path(file_).stem().string() + "#" +
                                          std::to_string(document_);
    ParseObject(Required(root, "object", ""), &scene);
    ParseRobots(Required(root, "robots", ""), &scene);
    if (keys.count("rotation")) ParseRotation(root["rotation"], &scene);
    if (keys.count("goal")) scene.goal = Point(root["goal"], "goal");
    if (keys.count("expect")) ParseExpect(root["expect"], &scene.expect);
    if (scenario_) {
      if (!scene.goal) Fail(root, "goal", "missing required field: a scenario needs a goal [m]");
      ParseScenario(root, keys, scenario_);
      CheckStart(root["robots"], scene);
    }
    if (team_) ParseTeam(root, keys, scene);
    return scene;
  }

 private:
  [[noreturn]] void Fail(const YAML::Node& at, const std::string& field,
                         const std::string& reason) const {
    SceneError error{file_, document_, field, reason, 0, 0};
    SetMark(at, &error);
    throw Refusal{error};
  }

  void SetMark(const YAML::Node& at, SceneError* error) const {
    const YAML::Mark mark = at.Mark();
    if (mark.line >= 0) {
      error->line = first_line_ + mark.line + 1;
      error->column = mark.column + 1;
    }
  }

  void Warn(const YAML::Node& at, const std::string& field, const std::string& reason) const {
    SceneError warning{file_, document_, field, reason, 0, 0};
    SetMark(at, &warning);
    warnings_->push_back(std::move(warning));
  }

  static std::string Join(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
  }

  // Checks a mapping's keys: duplicates are refused, unknown ones warned about
  // (unless `silent`). Returns the keys present.
  std::set<std::string> Keys(const YAML::Node& map, const std::string& field,
                             const std::set<std::string>& known,
                             const std::set<std::string>& silent = {}) const {
    std::set<std::string> seen;
    for (const auto& entry : map) {
      if (!entry.first.IsScalar()) Fail(entry.first, field, "keys must be plain names");
      const std::string key = entry.first.Scalar();
      if (!seen.insert(key).second) Fail(entry.first, Join(field, key), "duplicate key");
      if (!known.count(key) && !silent.count(key)) {
        Warn(entry.first, Join(field, key), "unknown key, ignored");
      }
    }
    return seen;
  }

  YAML::Node Required(const YAML::Node& map, const std::string& key,
                      const std::string& parent) const {
    const YAML::Node node = map[key];
    if (!node) Fail(map, Join(parent, key), "missing required field");
    return node;
  }

  std::string Scalar(const YAML::Node& node, const std::string& field) const {
    if (node.IsNull()) Fail(node, field, "missing value");
    if (!node.IsScalar()) Fail(node, field, "expected a single value");
    return node.Scalar();
  }

  double Number(const YAML::Node& node, const std::string& field) const {
    const std::string text = Scalar(node, field);
    double value = 0.0;
    try {
      value = node.as<double>();
    } catch (const YAML::BadConversion&) {
      Fail(node, field, "expected a number, got " + Quote(text));
    }
    if (!std::isfinite(value)) Fail(node, field, "must be a finite number, got " + Quote(text));
    return value;
  }

  int Integer(const YAML::Node& node, const std::string& field) const {
    const std::string text = Scalar(node, field);
    try {
      return node.as<int>();
    } catch (const YAML::BadConversion&) {
      Fail(node, field, "expected an integer, got " + Quote(text));
    }
  }

  bool Boolean(const YAML::Node& node, const std::string& field) const {
    const std::string text = Scalar(node, field);
    try {
      return node.as<bool>();
    } catch (const YAML::BadConversion&) {
      Fail(node, field, "expected true or false, got " + Quote(text));
    }
  }

  // A sequence of numbers with min_size..max_size entries.
  std::vector<double> Numbers(const YAML::Node& node, const std::string& field, size_t min_size,
                              size_t max_size, const std::string& what) const {
    if (!node.IsSequence() || node.size() < min_size || node.size() > max_size) {
      Fail(node, field, "expected " + what);
    }
    std::vector<double> values;
    for (size_t i = 0; i < node.size(); ++i) {
      values.push_back(Number(node[i], field + "[" + std::to_string(i) + "]"));
    }
    return values;
  }

  Vec2 Point(const YAML::Node& node, const std::string& field) const {
    const auto v = Numbers(node, field, 2, 2, "[x, y] in metres");
    return {v[0], v[1]};
  }

  Pose2 Pose(const YAML::Node& node, const std::string& field, bool theta_optional) const {
    const auto v = Numbers(node, field, theta_optional ? 2 : 3, 3,
                           theta_optional ? "[x, y] or [x, y, theta] (metres, radians)"
                                          : "[x, y, theta] (metres, radians)");
    return {v[0], v[1], v.size() == 3 ? v[2] : 0.0};
  }

  ConvexPolygon Polygon(const YAML::Node& node, const std::string& field) const {
    if (!node.IsSequence() || node.size() < 3) {
      Fail(node, field, "expected at least three [x, y] vertices, counter-clockwise");
    }
    std::vector<Vec2> vertices;
    for (size_t i = 0; i < node.size(); ++i) {
      vertices.push_back(Point(node[i], field + "[" + std::to_string(i) + "]"));
    }
    std::string why;
    auto polygon = ConvexPolygon::Create(std::move(vertices), &why);
    if (!polygon) Fail(node, field, why.empty() ? "not a convex counter-clockwise polygon" : why);
    return *std::move(polygon);
  }

  double Radius(const YAML::Node& node, const std::string& field) const {
    const double r = Number(node, field);
    if (r <= 0.0) Fail(node, field, "a circle's radius must be positive [m]");
    return r;
  }

  // `polygon: [...]` or `circle: R` in `map`, exactly one of them.
  Footprint Shape(const YAML::Node& map, const std::string& field,
                  const std::set<std::string>& keys) const {
    const bool polygon = keys.count("polygon") > 0;
    const bool circle = keys.count("circle") > 0;
    if (polygon == circle) {
      Fail(map, field,
           polygon ? "give either polygon or circle, not both"
                   : "missing required field: polygon or circle");
    }
    if (circle) return Footprint::Circle(Radius(map["circle"], Join(field, "circle")));
    return Footprint::Polygon(Polygon(map["polygon"], Join(field, "polygon")));
  }

  void ParseObject(const YAML::Node& node, Scene* scene) const {
    if (!node.IsMap()) Fail(node, "object", "expected a mapping with polygon (or circle) and pose");
    const auto keys =
        Keys(node, "object", {"polygon", "circle", "pose"}, {"height", "colour", "tags"});
    scene->object = Shape(node, "object", keys);
    scene->object_pose = Pose(Required(node, "pose", "object"), "object.pose", false);
  }

  Footprint RobotFootprint(const YAML::Node& node, const std::string& field) const {
    if (node.IsScalar()) {
      if (node.Scalar() == "point") return Footprint::Point();
      Fail(node, field,
           "expected point, {circle: R} or {polygon: [...]}, got " + Quote(node.Scalar()));
    }
    if (!node.IsMap()) Fail(node, field, "expected point, {circle: R} or {polygon: [...]}");
    return Shape(node, field, Keys(node, field, {"polygon", "circle"}));
  }

  void ParseRobots(const YAML::Node& node, Scene* scene) const {
    if (!node.IsSequence()) Fail(node, "robots", "expected a list of robots");
    std::map<int, size_t> index_of_id;
    for (size_t i = 0; i < node.size(); ++i) {
      const YAML::Node entry = node[i];
      const std::string field = "robots[" + std::to_string(i) + "]";
      if (!entry.IsMap()) Fail(entry, field, "expected a mapping with id, pose and footprint");
      const auto robot_keys = Keys(entry, field, {"id", "pose", "footprint"}, kRobotLookKeys);
      Robot robot;
      const YAML::Node id = Required(entry, "id", field);
      robot.id = Integer(id, field + ".id");
      // One rule for every command: the id names the robot's credentials and
      // dataset folders (robot<ID>), which `corral keys` makes for ids >= 1.
      if (robot.id < 1) Fail(id, field + ".id", "a robot id is an integer >= 1");
      const auto [it, inserted] = index_of_id.emplace(robot.id, i);
      if (!inserted) {
        Fail(id, field + ".id",
             "duplicate robot id " + std::to_string(robot.id) + " (also robots[" +
                 std::to_string(it->second) + "])");
      }
      robot.pose = Pose(Required(entry, "pose", field), field + ".pose", true);
      robot.footprint = RobotFootprint(Required(entry, "footprint", field), field + ".footprint");
      scene->robots.push_back(std::move(robot));
      if (scenario_) scenario_->models.push_back(Model(entry, field, robot_keys));
    }
    if (scene->robots.size() < 2) {
      Fail(node, "robots",
           "object closure needs at least two robots, got " + std::to_string(scene->robots.size()));
    }
  }

  // A simulation starts from bodies that do not overlap: no robot reaching
  // into the object, no two robots overlapping or on one position (touching
  // is allowed).
  void CheckStart(const YAML::Node& robots, const Scene& scene) const {
    // Relative to the object's position, so that the verdict does not depend
    // on where the scene is in the world.
    const Vec2& origin = scene.object_pose.t;
    const RoundedConvex object = scene.object.At(Pose2(0.0, 0.0, scene.object_pose.theta));
    std::vector<RoundedConvex> placed;
    for (const Robot& r : scene.robots) {
      placed.push_back(r.footprint.At(Pose2(r.pose.t - origin, r.pose.theta)));
    }
    for (size_t i = 0; i < placed.size(); ++i) {
      const std::string field = "robots[" + std::to_string(i) + "].pose";
      const double into_object = Closest(placed[i], object).distance;
      if (into_object < 0.0) {
        std::ostringstream why;
        why << "robot " << scene.robots[i].id << " starts inside the object (by " << -into_object
            << " m): a simulation starts without overlaps";
        Fail(robots[i]["pose"], field, why.str());
      }
      for (size_t j = 0; j < i; ++j) {
        const double apart = Closest(placed[i], placed[j]).distance;
        if (apart < 0.0 || scene.robots[i].pose.t == scene.robots[j].pose.t) {
          std::ostringstream why;
          why << "robot " << scene.robots[i].id << " starts on robot " << scene.robots[j].id
              << " (robots[" << j << "], overlapping by " << std::max(-apart, 0.0)
              << " m): a simulation starts without overlaps";
          Fail(robots[i]["pose"], field, why.str());
        }
      }
    }
  }

  void ParseRotation(const YAML::Node& node, Scene* scene) const {
    if (!node.IsMap()) Fail(node, "rotation", "expected {theta_range: [a, b]} or {omega_max, dt}");
    const auto keys = Keys(node, "rotation", {"theta_range", "omega_max", "dt"});
    const double theta = scene->object_pose.theta;
    const bool range = keys.count("theta_range") > 0;
    const bool rate = keys.count("omega_max") > 0 || keys.count("dt") > 0;
    if (range == rate) {
      Fail(node, "rotation",
           range ? "give either theta_range or omega_max and dt, not both"
                 : "missing required field: theta_range, or omega_max and dt");
    }
    if (range) {
      const YAML::Node r = node["theta_range"];
      const auto v = Numbers(r, "rotation.theta_range", 2, 2, "[theta_min, theta_max] in radians");
      if (v[0] > v[1]) Fail(r, "rotation.theta_range", "theta_min exceeds theta_max");
      const RotationInterval interval{v[0], v[1]};
      if (!interval.Contains(theta)) {
        std::ostringstream why;
        why << "[" << v[0] << ", " << v[1] << "] does not contain the object's orientation "
            << theta << " rad (object.pose[2]); the range holds absolute orientations";
        Fail(r, "rotation.theta_range", why.str());
      }
      scene->rotation = ClampToOneTurn(interval, theta, r, "rotation.theta_range");
      return;
    }
    const double omega_max = Number(Required(node, "omega_max", "rotation"), "rotation.omega_max");
    const double dt = Number(Required(node, "dt", "rotation"), "rotation.dt");
    if (omega_max < 0.0)
      Fail(node["omega_max"], "rotation.omega_max", "must not be negative [rad/s]");
    if (dt < 0.0) Fail(node["dt"], "rotation.dt", "must not be negative [s]");
    scene->rotation =
        ClampToOneTurn(RotationInterval::Around(theta, omega_max * dt), theta, node, "rotation");
  }

  // An interval of a full turn (2 pi rad) or more allows every orientation:
  // [theta - pi, theta + pi], with a warning that says so.
  RotationInterval ClampToOneTurn(const RotationInterval& interval, double theta,
                                  const YAML::Node& at, const std::string& field) const {
    if (!interval.IsFullTurn()) return interval;
    std::ostringstream why;
    why << "the interval is " << interval.Width()
        << " rad wide, a full turn or more: any orientation, taken as [theta - pi, theta + pi]";
    Warn(at, field, why.str());
    return interval.ClampedToOneTurn(theta);
  }

  void ParseExpect(const YAML::Node& node, SceneExpectation* expect) const {
    if (!node.IsMap()) Fail(node, "expect", "expected a mapping of caged, exact, exact_interval");
    const auto keys = Keys(node, "expect", {"caged", "exact", "exact_interval"});
    for (const auto& [key, slot] :
         {std::pair{"caged", &expect->caged}, std::pair{"exact", &expect->exact},
          std::pair{"exact_interval", &expect->exact_interval}}) {
      if (keys.count(key)) *slot = Boolean(node[key], std::string("expect.") + key);
    }
  }

  // A number that must be positive (or, with `zero_ok`, not negative).
  double Positive(const YAML::Node& node, const std::string& field, const char* unit,
                  bool zero_ok = false) const {
    const double v = Number(node, field);
    if (zero_ok ? v < 0.0 : v <= 0.0) {
      Fail(node, field,
           std::string(zero_ok ? "must not be negative " : "must be positive ") + unit);
    }
    return v;
  }

  RobotModel Model(const YAML::Node& entry, const std::string& field,
                   const std::set<std::string>& keys) const {
    RobotModel model;
    if (keys.count("model")) {
      const std::string kind = Scalar(entry["model"], field + ".model");
      if (kind == "unicycle") {
        model.kind = RobotModel::Kind::kUnicycle;
      } else if (kind != "holonomic") {
        Fail(entry["model"], field + ".model",
             "expected holonomic or unicycle, got " + Quote(kind));
      }
    }
    if (model.kind == RobotModel::Kind::kHolonomic) {
      model.limits.max_speed = std::numeric_limits<double>::infinity();
      model.limits.max_accel = std::numeric_limits<double>::infinity();
    }
    if (!keys.count("limits")) return model;
    const YAML::Node node = entry["limits"];
    const std::string at = field + ".limits";
    if (!node.IsMap()) Fail(node, at, "expected a mapping of max_speed, max_turn_rate, ...");
    const auto limit_keys =
        Keys(node, at, {"max_speed", "max_turn_rate", "max_accel", "max_turn_accel", "lookahead"});
    const bool unicycle = model.kind == RobotModel::Kind::kUnicycle;
    for (const auto& [key, slot, unit, holonomic_ok] :
         {std::tuple{"max_speed", &model.limits.max_speed, "[m/s]", true},
          std::tuple{"max_accel", &model.limits.max_accel, "[m/s^2]", true},
          std::tuple{"max_turn_rate", &model.limits.max_turn_rate, "[rad/s]", false},
          std::tuple{"max_turn_accel", &model.limits.max_turn_accel, "[rad/s^2]", false},
          std::tuple{"lookahead", &model.limits.lookahead, "[m]", false}}) {
      if (!limit_keys.count(key)) continue;
      if (!unicycle && !holonomic_ok) {
        Fail(node[key], Join(at, key), "applies to unicycle robots only (model: unicycle)");
      }
      *slot = Positive(node[key], Join(at, key), unit);
    }
    return model;
  }

  void ParseController(const YAML::Node& node, Scenario* s) const {
    if (!node.IsMap()) Fail(node, "controller", "expected a mapping of k1, k2, delta1, ...");
    const auto keys =
        Keys(node, "controller",
             {"k1", "k2", "delta1", "delta2", "k_sigma", "omega_max", "control_rate", "max_speed",
              "method", "goal_speed", "goal_slowdown", "enclose_standoff", "enclose_gain",
              "widen_with_age", "obstacle_horizon", "obstacle_clearance", "neighbour_k_sigma",
              "max_neighbour_age", "unicycle_lead"});
    ControllerOptions& c = s->controller;
    for (const auto& [key, slot] :
         {std::pair{"k1", &c.k1}, std::pair{"k2", &c.k2}, std::pair{"delta1", &c.delta1},
          std::pair{"delta2", &c.delta2}, std::pair{"k_sigma", &c.k_sigma},
          std::pair{"omega_max", &c.omega_max}, std::pair{"max_speed", &c.max_speed},
          std::pair{"goal_speed", &c.goal_speed}, std::pair{"goal_slowdown", &c.goal_slowdown},
          std::pair{"enclose_standoff", &c.enclose_standoff},
          std::pair{"enclose_gain", &c.enclose_gain},
          std::pair{"obstacle_horizon", &c.obstacle_horizon},
          std::pair{"obstacle_clearance", &c.obstacle_clearance},
          std::pair{"neighbour_k_sigma", &c.neighbour_k_sigma},
          std::pair{"max_neighbour_age", &c.max_neighbour_age},
          std::pair{"unicycle_lead", &c.unicycle_lead},
          std::pair{"control_rate", &s->control_rate}}) {
      if (keys.count(key)) *slot = Number(node[key], std::string("controller.") + key);
    }
    if (keys.count("control_rate")) {
      Positive(node["control_rate"], "controller.control_rate", "[Hz]");
    }
    if (keys.count("widen_with_age")) {
      c.widen_with_age = Boolean(node["widen_with_age"], "controller.widen_with_age");
    }
    if (keys.count("method")) {
      const std::string m = Scalar(node["method"], "controller.method");
      if (m == "virtual") {
        c.closure.method = PolygonMethod::kVirtualPoints;
      } else if (m != "exact") {
        Fail(node["method"], "controller.method", "expected exact or virtual, got " + Quote(m));
      }
    }
    c.control_period = 1.0 / s->control_rate;
    std::string why;
    if (!c.IsValid(&why)) Fail(node, "controller", why);
  }

  void ParseNoise(const YAML::Node& node, SensingNoise* n) const {
    if (!node.IsMap())
      Fail(node, "noise", "expected a mapping of position_sigma, theta_sigma, ...");
    const auto keys =
        Keys(node, "noise",
             {"position_sigma", "theta_sigma", "latency", "orientation_rate", "range", "occlusion",
              "dropout", "goal_range", "bias_sigma", "goal_from_team_file", "goal_shared"});
    for (const auto& [key, slot, unit] :
         {std::tuple{"position_sigma", &n->position_sigma, "[m]"},
          std::tuple{"theta_sigma", &n->theta_sigma, "[rad]"},
          std::tuple{"latency", &n->latency, "[s]"},
          std::tuple{"orientation_rate", &n->orientation_rate, "[Hz]"}}) {
      if (keys.count(key)) *slot = Positive(node[key], std::string("noise.") + key, unit, true);
    }
    if (keys.count("range")) n->range = Positive(node["range"], "noise.range", "[m]");
    if (keys.count("occlusion")) n->occlusion = Boolean(node["occlusion"], "noise.occlusion");
    if (keys.count("dropout")) {
      n->dropout = Positive(node["dropout"], "noise.dropout", "(a probability)", true);
      if (!(n->dropout < 1.0)) Fail(node["dropout"], "noise.dropout", "must be below 1");
    }
    if (keys.count("goal_range")) {
      n->goal_range = Positive(node["goal_range"], "noise.goal_range", "[m]");
    }
    if (keys.count("bias_sigma")) {
      n->bias_sigma = Positive(node["bias_sigma"], "noise.bias_sigma", "[m]", true);
    }
    if (keys.count("goal_from_team_file")) {
      n->goal_from_team_file = Boolean(node["goal_from_team_file"], "noise.goal_from_team_file");
    }
    if (keys.count("goal_shared")) {
      n->goal_shared = Boolean(node["goal_shared"], "noise.goal_shared");
    }
  }

  void ParseAdversary(const YAML::Node& node, AdversaryOptions* a) const {
    if (!node.IsMap()) Fail(node, "adversary", "expected a mapping of speed, spin, ...");
    const auto keys = Keys(node, "adversary", {"speed", "spin", "max_accel", "avoid_radius"});
    if (keys.count("speed")) a->speed = Positive(node["speed"], "adversary.speed", "[m/s]", true);
    if (keys.count("spin")) a->spin = Number(node["spin"], "adversary.spin");
    if (keys.count("max_accel")) {
      a->max_accel = Positive(node["max_accel"], "adversary.max_accel", "[m/s^2]");
    }
    if (keys.count("avoid_radius")) {
      a->avoid_radius = Positive(node["avoid_radius"], "adversary.avoid_radius", "[m]");
    }
  }

  void ParseScenario(const YAML::Node& root, const std::set<std::string>& keys, Scenario* s) const {
    if (keys.count("controller")) {
      ParseController(root["controller"], s);
    } else {
      s->controller.control_period = 1.0 / s->control_rate;
    }
    if (keys.count("noise")) ParseNoise(root["noise"], &s->noise);
    if (keys.count("adversary")) ParseAdversary(root["adversary"], &s->adversary.emplace());
    for (const auto& [key, slot, unit, zero_ok] :
         {std::tuple{"duration", &s->duration, "[s]", false},
          std::tuple{"goal_tolerance", &s->goal_tolerance, "[m]", false},
          std::tuple{"physics_rate", &s->physics_rate, "[Hz]", false},
          std::tuple{"object_mass", &s->object_mass, "[kg]", false},
          std::tuple{"friction", &s->friction, "(a Coulomb coefficient)", true},
          std::tuple{"start_jitter", &s->start_jitter, "[m]", true}}) {
      if (keys.count(key)) *slot = Positive(root[key], key, unit, zero_ok);
    }
    const YAML::Node rate_at = keys.count("physics_rate") ? root["physics_rate"] : root;
    if (s->physics_rate > kMaxPhysicsRate) {
      std::ostringstream why;
      why << "at most " << kMaxPhysicsRate << " [Hz], got " << s->physics_rate;
      Fail(rate_at, "physics_rate", why.str());
    }
    if (s->duration * s->physics_rate > kMaxPhysicsSteps) {
      std::ostringstream why;
      why << "duration x physics_rate is " << s->duration * s->physics_rate
          << " physics steps, more than " << kMaxPhysicsSteps
          << ": shorten duration or lower physics_rate";
      Fail(keys.count("duration") ? root["duration"] : rate_at, "duration", why.str());
    }
    if (s->noise.orientation_rate > 0.0 && s->noise.orientation_rate * s->duration < 1.0) {
      Fail(root["noise"]["orientation_rate"], "noise.orientation_rate",
           "must be 0 (every control step) or at least 1 / duration [Hz]");
    }
    const double ratio = s->physics_rate / s->control_rate;
    if (std::abs(ratio - std::round(ratio)) > 1e-9 || ratio < 1.0) {
      Fail(keys.count("physics_rate") ? root["physics_rate"] : root, "physics_rate",
           "must be a whole multiple of controller.control_rate");
    }
  }

  Rgb Colour(const YAML::Node& node, const std::string& field) const {
    const auto v = Numbers(node, field, 3, 3, "[r, g, b], each 0..255");
    for (size_t i = 0; i < 3; ++i) {
      if (v[i] < 0 || v[i] > 255 || v[i] != std::round(v[i])) {
        Fail(node[i], field + "[" + std::to_string(i) + "]", "expected an integer 0..255");
      }
    }
    return {static_cast<uint8_t>(v[0]), static_cast<uint8_t>(v[1]), static_cast<uint8_t>(v[2])};
  }

  // [lo, hi] within [min, max]; lo <= hi unless `wraps`.
  std::pair<double, double> Range(const YAML::Node& node, const std::string& field, double min,
                                  double max, bool wraps) const {
    const auto v = Numbers(node, field, 2, 2, "[low, high]");
    if (v[0] < min || v[1] > max || v[1] < min || v[0] > max) {
      Fail(node, field, "must lie in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    if (!wraps && v[0] > v[1]) Fail(node, field, "low exceeds high");
    return {v[0], v[1]};
  }

  HsvRange Hsv(const YAML::Node& node, const std::string& field) const {
    if (!node.IsMap()) Fail(node, field, "expected {h: [deg, deg], s: [lo, hi], v: [lo, hi]}");
    const auto keys = Keys(node, field, {"h", "s", "v"});
    HsvRange hsv;
    if (keys.count("h")) {
      std::tie(hsv.h_min, hsv.h_max) = Range(node["h"], Join(field, "h"), 0, 360, true);
    }
    if (keys.count("s"))
      std::tie(hsv.s_min, hsv.s_max) = Range(node["s"], Join(field, "s"), 0, 1, false);
    if (keys.count("v"))
      std::tie(hsv.v_min, hsv.v_max) = Range(node["v"], Join(field, "v"), 0, 1, false);
    return hsv;
  }

  RobotLook ParseRobotLook(const YAML::Node& entry, const std::string& field, int id,
                           size_t index) const {
    RobotLook look;
    look.id = id;
    look.collar.colour = kCollarPalette[index % kPaletteSize];
    if (entry["height"]) look.height = Positive(entry["height"], field + ".height", "[m]");
    if ((index / kPaletteSize) % 2 == 1) {
      look.collar.z0 = std::max(0.0, look.height - kTopBandHeight);
      look.collar.z1 = look.height;
    }
    if (const YAML::Node c = entry["collar"]) {
      const std::string at = field + ".collar";
      if (!c.IsMap()) Fail(c, at, "expected {rgb: [r, g, b], z: [z0, z1], hsv: {...}}");
      const auto keys = Keys(c, at, {"rgb", "z", "hsv"});
      if (keys.count("rgb")) look.collar.colour = Colour(c["rgb"], at + ".rgb");
      if (keys.count("hsv")) look.collar.hsv = Hsv(c["hsv"], at + ".hsv");
      if (keys.count("z")) {
        std::tie(look.collar.z0, look.collar.z1) = Range(c["z"], at + ".z", 0, 1e3, false);
        if (!(look.collar.z1 > look.collar.z0))
          Fail(c["z"], at + ".z", "the band needs z1 > z0 [m]");
      }
    }
    if (look.collar.z1 > look.height) {
      Fail(entry, field + ".collar.z",
           "the band's top " + std::to_string(look.collar.z1) + " m is above the robot's height " +
               std::to_string(look.height) + " m");
    }
    if (const YAML::Node c = entry["camera"]) {
      const std::string at = field + ".camera";
      if (!c.IsMap()) Fail(c, at, "expected {height: metres, yaw: radians}");
      const auto keys = Keys(c, at, {"height", "yaw"});
      if (keys.count("height")) look.camera_height = Positive(c["height"], at + ".height", "[m]");
      if (keys.count("yaw")) look.camera_yaw = Number(c["yaw"], at + ".yaw");
    }
    return look;
  }

  // The faces of a circular object's tag polygon unless its ids say otherwise.
  static constexpr int kCircleFaces = 8;

  // The default layout: a tag centred on every face, sized to the shortest.
  static TagLayout DefaultTags(const ConvexPolygon& polygon, double height) {
    TagLayout tags;
    double shortest = height;
    for (int i = 0; i < polygon.size(); ++i) shortest = std::min(shortest, polygon.Edge(i).norm());
    tags.size = shortest / 1.4;
    tags.margin = 0.15 * tags.size;
    for (int i = 0; i < polygon.size(); ++i) tags.ids.push_back(i);
    return tags;
  }

  void ParseObjectLook(const YAML::Node& node, const Scene& scene, ObjectLook* look) const {
    if (node["height"]) look->height = Positive(node["height"], "object.height", "[m]");
    if (node["colour"]) look->colour = Colour(node["colour"], "object.colour");
    const YAML::Node t = node["tags"];
    if (scene.object.kind() == Footprint::Kind::kPoint) {
      if (t) Fail(t, "object.tags", "tags need an object with a body (a polygon or a circle)");
      return;
    }
    // A circle wears its tags on the inscribed regular polygon (TaggedPolygon):
    // one face per id given, else kCircleFaces.
    int circle_faces = kCircleFaces;
    if (!scene.object.polygon() && t && t.IsMap() && t["ids"] && t["ids"].IsSequence()) {
      circle_faces = static_cast<int>(t["ids"].size());
      if (circle_faces < 3) {
        Fail(t["ids"], "object.tags.ids",
             "a circular object wears its tags on an inscribed polygon: at least 3 ids (faces), "
             "-1 for a bare face");
      }
    }
    const std::optional<ConvexPolygon> polygon =
        scene.object.polygon() ? *scene.object.polygon()
                               : ConvexPolygon::Regular(circle_faces, scene.object.radius());
    look->tags = DefaultTags(*polygon, look->height);
    if (!t) return;
    if (!t.IsMap()) Fail(t, "object.tags", "expected {family, size, margin, ids: [...]}");
    const auto keys = Keys(t, "object.tags", {"family", "size", "margin", "ids"});
    TagLayout& tags = look->tags;
    if (keys.count("family")) {
      tags.family = Scalar(t["family"], "object.tags.family");
      if (!kTagFamilies.count(tags.family)) {
        Fail(t["family"], "object.tags.family",
             "expected tag36h11, tag25h9 or tag16h5, got " + Quote(tags.family));
      }
    }
    if (keys.count("size")) tags.size = Positive(t["size"], "object.tags.size", "[m]");
    if (keys.count("margin")) {
      tags.margin = Positive(t["margin"], "object.tags.margin", "[m]", true);
    }
    if (keys.count("ids")) {
      const YAML::Node ids = t["ids"];
      if (!ids.IsSequence() || ids.size() > static_cast<size_t>(polygon->size())) {
        Fail(ids, "object.tags.ids",
             "expected at most one id per face (" + std::to_string(polygon->size()) +
                 "), -1 for a bare face");
      }
      tags.ids.clear();
      std::set<int> seen;
      for (size_t i = 0; i < ids.size(); ++i) {
        const std::string at = "object.tags.ids[" + std::to_string(i) + "]";
        const int id = Integer(ids[i], at);
        if (id < -1) Fail(ids[i], at, "a tag id is >= 0, or -1 for a bare face");
        if (id >= 0 && !seen.insert(id).second) Fail(ids[i], at, "duplicate tag id");
        tags.ids.push_back(id);
      }
    }
    const double outer = tags.size + 2 * tags.margin;
    if (outer > look->height) {
      Fail(t, "object.tags",
           "a tag with its margins (" + std::to_string(outer) + " m) is taller than the object (" +
               std::to_string(look->height) + " m)");
    }
    for (size_t f = 0; f < tags.ids.size(); ++f) {
      if (tags.ids[f] >= 0 && outer > polygon->Edge(static_cast<int>(f)).norm()) {
        Fail(t, "object.tags",
             "the tag on face " + std::to_string(f) + " (" + std::to_string(outer) +
                 " m with margins) is wider than the face");
      }
    }
  }

  void ParseTeam(const YAML::Node& root, const std::set<std::string>& keys,
                 const Scene& scene) const {
    ParseObjectLook(root["object"], scene, &team_->object);
    const YAML::Node robots = root["robots"];
    for (size_t i = 0; i < robots.size(); ++i) {
      team_->robots.push_back(
          ParseRobotLook(robots[i], "robots[" + std::to_string(i) + "]", scene.robots[i].id, i));
    }
    WarnOfTwinCollars(robots);
    if (keys.count("goal_marker")) {
      const YAML::Node g = root["goal_marker"];
      if (!g.IsMap()) Fail(g, "goal_marker", "expected {radius: metres, rgb: [r, g, b]}");
      const auto goal_keys = Keys(g, "goal_marker", {"radius", "rgb"});
      if (goal_keys.count("radius")) {
        team_->goal_marker.radius = Positive(g["radius"], "goal_marker.radius", "[m]");
      }
      if (goal_keys.count("rgb")) team_->goal_marker.colour = Colour(g["rgb"], "goal_marker.rgb");
    }
  }

  // The collar detector names a robot by its collar's colour and band shape,
  // so two robots whose collars look alike are one robot to it (the default
  // palette repeats after two rounds of kCollarPalette). One warning per
  // robot, naming the first robot before it that it looks like.
  void WarnOfTwinCollars(const YAML::Node& robots) const {
    std::set<int> warned;
    for (const auto& [i, j] : LookAlikeCollars(*team_)) {
      if (!warned.insert(j).second) continue;
      const int a = team_->robots[i].id, b = team_->robots[j].id;
      Warn(robots[j], "robots[" + std::to_string(j) + "].collar",
           "looks like robot " + std::to_string(a) +
               "'s collar (the same colour, a band of the same shape): the collar detector "
               "cannot tell robots " +
               std::to_string(a) + " and " + std::to_string(b) +
               " apart; give one its own collar: {rgb: [r, g, b]}, or z: [z0, z1] whose (z1 - "
               "z0) / (camera height - mid-band height) differs from the other's by a factor "
               "of 1.5 or more");
    }
  }

  std::string file_;
  int document_;
  int first_line_;
  std::vector<SceneError>* warnings_;
  Scenario* scenario_;
  Team* team_;
};

}  // namespace

std::vector<std::pair<size_t, size_t>> LookAlikeCollars(const Team& team) {
  const std::vector<RobotLook>& looks = team.robots;
  std::set<double> cameras;
  for (const RobotLook& look : looks) cameras.insert(look.camera_height);
  // Whether some camera of the team sees bands a and b in the same shape.
  auto same_shape = [&](const CollarLook& a, const CollarLook& b) {
    for (const double h : cameras) {
      const double sa = (a.z1 - a.z0) / (h - a.MidHeight()),
                   sb = (b.z1 - b.z0) / (h - b.MidHeight());
      if (std::max(sa, sb) < kBandShapeFactor * std::min(sa, sb)) return true;
    }
    return false;
  };
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t j = 1; j < looks.size(); ++j) {
    for (size_t i = 0; i < j; ++i) {
      const CollarLook &a = looks[i].collar, &b = looks[j].collar;
      const bool hsv_apart =
          a.hsv && b.hsv && (a.hsv->h_min != b.hsv->h_min || a.hsv->h_max != b.hsv->h_max);
      if (a.colour == b.colour && !hsv_apart && same_shape(a, b)) pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

std::string SceneError::Message() const {
  std::ostringstream out;
  out << file;
  if (line > 0) out << ":" << line << ":" << column;
  out << ": ";
  if (document > 0) out << "document " << document << ": ";
  if (!field.empty()) out << field << ": ";
  out << reason;
  return out.str();
}

namespace {

// Parses every chunk of `text` into a Doc (SceneDocument or ScenarioDocument)
// with `parse(parser, root, doc)`.
template <typename Doc, typename ParseFn>
std::vector<Doc> ParseDocuments(std::string_view text, const std::string& file, ParseFn parse) {
  std::vector<Doc> documents;
  int index = 0;
  for (const Chunk& chunk : SplitDocuments(text)) {
    Doc doc;
    doc.document = ++index;
    try {
      const YAML::Node root = YAML::Load(chunk.text);
      if (root.IsNull()) continue;  // an empty document, e.g. after a trailing `---`
      parse(file, chunk.first_line, root, &doc);
    } catch (const Refusal& refusal) {
      doc.error = refusal.error;
    } catch (const YAML::Exception& e) {
      SceneError error{file, doc.document, "", "YAML syntax error: " + e.msg, 0, 0};
      if (e.mark.line >= 0) {
        error.line = chunk.first_line + e.mark.line + 1;
        error.column = e.mark.column + 1;
      }
      doc.error = std::move(error);
    }
    documents.push_back(std::move(doc));
  }
  if (documents.empty()) {
    Doc doc;
    doc.error = SceneError{file, 0, "", "no scene documents in the file", 0, 0};
    documents.push_back(std::move(doc));
  }
  return documents;
}

// The file's text, or the reason it cannot be read.
std::optional<std::string> ReadText(const std::filesystem::path& path, std::string* why) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    *why = "is a directory, not a scene file";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *why = std::string("cannot open: ") + std::strerror(errno);
    return std::nullopt;
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    *why = "cannot read the file";
    return std::nullopt;
  }
  return text.str();
}

template <typename Doc>
std::vector<Doc> Refuse(const std::filesystem::path& path, const std::string& reason) {
  Doc doc;
  doc.error = SceneError{path.string(), 0, "", reason, 0, 0};
  return {doc};
}

}  // namespace

std::vector<SceneDocument> ParseScenes(std::string_view text, const std::string& file) {
  return ParseDocuments<SceneDocument>(
      text, file, [](const std::string& f, int line, const YAML::Node& root, SceneDocument* doc) {
        doc->scene = DocumentParser(f, doc->document, line, &doc->warnings).Parse(root);
      });
}

std::vector<SceneDocument> LoadScenes(const std::filesystem::path& path) {
  std::string why;
  const auto text = ReadText(path, &why);
  if (!text) return Refuse<SceneDocument>(path, why);
  return ParseScenes(*text, path.string());
}

const char* ToString(RobotModel::Kind kind) {
  return kind == RobotModel::Kind::kUnicycle ? "unicycle" : "holonomic";
}

std::vector<ScenarioDocument> ParseScenarios(std::string_view text, const std::string& file) {
  return ParseDocuments<ScenarioDocument>(
      text, file,
      [](const std::string& f, int line, const YAML::Node& root, ScenarioDocument* doc) {
        Scenario scenario;
        scenario.scene =
            DocumentParser(f, doc->document, line, &doc->warnings, &scenario).Parse(root);
        doc->scenario = std::move(scenario);
      });
}

std::vector<ScenarioDocument> LoadScenarios(const std::filesystem::path& path) {
  std::string why;
  const auto text = ReadText(path, &why);
  if (!text) return Refuse<ScenarioDocument>(path, why);
  return ParseScenarios(*text, path.string());
}

std::vector<TeamDocument> ParseTeams(std::string_view text, const std::string& file) {
  return ParseDocuments<TeamDocument>(
      text, file, [](const std::string& f, int line, const YAML::Node& root, TeamDocument* doc) {
        Team team;
        team.scene =
            DocumentParser(f, doc->document, line, &doc->warnings, nullptr, &team).Parse(root);
        doc->team = std::move(team);
      });
}

std::vector<TeamDocument> LoadTeams(const std::filesystem::path& path) {
  std::string why;
  const auto text = ReadText(path, &why);
  if (!text) return Refuse<TeamDocument>(path, why);
  return ParseTeams(*text, path.string());
}

}  // namespace corral
