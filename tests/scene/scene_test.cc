// Scene files: parsed values, and one test per refused input, each checking
// that the error names the file, the document, the field and the reason.
#include "corral/scene/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "corral/scene/scene_closure.h"

namespace corral {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;

std::string Data(const std::string& name) { return std::string(CORRAL_TEST_DATA) + "/" + name; }

// The single refused document of `file` (document `index`).
SceneError RefusalOf(const std::string& file, size_t index = 0) {
  const auto docs = LoadScenes(Data(file));
  EXPECT_GT(docs.size(), index);
  if (docs.size() <= index) return {};
  EXPECT_FALSE(docs[index].scene.has_value());
  EXPECT_TRUE(docs[index].error.has_value());
  return docs[index].error.value_or(SceneError{});
}

// The error names file, document, field and reason, in fields and message.
#define EXPECT_REFUSAL(error, file_name, doc, field_path, reason_part)        \
  do {                                                                        \
    EXPECT_EQ((error).file, Data(file_name));                                 \
    EXPECT_EQ((error).document, doc);                                         \
    EXPECT_EQ((error).field, field_path);                                     \
    EXPECT_THAT((error).reason, HasSubstr(reason_part));                      \
    const std::string message = (error).Message();                            \
    EXPECT_THAT(message, HasSubstr(Data(file_name)));                         \
    EXPECT_THAT(message, HasSubstr("document " + std::to_string(doc) + ":")); \
    EXPECT_THAT(message, HasSubstr(std::string(field_path) + ": "));          \
    EXPECT_THAT(message, HasSubstr(reason_part));                             \
  } while (0)

TEST(Scene, ParsesEveryField) {
  const auto docs = LoadScenes(Data("good.yaml"));
  ASSERT_EQ(docs.size(), 1u);
  ASSERT_TRUE(docs[0].scene) << docs[0].error->Message();
  EXPECT_TRUE(docs[0].warnings.empty());
  const Scene& s = *docs[0].scene;
  EXPECT_EQ(s.name, "all-fields");
  ASSERT_EQ(s.object.kind(), Footprint::Kind::kPolygon);
  ASSERT_EQ(s.object.polygon()->size(), 4);
  EXPECT_DOUBLE_EQ(s.object.polygon()->vertex(2).x(), -0.2);
  EXPECT_DOUBLE_EQ(s.object.polygon()->vertex(2).y(), 0.1);
  EXPECT_DOUBLE_EQ(s.object_pose.t.x(), 0.5);
  EXPECT_DOUBLE_EQ(s.object_pose.t.y(), -0.25);
  EXPECT_DOUBLE_EQ(s.object_pose.theta, 0.1);
  ASSERT_EQ(s.robots.size(), 3u);
  EXPECT_EQ(s.robots[0].id, 7);
  EXPECT_EQ(s.robots[0].footprint.kind(), Footprint::Kind::kPolygon);
  EXPECT_DOUBLE_EQ(s.robots[0].pose.theta, 0.5);
  EXPECT_EQ(s.robots[1].id, 3);
  EXPECT_EQ(s.robots[1].footprint.kind(), Footprint::Kind::kCircle);
  EXPECT_DOUBLE_EQ(s.robots[1].footprint.radius(), 0.08);
  EXPECT_DOUBLE_EQ(s.robots[1].pose.theta, 0.0);  // [x, y] means theta = 0
  EXPECT_EQ(s.robots[2].footprint.kind(), Footprint::Kind::kPoint);
  EXPECT_DOUBLE_EQ(s.robots[2].pose.t.x(), 0.1);
  ASSERT_TRUE(s.rotation);  // omega_max * dt = 0.1 around theta = 0.1
  EXPECT_NEAR(s.rotation->theta_min, 0.0, 1e-12);
  EXPECT_NEAR(s.rotation->theta_max, 0.2, 1e-12);
  ASSERT_TRUE(s.goal);
  EXPECT_DOUBLE_EQ(s.goal->x(), 3.0);
  EXPECT_DOUBLE_EQ(s.goal->y(), 1.5);
  EXPECT_EQ(s.expect.caged, false);
  EXPECT_FALSE(s.expect.exact.has_value());
  EXPECT_EQ(s.expect.exact_interval, true);
}

TEST(Scene, DefaultsAndCircleObject) {
  const auto docs = ParseScenes(R"(
object: {circle: 0.1, pose: [1, 2, 0.3]}
robots:
  - {id: 1, pose: [1.2, 2], footprint: point}
  - {id: 2, pose: [0.8, 2], footprint: point}
rotation: {theta_range: [0.3, 0.3]}
)",
                                "dir/team.yaml");
  ASSERT_EQ(docs.size(), 1u);
  ASSERT_TRUE(docs[0].scene) << docs[0].error->Message();
  const Scene& s = *docs[0].scene;
  EXPECT_EQ(s.name, "team#1");
  EXPECT_EQ(s.object.kind(), Footprint::Kind::kCircle);
  EXPECT_DOUBLE_EQ(s.object.radius(), 0.1);
  EXPECT_FALSE(s.goal);
  EXPECT_DOUBLE_EQ(s.Interval().theta_min, 0.3);
  EXPECT_DOUBLE_EQ(s.Interval().theta_max, 0.3);
}

