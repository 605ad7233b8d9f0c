// Team files: defaults, explicit looks, refusals naming the field, the
// complete writer's round trip and the tag corners' geometry.
#include "corral/scene/team.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Geometry>

namespace corral {
namespace {

using ::testing::HasSubstr;

constexpr const char* kTriangle = R"(name: tri
object:
  polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0.1, 0.2, 0.3]
robots:
  - {id: 7, pose: [0.6, 0, 0], footprint: {circle: 0.08}}
  - {id: 3, pose: [-0.4, 0.5, 1], footprint: point}
  - {id: 5, pose: [-0.4, -0.5, 2], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
goal: [2, 0]
)";

Team ParseOne(const std::string& text) {
  const auto docs = ParseTeams(text, "team.yaml");
  EXPECT_EQ(docs.size(), 1u);
  if (docs.empty() || !docs[0].team) {
    ADD_FAILURE() << (docs.empty() || !docs[0].error ? "no document" : docs[0].error->Message());
    return {};
  }
  return *docs[0].team;
}

SceneError RefusalOf(const std::string& text) {
  const auto docs = ParseTeams(text, "team.yaml");
  EXPECT_EQ(docs.size(), 1u);
  EXPECT_FALSE(docs[0].team.has_value());
  return docs[0].error.value_or(SceneError{});
}

TEST(Team, DefaultsGiveDistinctCollarsAndATagPerFace) {
  const Team team = ParseOne(kTriangle);
  ASSERT_EQ(team.robots.size(), 3u);
  EXPECT_EQ(team.robots[0].id, 7);
  EXPECT_EQ(team.robots[2].id, 5);
  EXPECT_NE(team.robots[0].collar.colour, team.robots[1].collar.colour);
  EXPECT_NE(team.robots[1].collar.colour, team.robots[2].collar.colour);
  EXPECT_DOUBLE_EQ(team.robots[0].collar.MidHeight(), 0.185);
  EXPECT_EQ(team.object.tags.ids, (std::vector<int>{0, 1, 2}));
  // The shortest face is 0.52 m, the height 0.2 m: size = 0.2 / 1.4.
  EXPECT_NEAR(team.object.tags.size, 0.2 / 1.4, 1e-12);
  ASSERT_NE(team.Robot(3), nullptr);
  EXPECT_EQ(team.Robot(4), nullptr);
}

TEST(Team, ExplicitLooksAreRead) {
  const Team team = ParseOne(std::string(kTriangle) + R"(goal_marker: {radius: 0.2, rgb: [1, 2, 3]}
)");
  EXPECT_DOUBLE_EQ(team.goal_marker.radius, 0.2);
  EXPECT_EQ(team.goal_marker.colour, (Rgb{1, 2, 3}));
  const Team t2 = ParseOne(R"(object:
  polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0, 0, 0]
  height: 0.3
  tags: {family: tag25h9, size: 0.12, margin: 0.01, ids: [4, -1]}
robots:
  - id: 1
    pose: [0.6, 0, 0]
    footprint: point
    height: 0.4
    collar: {rgb: [10, 200, 30], z: [0.3, 0.35], hsv: {h: [350, 10], s: [0.5, 1], v: [0.2, 1]}}
    camera: {height: 0.5, yaw: 0.25}
  - {id: 2, pose: [-0.6, 0, 0], footprint: point}
)");
  EXPECT_EQ(t2.object.tags.family, "tag25h9");
  EXPECT_EQ(t2.object.tags.ids, (std::vector<int>{4, -1}));
  EXPECT_DOUBLE_EQ(t2.object.height, 0.3);
  const RobotLook& r = t2.robots[0];
  EXPECT_EQ(r.collar.colour, (Rgb{10, 200, 30}));
  ASSERT_TRUE(r.collar.hsv.has_value());
  EXPECT_DOUBLE_EQ(r.collar.hsv->h_min, 350);  // wraps through 0
  EXPECT_DOUBLE_EQ(r.camera_height, 0.5);
  EXPECT_DOUBLE_EQ(r.camera_yaw, 0.25);
  EXPECT_EQ(ObjectTags(t2).size(), 1u);
}

TEST(Team, WriterRoundTrips) {
  Team team = ParseOne(kTriangle);
  team.robots[1].collar.hsv = HsvRange{340, 20, 0.4, 1, 0.1, 0.95};
  team.robots[2].camera_yaw = 0.1 + 1e-13;  // needs all 17 digits
  const std::string yaml = TeamYaml(team);
  const Team back = ParseOne(yaml);
  EXPECT_EQ(TeamYaml(back), yaml);
  EXPECT_EQ(back.robots[2].camera_yaw, team.robots[2].camera_yaw);
  EXPECT_EQ(back.robots[1].collar.hsv, team.robots[1].collar.hsv);
  EXPECT_EQ(back.scene.robots[2].pose.theta, team.scene.robots[2].pose.theta);
  EXPECT_EQ(back.object.tags.size, team.object.tags.size);
}

