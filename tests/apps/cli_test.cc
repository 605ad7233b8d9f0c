// The `corral` command line: JSON lines of `corral closure` (parsed by an
// independent reader), exit statuses, figures, `corral demo`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "corral/apps/commands.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A JSON value and a strict recursive-descent reader for it.
struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<Json> array;
  std::vector<std::pair<std::string, Json>> object;  // in file order

  std::vector<std::string> Keys() const {
    std::vector<std::string> keys;
    for (const auto& [k, v] : object) keys.push_back(k);
    return keys;
  }
  const Json& operator[](const std::string& key) const {
    for (const auto& [k, v] : object) {
      if (k == key) return v;
    }
    static const Json missing;
    ADD_FAILURE() << "no key " << key;
    return missing;
  }
};

class JsonReader {
 public:
  explicit JsonReader(std::string text) : s_(std::move(text)) {}

  // Parses the whole text as one value; false on any syntax error.
  bool Read(Json* out) {
    if (!Value(out)) return false;
    Space();
    return i_ == s_.size();
  }

 private:
  void Space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool Literal(const char* word) {
    const std::string w = word;
    if (s_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  bool String(std::string* out) {
    if (s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      const char c = s_[i_];
      if (c == '"') {
        ++i_;
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c == '\\') {
        if (++i_ >= s_.size()) return false;
        const char e = s_[i_];
        if (e == 'u') {
          if (i_ + 4 >= s_.size()) return false;
          *out += static_cast<char>(std::stoi(s_.substr(i_ + 1, 4), nullptr, 16));
          i_ += 4;
        } else {
          const std::string from = "\"\\/bfnrt", to = "\"\\/\b\f\n\r\t";
          const size_t k = from.find(e);
          if (k == std::string::npos) return false;
          *out += to[k];
        }
      } else {
        *out += c;
      }
    }
    return false;
  }
  bool Value(Json* out) {
    Space();
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') {
      out->type = Json::Type::kObject;
      ++i_;
      Space();
      if (s_[i_] == '}') return ++i_, true;
      while (true) {
        Space();
        std::string key;
        if (!String(&key)) return false;
        Space();
        if (s_[i_++] != ':') return false;
        Json v;
        if (!Value(&v)) return false;
        out->object.emplace_back(key, std::move(v));
        Space();
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        return s_[i_++] == '}';
      }
    }
    if (c == '[') {
      out->type = Json::Type::kArray;
      ++i_;
      Space();
      if (s_[i_] == ']') return ++i_, true;
      while (true) {
        Json v;
        if (!Value(&v)) return false;
        out->array.push_back(std::move(v));
        Space();
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        return s_[i_++] == ']';
      }
    }
    if (c == '"') {
      out->type = Json::Type::kString;
      return String(&out->string);
    }
    if (Literal("true") || Literal("false")) {
      out->type = Json::Type::kBool;
      out->boolean = s_[i_ - 1] == 'e' && s_[i_ - 2] == 'u';
      return true;
    }
    if (Literal("null")) return true;
    size_t used = 0;
    try {
      out->number = std::stod(s_.substr(i_), &used);
    } catch (...) {
      return false;
    }
    out->type = Json::Type::kNumber;
    i_ += used;
    return used > 0;
  }

  std::string s_;
  size_t i_ = 0;
};

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<Json> JsonLines(const std::string& text) {
  std::vector<Json> values;
  for (const std::string& line : Lines(text)) {
    Json v;
    EXPECT_TRUE(JsonReader(line).Read(&v)) << "not JSON: " << line;
    values.push_back(std::move(v));
  }
  return values;
}

std::string Example(const std::string& name) {
  return std::string(CORRAL_SOURCE_DIR) + "/examples/" + name;
}
std::string Data(const std::string& name) { return std::string(CORRAL_TEST_DATA) + "/" + name; }

// A fresh folder per test, removed afterwards.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("corral-cli-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  int Closure(const ClosureCommand& command) {
    out_.str("");
    err_.str("");
    return RunClosure(command, out_, err_);
  }
  int Main(std::vector<std::string> args) {
    out_.str("");
    err_.str("");
    args.insert(args.begin(), "corral");
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    return RunMain(static_cast<int>(argv.size()), argv.data(), out_, err_);
  }

  fs::path dir_;
  std::ostringstream out_, err_;
};

