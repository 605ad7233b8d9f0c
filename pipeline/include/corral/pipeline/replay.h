// The main job on a recorded dataset: one RobotPipeline per robot
// (robot_pipeline.h, the loop `corral node` runs) fed with its own frames
// and the detections its neighbours share, the closure test and the
// controller run open loop on the estimates (commands computed and logged,
// not applied), and everything scored against the dataset's ground truth
// and the exact caging oracle.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "corral/base/statistics.h"
#include "corral/base/time.h"
#include "corral/control/controller.h"
#include "corral/datasets/dataset.h"
#include "corral/datasets/frame_reader.h"
#include "corral/estimation/estimator.h"
#include "corral/pipeline/eyes.h"
#include "corral/pipeline/robot_pipeline.h"
#include "corral/scene/team.h"

namespace corral {

struct ReplayOptions {
  std::vector<int> robots;  // the robots whose estimates are scored; empty: all
  EyesOptions eyes;
  EstimatorOptions estimator;
  ControllerOptions controller;
  // A neighbour's detections reach a robot this much after their stamp (the
  // network); its own at once [s].
  double share_delay = 0.0;
  // The orientation bound scored: theta_o +- bound_k sigma (1.96: 95%).
  double bound_k = 1.96;
  // Recorded robots reaching into the object by at most this much [m] touch
  // it (as corral world's do), and the oracle shrinks them by their depth.
  double contact_tolerance = 0.01;
  bool keep_steps = false;  // ReplayReport::steps, for pictures
  // Robots whose first (or last) frames lie further apart than this [s] are
  // warned of: their clocks may disagree, and every cross-robot score with
  // them (shared detections, ground truth at their stamps) with it.
  double clock_skew_warning = 1.0;
  // The frames' PNGs decoded this many ahead on a second thread (the same
  // images); prefetch 0 decodes each on the replay's own thread.
  FrameReader::Options frames;

  bool IsValid(std::string* error) const;
};

// One scored robot at one of its frames.
struct ReplayStep {
  int robot = 0;
  Nanoseconds stamp{0};
  cv::Mat image;  // the frame (only with keep_steps)
  FrameDetections detections;
  TeamEstimate estimate;
  std::optional<ControllerOutput> control;  // absent until the object is estimated
  std::optional<Vec2> goal;                 // in the robot's frame, carried from the last sighting
  GoalSource goal_source = GoalSource::kNone;
  std::vector<int> enclosing;  // the teammates whose status said Enclose (RobotStep::enclosing)
  bool oracle_caged = false;   // on ground truth
  bool has_truth = false;
  std::optional<Pose2> world_from_robot;  // ground truth of the robot
  // estimate - truth of a fresh object estimate: x, y [m] in the robot's
  // frame, theta [rad].
  std::optional<Eigen::Vector3d> object_error;
};

// The scores of one robot (or of all: the summary).
struct ReplayScore {
  int robot = -1;  // -1 for the summary
  int frames = 0;
  // Every estimated neighbour and the object, against ground truth in the
  // robot's frame [cm], [deg] (orientations only where observed).
  Percentiles position_err_cm;
  Percentiles orientation_err_deg;
  Percentiles object_position_err_cm;
  Percentiles object_orientation_err_deg;
  int object_frames = 0;         // frames with a fresh object estimate
  double bound_coverage = 0;     // of those: true theta inside theta_o +- bound_k sigma
  double object_nees = 0;        // mean of e' P^-1 e over (x, y, theta); 3 when consistent
  double closure_agreement = 0;  // the controller's closure_achieved == the oracle's caged
  int false_caged = 0;           // closure_achieved while the oracle says not caged
  int caged_frames = 0;          // closure_achieved
  double fps = 0;                // frames per second of processing (perception and all)
  double seconds = 0;            // processing time [s]
};

struct ReplayReport {
  std::vector<ReplayScore> robots;
  ReplayScore summary;
  double duration_s = 0;  // of the dataset
  // duration / wall time of the replay's frames, from the first frame read
  // to the last step scored; setup_s, the wall time before that (checks and
  // every robot's pipeline built: the detectors' tables) [s], is apart.
  double realtime_factor = 0;
  double setup_s = 0;
  // CPU time of the replay's own thread (all processing, and the decoding
  // without prefetch) [s], and duration over it: the factor on one core of
  // its own, whatever else the machine runs. decode_cpu_s: the prefetch
  // thread's CPU time [s] (0 without it).
  double cpu_s = 0;
  double cpu_realtime_factor = 0;
  double decode_cpu_s = 0;
  // The replay thread's CPU time by stage [s]: reading frames (the decoding
  // itself without prefetch), perception (tags and collars), and the
  // estimator with the closure test and the controller. The rest of cpu_s
  // is the scoring against ground truth.
  double read_cpu_s = 0;
  double perception_cpu_s = 0;
  double estimation_cpu_s = 0;
  // Frames whose tags were searched whole, every view (all robots).
  int whole_tag_searches = 0;
  std::vector<ReplayStep> steps;  // with keep_steps, in stamp order
  // What makes the scores doubtful, each naming the file and the reason:
  // robots' clocks apart, ground truth missing an entity or sparser than
  // the frames (interpolated), a camera looking up, tags seen whose ids the
  // team file does not have. Empty for a consistent dataset.
  std::vector<std::string> warnings;
};

// Runs the dataset. `team` is the dataset's team.yaml; progress is called
// after every frame with (done, total). Nothing, with the reason, when a
// camera file or a detector refuses its settings; an unreadable frame is
// reported through *error and stops the replay (nothing half-scored), and
// so are robots whose recordings do not overlap in time (no instant to
// score them together at).
std::optional<ReplayReport> Replay(const Dataset& dataset, const Team& team,
                                   const ReplayOptions& options,
                                   const std::function<void(size_t, size_t)>& progress,
                                   std::string* error);

// Whether Replay would start on `dataset`: the checks it makes before the
// first frame (the options, overlapping recordings, every recorded robot in
// the team, each camera file, and every robot's pipeline built as Replay
// builds it, so its detectors accept the camera and mount). False with
// Replay's reason; the warnings Replay would give before its first frame
// in *warnings. Reads no frame.
bool CanReplay(const Dataset& dataset, const Team& team, const ReplayOptions& options,
               std::vector<std::string>* warnings, std::string* error);

}  // namespace corral