// Corners lie on their face's plane at the layout's size, centred on the
// face, counter-clockwise as seen from outside (the AprilTag order).
TEST(Team, TagCornersSitOnTheirFaces) {
  const Team team = ParseOne(kTriangle);
  const auto tags = ObjectTags(team);
  ASSERT_EQ(tags.size(), 3u);
  const ConvexPolygon& p = *team.scene.object.polygon();
  for (const ObjectTag& t : tags) {
    const Vec2 a = p.vertex(t.face), b = p.vertex((t.face + 1) % p.size());
    const Vec2 along = (b - a).normalized();
    const Eigen::Vector3d outward(along.y(), -along.x(), 0);  // CCW polygon
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& c : t.corners_in_object) {
      const Vec2 xy = c.head<2>();
      EXPECT_NEAR((xy - a).x() * along.y() - (xy - a).y() * along.x(), 0,
                  1e-12);  // on the edge line
      centre += c / 4;
    }
    EXPECT_NEAR((centre.head<2>() - (a + b) / 2).norm(), 0, 1e-12);
    EXPECT_NEAR(centre.z(), team.object.height / 2, 1e-12);
    EXPECT_NEAR((t.corners_in_object[1] - t.corners_in_object[0]).norm(), team.object.tags.size,
                1e-12);
    // Seen from outside, 0 -> 1 -> 2 turns counter-clockwise.
    const Eigen::Vector3d n = (t.corners_in_object[1] - t.corners_in_object[0])
                                  .cross(t.corners_in_object[2] - t.corners_in_object[1]);
    EXPECT_GT(n.dot(outward), 0);
  }
}

// A round object wears flat tag plates on the regular polygon inscribed in
// its circle: 8 by default, or one face per id given; the writer keeps them.
TEST(Team, ACircularObjectWearsItsTagsOnAnInscribedPolygon) {
  const std::string robots = R"(robots:
  - {id: 1, pose: [0.6, 0, 0], footprint: {circle: 0.1}}
  - {id: 2, pose: [-0.6, 0, 0], footprint: {circle: 0.1}}
)";
  const Team team = ParseOne("object: {circle: 0.25, pose: [0, 0, 0]}\n" + robots);
  const std::optional<ConvexPolygon> p = TaggedPolygon(team);
  ASSERT_TRUE(p);
  ASSERT_EQ(p->size(), 8);
  for (const Vec2& v : p->vertices()) EXPECT_NEAR(v.norm(), 0.25, 1e-12);
  EXPECT_NEAR(p->vertex(0).y(), 0, 1e-12);
  EXPECT_EQ(team.object.tags.ids, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  const double face = 2 * 0.25 * std::sin(std::numbers::pi / 8);
  EXPECT_NEAR(team.object.tags.size, std::min(face, team.object.height) / 1.4, 1e-12);
  const auto tags = ObjectTags(team);
  ASSERT_EQ(tags.size(), 8u);
  for (const ObjectTag& t : tags) {
    // Every corner on its face: at the face's distance from the centre along
    // the face normal, inside the circle.
    const double normal_angle = (2 * t.face + 1) * std::numbers::pi / 8;
    const Vec2 n(std::cos(normal_angle), std::sin(normal_angle));
    for (const auto& c : t.corners_in_object) {
      EXPECT_NEAR(c.head<2>().dot(n), 0.25 * std::cos(std::numbers::pi / 8), 1e-12);
      EXPECT_LT(c.head<2>().norm(), 0.25);
    }
  }
  EXPECT_EQ(TeamYaml(ParseOne(TeamYaml(team))), TeamYaml(team));

  const Team six = ParseOne(
      "object: {circle: 0.25, pose: [0, 0, 0], tags: {ids: [5, -1, 7, 8, -1, 9]}}\n" + robots);
  ASSERT_EQ(TaggedPolygon(six)->size(), 6);
  EXPECT_EQ(ObjectTags(six).size(), 4u);
  const SceneError two =
      RefusalOf("object: {circle: 0.25, pose: [0, 0, 0], tags: {ids: [1, 2]}}\n" + robots);
  EXPECT_EQ(two.field, "object.tags.ids");
  EXPECT_THAT(two.reason, HasSubstr("at least 3"));
}

