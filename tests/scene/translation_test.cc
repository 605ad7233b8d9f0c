// Where a scene is in the world changes no verdict: every example scene and
// random scenes, moved by up to 1e7 m, keep the decentralized verdict, every
// robot's margin (to 1e-6 m), the ring's enclosure and both oracle verdicts.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "control/test_util.h"
#include "corral/scene/scene.h"
#include "corral/scene/scene_closure.h"

namespace corral {
namespace {

constexpr double kMarginTolerance = 1e-6;  // [m]

Scene Translated(Scene scene, const Vec2& offset) {
  scene.object_pose.t += offset;
  for (Robot& r : scene.robots) r.pose.t += offset;
  if (scene.goal) *scene.goal += offset;
  return scene;
}

// The offsets tried: those the failures were seen at, and random ones of
// every magnitude from 1 m to 1e7 m in random directions.
std::vector<Vec2> Offsets(std::mt19937& rng, int random) {
  std::vector<Vec2> offsets = {{5e4, 0.0}, {5e5, 4.5e6}, {-1e7, 1e7}, {1e7, -3e6}};
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < random; ++k) {
    const double length = std::pow(10.0, 7.0 * unit(rng));
    const double angle = 2.0 * std::numbers::pi * unit(rng);
    offsets.push_back(length * Vec2(std::cos(angle), std::sin(angle)));
  }
  return offsets;
}

void ExpectSameVerdicts(const Scene& scene, const Vec2& offset) {
  const SceneClosure here = EvaluateClosure(scene, {});
  const SceneClosure there = EvaluateClosure(Translated(scene, offset), {});
  SCOPED_TRACE(scene.name + " moved by (" + std::to_string(offset.x()) + ", " +
               std::to_string(offset.y()) + ") m");
  EXPECT_EQ(there.team.caged, here.team.caged);
  EXPECT_EQ(there.team.encloses, here.team.encloses);
  EXPECT_EQ(there.team.all_satisfied, here.team.all_satisfied);
  EXPECT_EQ(there.exact, here.exact);
  EXPECT_EQ(there.slice.object_in_collision, here.slice.object_in_collision);
  EXPECT_EQ(there.exact_interval, here.exact_interval);
  ASSERT_EQ(there.team.robots.size(), here.team.robots.size());
  for (size_t k = 0; k < here.team.robots.size(); ++k) {
    EXPECT_EQ(there.team.robots[k].index, here.team.robots[k].index);
    EXPECT_NEAR(there.team.robots[k].closure.margin(), here.team.robots[k].closure.margin(),
                kMarginTolerance)
        << "robot " << scene.robots[here.team.robots[k].index].id;
  }
}

TEST(Translation, EveryExampleSceneKeepsItsVerdicts) {
  std::mt19937 rng(3);
  int scenes = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(CORRAL_SOURCE_DIR) + "/examples")) {
    if (entry.path().extension() != ".yaml") continue;
    for (const SceneDocument& doc : LoadScenes(entry.path())) {
      ASSERT_TRUE(doc.scene) << doc.error->Message();
      ++scenes;
      for (const Vec2& offset : Offsets(rng, 4)) ExpectSameVerdicts(*doc.scene, offset);
    }
  }
  EXPECT_GE(scenes, 6);
}

TEST(Translation, RandomScenesKeepTheirVerdicts) {
  std::mt19937 rng(5);
  int caged = 0;
  for (int k = 0; k < 40; ++k) {
    const testing::RandomScene random = testing::MakeRandomScene(rng, k % 2 ? 0.3 : 0.0);
    Scene scene;
    scene.name = "random-" + std::to_string(k);
    scene.object = random.object.shape();
    scene.object_pose = random.object_pose;
    scene.robots = random.robots;
    if (random.interval.Width() > 0.0) scene.rotation = random.interval;
    caged += EvaluateClosure(scene, {}).team.caged ? 1 : 0;
    for (const Vec2& offset : Offsets(rng, 2)) ExpectSameVerdicts(scene, offset);
  }
  // Both verdicts are exercised.
  EXPECT_GT(caged, 0);
  EXPECT_LT(caged, 40);
}

}  // namespace
}  // namespace corral
