// Figures of the closure test in the manner of the paper's Figures 2-7 and
// 12: the object, the robots, every C_OBJ_i, one robot's I_i (J_i with
// rotation) and the closure region C_cls, drawn with cairo as PNG or SVG.
#pragma once

#include <filesystem>
#include <string>

#include "corral/control/oracle.h"
#include "corral/scene/scene.h"
#include "corral/scene/scene_closure.h"

namespace corral {

struct PlotOptions {
  int width_px = 960;  // the PNG's width (SVG: in points); height follows the scene
  // The robot whose I_i / J_i is drawn, by id; -1 picks the robot closest to
  // losing closure (the largest margin).
  int focus_robot = -1;
  // Points per boundary of a drawn I_i / J_i before refinement at corners.
  int region_rays = 120;
  ClosureOptions closure;  // the method the verdict was computed with

  bool IsValid(std::string* error) const;
};

// Draws `scene` with its verdicts and the oracle's regions at the object's
// orientation, as PNG or SVG by the extension of `path` (.png, .svg). Writes a
// temporary file beside `path` and renames it, so `path` is never partial.
// Returns false and says why in *error when the file cannot be written.
bool PlotClosure(const Scene& scene, const SceneClosure& verdict, const OracleRegions& regions,
                 const PlotOptions& options, const std::filesystem::path& path, std::string* error);

}  // namespace corral
