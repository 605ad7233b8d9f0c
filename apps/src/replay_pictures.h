// Pictures of a replay: errors and verdicts against time (PNG), and a video
// of the camera views beside a top-down view of the estimates (MP4).
#pragma once

#include <filesystem>
#include <string>

#include "corral/datasets/dataset.h"
#include "corral/pipeline/replay.h"
#include "corral/scene/team.h"

namespace corral {

// Per scored robot: the object's position error [cm], its orientation error
// [deg] inside the +-bound_k sigma band, and a strip of closure verdicts
// against the oracle. Written atomically. Needs report.steps.
bool PlotReplay(const ReplayReport& report, double bound_k, const std::filesystem::path& path,
                std::string* error);

// One video frame per instant: each scored robot's camera with its
// detections, and the team from above: ground truth in grey, each robot's
// estimates of the object and its neighbours (placed through the robot's
// true pose) in its colour with 2-sigma ellipses, and each robot's mode.
bool WriteReplayVideo(const ReplayReport& report, const Dataset& dataset, const Team& team,
                      const std::filesystem::path& path, std::string* error);

}  // namespace corral