void ExpectPng(const fs::path& path) {
  ASSERT_TRUE(fs::exists(path)) << path;
  std::ifstream in(path, std::ios::binary);
  std::string head(8, '\0');
  in.read(head.data(), 8);
  EXPECT_EQ(head, std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(fs::file_size(path), 10000u);  // a real figure, not an empty canvas
}

TEST_F(CliTest, ClosureJsonHasExactlyTheDesignFields) {
  ClosureCommand c;
  c.file = Example("figure3.yaml");
  c.json = true;
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  const auto lines = JsonLines(out_.str());
  ASSERT_EQ(lines.size(), 1u);
  const Json& j = lines[0];
  ASSERT_EQ(j.type, Json::Type::kObject);
  EXPECT_THAT(j.Keys(), ElementsAre("name", "caged", "exact", "exact_interval", "robots"));
  EXPECT_EQ(j["name"].string, "figure3");
  EXPECT_EQ(j["caged"].type, Json::Type::kBool);
  EXPECT_TRUE(j["caged"].boolean);
  EXPECT_TRUE(j["exact"].boolean);
  EXPECT_TRUE(j["exact_interval"].boolean);
  ASSERT_EQ(j["robots"].array.size(), 4u);
  std::vector<int> ids;
  for (const Json& r : j["robots"].array) {
    EXPECT_THAT(r.Keys(), ElementsAre("id", "left", "right", "satisfied", "margin"));
    EXPECT_EQ(r["margin"].type, Json::Type::kNumber);
    EXPECT_TRUE(r["satisfied"].boolean);
    EXPECT_LT(r["margin"].number, 0.0);  // satisfied means a negative margin [m]
    ids.push_back(static_cast<int>(r["id"].number));
  }
  // Counter-clockwise ring: each robot's right neighbour is the next one.
  const auto& robots = j["robots"].array;
  for (size_t k = 0; k < robots.size(); ++k) {
    EXPECT_EQ(robots[k]["right"].number, robots[(k + 1) % robots.size()]["id"].number);
    EXPECT_EQ(robots[(k + 1) % robots.size()]["left"].number, robots[k]["id"].number);
  }
  std::sort(ids.begin(), ids.end());
  EXPECT_THAT(ids, ElementsAre(1, 2, 3, 4));
}

TEST_F(CliTest, ClosureAnswersEveryDocument) {
  ClosureCommand c;
  c.file = Example("figure4.yaml");
  c.json = true;
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  const auto lines = JsonLines(out_.str());
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["name"].string, "figure4-six-robots");
  EXPECT_EQ(lines[0]["robots"].array.size(), 6u);
  EXPECT_EQ(lines[1]["robots"].array.size(), 4u);
  EXPECT_TRUE(lines[1]["exact"].boolean);   // removing R3 and R5 keeps closure
  EXPECT_FALSE(lines[2]["caged"].boolean);  // sufficient, not necessary
  EXPECT_TRUE(lines[2]["exact"].boolean);
}

TEST_F(CliTest, RefusedDocumentGivesStatusTwoAndTheOthersAreAnswered) {
  ClosureCommand c;
  c.file = Data("one-bad-of-three.yaml");
  c.json = true;
  EXPECT_EQ(Closure(c), kExitRefused);
  const auto lines = JsonLines(out_.str());
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["name"].string, "square-caged");
  EXPECT_TRUE(lines[0]["caged"].boolean);
  EXPECT_EQ(lines[1]["name"].string, "square-open");
  EXPECT_FALSE(lines[1]["caged"].boolean);
  EXPECT_FALSE(lines[1]["exact"].boolean);
  const std::string err = err_.str();
  EXPECT_THAT(err, HasSubstr(Data("one-bad-of-three.yaml")));
  EXPECT_THAT(err, HasSubstr("document 2"));
  EXPECT_THAT(err, HasSubstr("robots[1].footprint"));
  EXPECT_THAT(err, HasSubstr("missing required field"));
}

// Intervals far wider than a turn are any orientation: every document is
// answered, as one turn would be, with a warning that says so.
TEST_F(CliTest, ClosureAnswersAnIntervalFarWiderThanATurn) {
  const std::string figure3 = R"(object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.222, 0.104], footprint: point}
  - {id: 2, pose: [-0.088, 0.218], footprint: point}
  - {id: 3, pose: [-0.234, -0.072], footprint: point}
  - {id: 4, pose: [0.073, -0.223], footprint: point}
)";
  const fs::path file = dir_ / "wide.yaml";
  std::ofstream(file) << "name: rate\n"
                      << figure3 << "rotation: {omega_max: 1, dt: 1e10}\n---\nname: range\n"
                      << figure3 << "rotation: {theta_range: [-1e10, 1e10]}\n---\nname: turn\n"
                      << figure3 << "rotation: {theta_range: [-3.14159265358979, 3.1416]}\n"
                      << "---\nname: circle\nobject: {circle: 0.1, pose: [0, 0, 0]}\n"
                      << "robots: [{id: 1, pose: [0.3, 0], footprint: point},"
                      << " {id: 2, pose: [-0.3, 0], footprint: point}]\n"
                      << "rotation: {omega_max: 1, dt: 1e10}\n";
  ClosureCommand c;
  c.file = file;
  c.json = true;
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  const auto lines = JsonLines(out_.str());
  ASSERT_EQ(lines.size(), 4u) << err_.str();
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(lines[k]["caged"].boolean, lines[2]["caged"].boolean) << k;
    EXPECT_EQ(lines[k]["exact"].boolean, lines[2]["exact"].boolean) << k;
    EXPECT_EQ(lines[k]["exact_interval"].boolean, lines[2]["exact_interval"].boolean) << k;
    for (size_t r = 0; r < 4; ++r) {
      EXPECT_NEAR(lines[k]["robots"].array[r]["margin"].number,
                  lines[2]["robots"].array[r]["margin"].number, 1e-9);
    }
  }
  EXPECT_FALSE(lines[3]["caged"].boolean);  // two points never cage
  const std::string err = err_.str();
  EXPECT_THAT(err, HasSubstr("document 1: rotation: "));
  EXPECT_THAT(err, HasSubstr("document 2: rotation.theta_range: "));
  EXPECT_THAT(err, HasSubstr("document 4: rotation: "));
  EXPECT_THAT(err, HasSubstr("full turn"));
}

