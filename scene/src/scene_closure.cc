// Decentralized and exact closure verdicts of a scene.
#include "corral/scene/scene_closure.h"

#include <tuple>

namespace corral {

bool SceneClosure::MeetsExpectation(const SceneExpectation& expect, std::string* why) const {
  std::string mismatches;
  for (const auto& [name, wanted, got] :
       {std::tuple{"caged", expect.caged, team.caged}, std::tuple{"exact", expect.exact, exact},
        std::tuple{"exact_interval", expect.exact_interval, exact_interval}}) {
    if (wanted && *wanted != got) {
      if (!mismatches.empty()) mismatches += ", ";
      mismatches += std::string(name) + " is " + (got ? "true" : "false") + ", expected " +
                    (*wanted ? "true" : "false");
    }
  }
  if (why) *why = mismatches;
  return mismatches.empty();
}

SceneClosure EvaluateClosure(const Scene& scene, const ClosureOptions& options,
                             const OracleOptions& oracle_options) {
  const ObjectModel object(scene.object);
  SceneClosure result;
  result.interval = scene.Interval();
  result.team = TestTeam(object, scene.object_pose, scene.robots, result.interval, options);
  result.slice = OracleCagedAt(object, scene.object_pose, scene.robots, oracle_options);
  result.exact = result.slice.caged;
  result.exact_interval = scene.rotation ? OracleCagedOver(object, scene.object_pose, scene.robots,
                                                           result.interval, oracle_options)
                                         : result.exact;
  return result;
}

}  // namespace corral