// A full turn or more is any orientation: [theta - pi, theta + pi], with a
// warning naming the field, however wide the interval was written.
TEST(Scene, AnIntervalOfAFullTurnOrMoreIsClampedWithAWarning) {
  const auto docs = ParseScenes(R"(
object: {circle: 0.1, pose: [0, 0, 0.25]}
robots: [{id: 1, pose: [0.3, 0], footprint: point}, {id: 2, pose: [-0.3, 0], footprint: point}]
rotation: {omega_max: 1, dt: 1e10}
---
object: {circle: 0.1, pose: [0, 0, 0.25]}
robots: [{id: 1, pose: [0.3, 0], footprint: point}, {id: 2, pose: [-0.3, 0], footprint: point}]
rotation: {theta_range: [-1e10, 1e10]}
---
object: {circle: 0.1, pose: [0, 0, 0.25]}
robots: [{id: 1, pose: [0.3, 0], footprint: point}, {id: 2, pose: [-0.3, 0], footprint: point}]
rotation: {theta_range: [-3, 3]}
)",
                                "wide.yaml");
  ASSERT_EQ(docs.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(docs[k].scene) << docs[k].error->Message();
    ASSERT_TRUE(docs[k].scene->rotation);
    EXPECT_NEAR(docs[k].scene->rotation->theta_min, 0.25 - kPi, 1e-12);
    EXPECT_NEAR(docs[k].scene->rotation->theta_max, 0.25 + kPi, 1e-12);
    ASSERT_EQ(docs[k].warnings.size(), 1u);
    EXPECT_EQ(docs[k].warnings[0].field, k == 0 ? "rotation" : "rotation.theta_range");
    EXPECT_THAT(docs[k].warnings[0].Message(), HasSubstr("full turn"));
  }
  // Narrower than a turn: kept as written, without a word.
  ASSERT_TRUE(docs[2].scene) << docs[2].error->Message();
  EXPECT_DOUBLE_EQ(docs[2].scene->rotation->theta_min, -3.0);
  EXPECT_DOUBLE_EQ(docs[2].scene->rotation->theta_max, 3.0);
  EXPECT_TRUE(docs[2].warnings.empty());
}

// Robot ids follow one rule everywhere (keys, datasets, DDS): >= 1.
TEST(Scene, ARobotIdBelowOneIsRefused) {
  for (const char* id : {"-7", "0"}) {
    const auto docs = ParseScenes(std::string(R"(
object: {circle: 0.1, pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.3, 0], footprint: point}, {id: )") +
                                      id + ", pose: [-0.3, 0], footprint: point}]\n",
                                  "ids.yaml");
    ASSERT_EQ(docs.size(), 1u);
    ASSERT_TRUE(docs[0].error) << id;
    EXPECT_EQ(docs[0].error->field, "robots[1].id");
    EXPECT_THAT(docs[0].error->reason, HasSubstr("a robot id is an integer >= 1")) << id;
  }
}

TEST(Scene, IntervalIsTheObjectSliceWithoutRotation) {
  Scene s;
  s.object_pose = Pose2(0, 0, 0.7);
  EXPECT_DOUBLE_EQ(s.Interval().theta_min, 0.7);
  EXPECT_DOUBLE_EQ(s.Interval().theta_max, 0.7);
}

TEST(Scene, RefusesMissingField) {
  const SceneError e = RefusalOf("missing-field.yaml");
  EXPECT_REFUSAL(e, "missing-field.yaml", 1, "robots[1].pose", "missing required field");
  EXPECT_EQ(e.line, 4);
}