TEST_F(CliTest, EveryBadInputIsRefusedWithStatusTwo) {
  for (const char* file :
       {"missing-field.yaml", "non-convex.yaml", "clockwise.yaml", "duplicate-id.yaml",
        "one-robot.yaml", "not-finite.yaml", "theta-range.yaml", "no-such-file.yaml"}) {
    ClosureCommand c;
    c.file = Data(file);
    EXPECT_EQ(Closure(c), kExitRefused) << file;
    EXPECT_EQ(out_.str(), "") << file;
    EXPECT_THAT(err_.str(), HasSubstr(std::string("error: ") + Data(file))) << file;
  }
}

TEST_F(CliTest, TableShowsVerdictAndRobots) {
  ClosureCommand c;
  c.file = Example("not-caged.yaml");
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  const auto lines = Lines(out_.str());
  ASSERT_GE(lines.size(), 6u);
  EXPECT_THAT(lines[0], HasSubstr("not-caged: NOT caged"));
  EXPECT_THAT(lines[0], HasSubstr("oracle: not caged"));
  EXPECT_THAT(out_.str(), HasSubstr("margin [m]"));
}

TEST_F(CliTest, PlotWritesPngAndSvgWithoutLeftovers) {
  ClosureCommand c;
  c.file = Example("triangle-3-rect.yaml");
  c.json = true;
  c.plot = dir_ / "tri.png";
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  ExpectPng(dir_ / "tri.png");
  c.plot = dir_ / "tri.svg";
  c.method = PolygonMethod::kVirtualPoints;
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  std::ifstream in(dir_ / "tri.svg");
  const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("</svg>"));
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    ++files;
    EXPECT_NE(entry.path().filename().string()[0], '.') << "temporary file left behind";
  }
  EXPECT_EQ(files, 2u);
}

TEST_F(CliTest, PlotPerDocumentAndBadExtension) {
  ClosureCommand c;
  c.file = Data("one-bad-of-three.yaml");
  c.plot = dir_ / "scene.png";
  c.plot_robot = 2;
  EXPECT_EQ(Closure(c), kExitRefused);
  ExpectPng(dir_ / "scene-1.png");
  EXPECT_FALSE(fs::exists(dir_ / "scene-2.png"));
  ExpectPng(dir_ / "scene-3.png");

  // A format or a folder that cannot be written is refused before any work:
  // no verdict printed, no file.
  c.file = Example("figure3.yaml");
  c.plot = dir_ / "figure.jpg";
  EXPECT_EQ(Closure(c), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--plot: " + (dir_ / "figure.jpg").string() +
                                    ": writes .png or .svg only, not '.jpg'"));
  EXPECT_EQ(out_.str(), "");
  EXPECT_FALSE(fs::exists(dir_ / "figure.jpg"));
  c.plot = dir_ / "no-such-dir" / "figure.png";
  EXPECT_EQ(Closure(c), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("cannot write: no folder"));
  EXPECT_EQ(out_.str(), "");
  // The same check before `simulate`, `replay` and `calibrate` do their work.
  EXPECT_EQ(Main({"simulate", Example("scenarios/triangle-3-rect.yaml"), "--plot",
                  (dir_ / "run.jpg").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("writes .png or .svg only, not '.jpg'"));
  EXPECT_EQ(Main({"replay", "--plot", (dir_ / "replay.svg").string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("writes .png only, not '.svg'"));
  EXPECT_EQ(Main({"calibrate", "--model", "omni", "--target", Example("figure3.yaml"),
                  Example("figure3.yaml"), "--report", (dir_ / "report.jpg").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--report: " + (dir_ / "report.jpg").string() +
                                    ": writes .png only, not '.jpg'"));
  for (const char* name : {"run.jpg", "replay.svg", "report.jpg"}) {
    EXPECT_FALSE(fs::exists(dir_ / name)) << name;
  }
}

TEST_F(CliTest, JsonEscapesNames) {
  const fs::path file = dir_ / "quoted.yaml";
  std::ofstream(file) << R"(name: 'say "hi" \ tab	end'
object: {polygon: [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.15, 0], footprint: point}, {id: 2, pose: [-0.15, 0], footprint: point}]
)";
  ClosureCommand c;
  c.file = file;
  c.json = true;
  ASSERT_EQ(Closure(c), kExitOk) << err_.str();
  const auto lines = JsonLines(out_.str());
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["name"].string, "say \"hi\" \\ tab\tend");
}

TEST_F(CliTest, DemoAnswersEveryExampleAsExpected) {
  DemoCommand d;
  d.out_dir = dir_ / "demo";
  ASSERT_EQ(RunDemo(d, out_, err_), kExitOk) << out_.str() << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("every verdict as expected"));
  size_t pngs = 0;
  for (const auto& entry : fs::directory_iterator(dir_ / "demo")) {
    ExpectPng(entry.path());
    ++pngs;
  }
  size_t scenes = 0;
  for (const auto& line : Lines(out_.str())) {
    if (line.find(".png") != std::string::npos) {
      ++scenes;
      EXPECT_THAT(line, HasSubstr(" ok "));
    }
  }
  EXPECT_GE(pngs, 6u);
  EXPECT_EQ(pngs, scenes);
  EXPECT_TRUE(fs::exists(dir_ / "demo" / "figure3.png"));
  EXPECT_TRUE(fs::exists(dir_ / "demo" / "figure4-2.png"));
}