TEST(Team, RefusalsNameTheField) {
  const std::string head = R"(object:
  polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0, 0, 0]
)";
  const std::string two = "  - {id: 2, pose: [-0.6, 0, 0], footprint: point}\n";
  struct Case {
    std::string text, field, reason;
  } cases[] = {
      {head +
           "robots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point, collar: {rgb: [300, 0, "
           "0]}}\n" +
           two,
       "robots[0].collar.rgb[0]", "0..255"},
      {head +
           "robots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point, collar: {z: [0.2, 0.1]}}\n" +
           two,
       "robots[0].collar.z", "low exceeds high"},
      {head + "robots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point, height: 0.1}\n" + two,
       "robots[0].collar.z", "above the robot's height"},
      {head + "robots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point, camera: {height: -1}}\n" +
           two,
       "robots[0].camera.height", "positive"},
      {head +
           "  tags: {family: tag99}\nrobots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point}\n" +
           two,
       "object.tags.family", "tag99"},
      {head + "  tags: {ids: [1, 1]}\nrobots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point}\n" +
           two,
       "object.tags.ids[1]", "duplicate"},
      {head +
           "  tags: {ids: [0, 1, 2, 3]}\nrobots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: "
           "point}\n" +
           two,
       "object.tags.ids", "one id per face"},
      {head + "  tags: {size: 0.3}\nrobots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point}\n" +
           two,
       "object.tags", "taller than the object"},
      {head +
           "robots:\n  - {id: 1, pose: [0.6, 0, 0], footprint: point, collar: {hsv: {s: [0, "
           "2]}}}\n" +
           two,
       "robots[0].collar.hsv.s", "must lie in"},
  };
  for (const Case& c : cases) {
    const SceneError e = RefusalOf(c.text);
    EXPECT_EQ(e.field, c.field) << c.text;
    EXPECT_THAT(e.reason, HasSubstr(c.reason)) << c.text;
    EXPECT_THAT(e.Message(), HasSubstr("team.yaml")) << c.text;
  }
}

}  // namespace
}  // namespace corral

namespace corral {
namespace {

// Nine robots on the default palette: the ninth wears the first one's
// collar, and the team file says so; another colour or band for it, or the
// shipped 20-robot team's twelve repeats, agree.
// The default looks of 22 robots are all apart (11 colours on two bands);
// a 23rd wears the first one's. Another colour or a band of another shape
// clears the warning; a band that does not overlap the default one but has
// its shape does not.
TEST(Team, RobotsWhoseCollarsLookAlikeAreNamed) {
  std::string many = "name: many\nobject: {circle: 0.3, pose: [0, 0, 0]}\nrobots:\n";
  for (int k = 0; k < 23; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 23.0;
    many += "  - {id: " + std::to_string(10 + k) + ", pose: [" + std::to_string(2 * std::cos(a)) +
            ", " + std::to_string(2 * std::sin(a)) + ", 0], footprint: {circle: 0.05}}\n";
  }
  many += "goal: [3, 0]\n";
  const auto docs = ParseTeams(many, "team.yaml");
  ASSERT_EQ(docs.size(), 1u);
  ASSERT_TRUE(docs[0].team) << docs[0].error->Message();
  ASSERT_EQ(docs[0].warnings.size(), 1u);
  EXPECT_EQ(docs[0].warnings[0].field, "robots[22].collar");
  EXPECT_THAT(docs[0].warnings[0].Message(), HasSubstr("robots 10 and 32 apart"));
  const RobotLook& first = docs[0].team->robots[0];
  const RobotLook& twelfth = docs[0].team->robots[11];
  EXPECT_TRUE(first.collar.colour == twelfth.collar.colour);
  EXPECT_DOUBLE_EQ(twelfth.collar.z0, 0.16);
  EXPECT_DOUBLE_EQ(twelfth.collar.z1, 0.3);

  const std::string last = "footprint: {circle: 0.05}}\ngoal";
  auto with_last = [&](const std::string& own) {
    std::string text = many;
    text.replace(text.find(last), last.size(), "footprint: {circle: 0.05}, " + own + "}\ngoal");
    const auto parsed = ParseTeams(text, "team.yaml");
    EXPECT_TRUE(parsed[0].team) << parsed[0].error->Message();
    return parsed[0].warnings.size();
  };
  for (const char* own : {"collar: {rgb: [255, 255, 255]}", "collar: {z: [0.05, 0.1]}",
                          "collar: {z: [0.03, 0.06]}"}) {
    EXPECT_EQ(with_last(own), 0u) << own;
  }
  // 0.07 m at 0.06-0.13 m: below the default band, in nearly its shape.
  EXPECT_EQ(with_last("collar: {z: [0.06, 0.13]}"), 1u);
  // 0.2 m at 0.1-0.3 m: nearly the shape of robot 21's top band.
  EXPECT_EQ(with_last("collar: {z: [0.1, 0.3]}"), 1u);

  const auto twenty =
      LoadTeams(std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/team-20-octagon.yaml");
  ASSERT_EQ(twenty.size(), 1u);
  EXPECT_TRUE(twenty[0].warnings.empty());
}

}  // namespace
}  // namespace corral