TEST(Scene, RefusesMissingObject) {
  const auto docs = ParseScenes("robots: []\n", "x.yaml");
  ASSERT_TRUE(docs[0].error);
  EXPECT_EQ(docs[0].error->field, "object");
  EXPECT_THAT(docs[0].error->reason, HasSubstr("missing"));
}

TEST(Scene, RefusesNonConvexPolygon) {
  const SceneError e = RefusalOf("non-convex.yaml");
  EXPECT_REFUSAL(e, "non-convex.yaml", 1, "object.polygon", "convex");
  EXPECT_THAT(e.reason, HasSubstr("vertex"));
  EXPECT_EQ(e.line, 2);
}

TEST(Scene, RefusesClockwisePolygon) {
  const SceneError e = RefusalOf("clockwise.yaml");
  EXPECT_REFUSAL(e, "clockwise.yaml", 1, "robots[1].footprint.polygon", "clockwise");
  EXPECT_EQ(e.line, 6);
}

TEST(Scene, RefusesDegeneratePolygon) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0, 0], [0.1, 0], [0.2, 0]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
)",
                                "x.yaml");
  ASSERT_TRUE(docs[0].error);
  EXPECT_EQ(docs[0].error->field, "object.polygon");
  EXPECT_FALSE(docs[0].error->reason.empty());
}

TEST(Scene, RefusesDuplicateRobotId) {
  const SceneError e = RefusalOf("duplicate-id.yaml");
  EXPECT_REFUSAL(e, "duplicate-id.yaml", 1, "robots[2].id", "duplicate robot id 1");
  EXPECT_THAT(e.reason, HasSubstr("robots[0]"));
}

TEST(Scene, RefusesFewerThanTwoRobots) {
  const SceneError e = RefusalOf("one-robot.yaml");
  EXPECT_REFUSAL(e, "one-robot.yaml", 1, "robots", "at least two robots");
}

TEST(Scene, RefusesNaN) {
  const SceneError e = RefusalOf("not-finite.yaml", 0);
  EXPECT_REFUSAL(e, "not-finite.yaml", 1, "robots[0].pose[1]", "finite");
}

TEST(Scene, RefusesInfinity) {
  const SceneError e = RefusalOf("not-finite.yaml", 1);
  EXPECT_REFUSAL(e, "not-finite.yaml", 2, "robots[1].footprint.circle", "finite");
  EXPECT_EQ(e.line, 10);
}

TEST(Scene, RefusesThetaRangeWithoutObjectTheta) {
  const SceneError e = RefusalOf("theta-range.yaml");
  EXPECT_REFUSAL(e, "theta-range.yaml", 1, "rotation.theta_range", "does not contain");
  EXPECT_THAT(e.reason, HasSubstr("0.5"));
}

TEST(Scene, RefusesReversedThetaRange) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
rotation: {theta_range: [0.2, -0.2]}
)",
                                "x.yaml");
  ASSERT_TRUE(docs[0].error);
  EXPECT_EQ(docs[0].error->field, "rotation.theta_range");
  EXPECT_THAT(docs[0].error->reason, HasSubstr("exceeds"));
}

TEST(Scene, RefusesNegativeRates) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
rotation: {omega_max: -1, dt: 0.1}
)",
                                "x.yaml");
  ASSERT_TRUE(docs[0].error);
  EXPECT_EQ(docs[0].error->field, "rotation.omega_max");
}

TEST(Scene, RefusesBadCircleAndFootprint) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: {circle: 0}}, {id: 2, pose: [2, 0], footprint: point}]
---
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: dot}, {id: 2, pose: [2, 0], footprint: point}]
---
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], circle: 0.1, pose: [0, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
)",
                                "x.yaml");
  ASSERT_EQ(docs.size(), 3u);
  ASSERT_TRUE(docs[0].error && docs[1].error && docs[2].error);
  EXPECT_EQ(docs[0].error->field, "robots[0].footprint.circle");
  EXPECT_THAT(docs[0].error->reason, HasSubstr("positive"));
  EXPECT_EQ(docs[1].error->field, "robots[0].footprint");
  EXPECT_THAT(docs[1].error->reason, HasSubstr("'dot'"));
  EXPECT_EQ(docs[2].error->field, "object");
  EXPECT_THAT(docs[2].error->reason, HasSubstr("not both"));
}

