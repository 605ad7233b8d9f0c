// Reads and validates scene files with yaml-cpp (DESIGN.md §5).
#include "corral/scene/scene.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

namespace corral {
namespace {

// Keys that scenario and team files add to a scene (DESIGN.md §5); a scene
// reader ignores them without a warning.
const std::set<std::string> kScenarioKeys = {"controller", "duration", "noise", "adversary"};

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
  DocumentParser(std::string file, int document, int first_line, SceneDocument* out)
      : file_(std::move(file)), document_(document), first_line_(first_line), out_(out) {}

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
    out_->warnings.push_back(std::move(warning));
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
    const auto keys = Keys(node, "object", {"polygon", "circle", "pose"});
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
      Keys(entry, field, {"id", "pose", "footprint"});
      Robot robot;
      const YAML::Node id = Required(entry, "id", field);
      robot.id = Integer(id, field + ".id");
      const auto [it, inserted] = index_of_id.emplace(robot.id, i);
      if (!inserted) {
        Fail(id, field + ".id",
             "duplicate robot id " + std::to_string(robot.id) + " (also robots[" +
                 std::to_string(it->second) + "])");
      }
      robot.pose = Pose(Required(entry, "pose", field), field + ".pose", true);
      robot.footprint = RobotFootprint(Required(entry, "footprint", field), field + ".footprint");
      scene->robots.push_back(std::move(robot));
    }
    if (scene->robots.size() < 2) {
      Fail(node, "robots",
           "object closure needs at least two robots, got " + std::to_string(scene->robots.size()));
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
      scene->rotation = interval;
      return;
    }
    const double omega_max = Number(Required(node, "omega_max", "rotation"), "rotation.omega_max");
    const double dt = Number(Required(node, "dt", "rotation"), "rotation.dt");
    if (omega_max < 0.0)
      Fail(node["omega_max"], "rotation.omega_max", "must not be negative [rad/s]");
    if (dt < 0.0) Fail(node["dt"], "rotation.dt", "must not be negative [s]");
    scene->rotation = RotationInterval::Around(theta, omega_max * dt);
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

  std::string file_;
  int document_;
  int first_line_;
  SceneDocument* out_;
};

}  // namespace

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

std::vector<SceneDocument> ParseScenes(std::string_view text, const std::string& file) {
  std::vector<SceneDocument> documents;
  int index = 0;
  for (const Chunk& chunk : SplitDocuments(text)) {
    SceneDocument doc;
    doc.document = ++index;
    try {
      const YAML::Node root = YAML::Load(chunk.text);
      if (root.IsNull()) continue;  // an empty document, e.g. after a trailing `---`
      doc.scene = DocumentParser(file, doc.document, chunk.first_line, &doc).Parse(root);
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
    SceneDocument doc;
    doc.error = SceneError{file, 0, "", "no scene documents in the file", 0, 0};
    documents.push_back(std::move(doc));
  }
  return documents;
}

std::vector<SceneDocument> LoadScenes(const std::filesystem::path& path) {
  const auto refuse = [&](const std::string& reason) {
    SceneDocument doc;
    doc.error = SceneError{path.string(), 0, "", reason, 0, 0};
    return std::vector<SceneDocument>{doc};
  };
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return refuse("is a directory, not a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return refuse(std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return refuse("cannot read the file");
  return ParseScenes(text.str(), path.string());
}

}  // namespace corral
