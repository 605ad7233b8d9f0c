// Pictures of simulated runs: trajectories with C_OBJ snapshots in the manner
// of the paper's Figures 11 and 12 (cairo, PNG or SVG), and a video from
// above with each robot's mode in colour (cairo frames piped to ffmpeg).
#pragma once

#include <filesystem>
#include <string>

#include "corral/scene/scenario.h"
#include "corral/sim/world.h"

namespace corral {

struct TrajectoryPlotOptions {
  int width_px = 1200;  // PNG width (SVG: points); the height follows the run
  int snapshots = 3;    // C_OBJ snapshots: the start, the end and evenly between
};

// Draws the run's frames (SimResult::frames, recorded with SimOptions::record):
// the object's and every robot's path, coloured by mode, and at each snapshot
// the robots, the object and the union of C_OBJ_i with the closure region.
// Writes a temporary file beside `path` and renames it. False and *error on
// failure (no frames, bad extension, unwritable).
bool PlotTrajectories(const Scenario& scenario, const SimResult& run,
                      const TrajectoryPlotOptions& options, const std::filesystem::path& path,
                      std::string* error);

struct VideoOptions {
  int width_px = 960;  // even (H.264 wants even sizes); height follows the run
  double speed = 1.0;  // playback speed: simulated seconds per real second
  int fps = 20;
};

// Renders one frame per recorded control step and pipes raw RGB24 frames to
// the `ffmpeg` executable (libx264, yuv420p), into a temporary file renamed
// to `path` when ffmpeg succeeds. False and *error when ffmpeg is absent or
// fails.
bool WriteVideo(const Scenario& scenario, const SimResult& run, const VideoOptions& options,
                const std::filesystem::path& path, std::string* error);

}  // namespace corral