TEST_F(CliTest, DemoRefusesAFolderWithoutScenes) {
  DemoCommand d;
  d.examples = dir_;
  d.out_dir = dir_ / "demo";
  EXPECT_EQ(RunDemo(d, out_, err_), kExitFailure);
  EXPECT_THAT(err_.str(), HasSubstr("no example scenes"));
}

TEST_F(CliTest, DemoReportsAMismatchedExpectation) {
  fs::create_directories(dir_ / "ex");
  std::ofstream(dir_ / "ex" / "wrong.yaml") << R"(
object: {polygon: [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.15, 0], footprint: point}, {id: 2, pose: [-0.15, 0], footprint: point}]
expect: {caged: true}
)";
  DemoCommand d;
  d.examples = dir_ / "ex";
  d.out_dir = dir_ / "demo";
  EXPECT_EQ(RunDemo(d, out_, err_), kExitFailure);
  EXPECT_THAT(out_.str(), HasSubstr("MISMATCH"));
  EXPECT_THAT(err_.str(), HasSubstr("caged is false, expected true"));
}

TEST_F(CliTest, CommandLine) {
  EXPECT_EQ(Main({"--version"}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("corral 0."));
  EXPECT_EQ(Main({"--help"}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("closure"));
  EXPECT_THAT(out_.str(), HasSubstr("demo"));
  EXPECT_EQ(Main({"closure", "--help"}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("--plot"));
  EXPECT_THAT(out_.str(), HasSubstr("margin [m]"));
  EXPECT_NE(Main({}), 0);
  EXPECT_NE(Main({"closure"}), 0);
  EXPECT_NE(Main({"closure", Example("figure3.yaml"), "--method", "sideways"}), 0);
  EXPECT_EQ(Main({"closure", Example("figure3.yaml"), "--json", "--method", "virtual"}), 0);
  EXPECT_EQ(JsonLines(out_.str()).size(), 1u);
  EXPECT_EQ(Main({"closure", Data("one-robot.yaml")}), kExitRefused);
}

// The conservative Proposition 3 test never accepts a scene the exact pair
// test rejects, and neither accepts one the oracle rejects, on the examples.
TEST_F(CliTest, VirtualMethodIsNoBolderOnTheExamples) {
  for (const auto& entry : fs::directory_iterator(std::string(CORRAL_SOURCE_DIR) + "/examples")) {
    if (entry.path().extension() != ".yaml") continue;
    for (const SceneDocument& doc : LoadScenes(entry.path())) {
      ASSERT_TRUE(doc.scene) << doc.error->Message();
      ClosureOptions exact, virtual_points;
      virtual_points.method = PolygonMethod::kVirtualPoints;
      const SceneClosure e = EvaluateClosure(*doc.scene, exact);
      const SceneClosure v = EvaluateClosure(*doc.scene, virtual_points);
      EXPECT_TRUE(!v.team.caged || e.team.caged) << doc.scene->name;
      EXPECT_TRUE(!e.team.caged || e.exact_interval) << doc.scene->name;
    }
  }
}

}  // namespace
}  // namespace corral