TEST(Scene, RefusesNonNumbersAndDuplicateKeys) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, zero, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
---
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots: [{id: 1.5, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
---
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0], pose: [1, 0, 0]}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
)",
                                "x.yaml");
  ASSERT_EQ(docs.size(), 3u);
  ASSERT_TRUE(docs[0].error && docs[1].error && docs[2].error);
  EXPECT_EQ(docs[0].error->field, "object.pose[1]");
  EXPECT_THAT(docs[0].error->reason, HasSubstr("'zero'"));
  EXPECT_EQ(docs[1].error->field, "robots[0].id");
  EXPECT_THAT(docs[1].error->reason, HasSubstr("integer"));
  EXPECT_EQ(docs[2].error->field, "object.pose");
  EXPECT_THAT(docs[2].error->reason, HasSubstr("duplicate key"));
}

TEST(Scene, SyntaxErrorRefusesOnlyItsDocumentWithLineAndColumn) {
  const auto docs = LoadScenes(Data("syntax-error.yaml"));
  ASSERT_EQ(docs.size(), 3u);
  ASSERT_TRUE(docs[0].scene);
  EXPECT_EQ(docs[0].scene->name, "first");
  ASSERT_TRUE(docs[1].error);
  const SceneError& e = *docs[1].error;
  EXPECT_EQ(e.file, Data("syntax-error.yaml"));
  EXPECT_EQ(e.document, 2);
  EXPECT_THAT(e.reason, HasSubstr("YAML syntax error"));
  EXPECT_GE(e.line, 8);  // line numbers count from the top of the file
  EXPECT_LE(e.line, 10);
  EXPECT_GT(e.column, 0);
  EXPECT_THAT(e.Message(), HasSubstr(Data("syntax-error.yaml") + ":" + std::to_string(e.line) +
                                     ":" + std::to_string(e.column) + ": document 2: "));
  ASSERT_TRUE(docs[2].scene);
  EXPECT_EQ(docs[2].scene->name, "third");
  EXPECT_EQ(docs[2].document, 3);
}

TEST(Scene, OneBadDocumentLeavesTheOthersAnswered) {
  const auto docs = LoadScenes(Data("one-bad-of-three.yaml"));
  ASSERT_EQ(docs.size(), 3u);  // the trailing `---` opens no scene
  ASSERT_TRUE(docs[0].scene);
  EXPECT_EQ(docs[0].scene->name, "square-caged");
  const SceneError e = docs[1].error.value_or(SceneError{});
  EXPECT_REFUSAL(e, "one-bad-of-three.yaml", 2, "robots[1].footprint", "missing required field");
  ASSERT_TRUE(docs[2].scene);
  EXPECT_EQ(docs[2].scene->name, "square-open");
}

TEST(Scene, UnknownKeysWarnAndScenarioKeysAreQuiet) {
  const auto docs = ParseScenes(R"(
object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0], texture: red}
robots: [{id: 1, pose: [1, 0], footprint: point}, {id: 2, pose: [2, 0], footprint: point}]
controller: {k1: 1.0}
duration: 10
speed: 3
)",
                                "x.yaml");
  ASSERT_TRUE(docs[0].scene);
  ASSERT_EQ(docs[0].warnings.size(), 2u);
  EXPECT_EQ(docs[0].warnings[0].field, "speed");  // mappings iterate in file order
  EXPECT_EQ(docs[0].warnings[1].field, "object.texture");
  EXPECT_THAT(docs[0].warnings[0].reason, HasSubstr("unknown key"));
}

TEST(Scene, UnreadableOrEmptyFile) {
  const auto missing = LoadScenes(Data("no-such-file.yaml"));
  ASSERT_EQ(missing.size(), 1u);
  ASSERT_TRUE(missing[0].error);
  EXPECT_EQ(missing[0].error->document, 0);
  EXPECT_THAT(missing[0].error->Message(), HasSubstr("no-such-file.yaml: cannot open"));
  const auto empty = ParseScenes("# nothing\n---\n", "empty.yaml");
  ASSERT_EQ(empty.size(), 1u);
  ASSERT_TRUE(empty[0].error);
  EXPECT_THAT(empty[0].error->reason, HasSubstr("no scene documents"));
}

TEST(Scene, ExpectationMismatchIsReported) {
  SceneClosure closure;
  closure.team.caged = true;
  closure.exact = true;
  SceneExpectation expect;
  expect.caged = true;
  std::string why;
  EXPECT_TRUE(closure.MeetsExpectation(expect, &why));
  expect.exact_interval = true;
  EXPECT_FALSE(closure.MeetsExpectation(expect, &why));
  EXPECT_THAT(why, HasSubstr("exact_interval is false, expected true"));
}

}  // namespace
}  // namespace corral
