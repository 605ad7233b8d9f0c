// The closure verdicts of one scene: the decentralized test of every robot
// (Propositions 1-2) and the exact oracle, as `corral closure` reports them.
#pragma once

#include <string>

#include "corral/control/closure.h"
#include "corral/control/oracle.h"
#include "corral/scene/scene.h"

namespace corral {

struct SceneClosure {
  RotationInterval interval;  // the scene's rotation, or the object's single slice
  TeamClosure team;           // decentralized test over `interval`; team.caged is `caged`
  OracleSlice slice;          // the oracle at the object's orientation
  bool exact = false;         // slice.caged
  // The oracle over `interval`; equal to `exact` when the scene has no
  // rotation interval.
  bool exact_interval = false;

  // Whether every verdict the scene's `expect:` names matches; *why lists
  // the mismatches.
  bool MeetsExpectation(const SceneExpectation& expect, std::string* why) const;
};

// Runs both tests on a validated scene (ParseScenes' preconditions hold).
SceneClosure EvaluateClosure(const Scene& scene, const ClosureOptions& options = {},
                             const OracleOptions& oracle_options = {});

}  // namespace corral
