// Multi-eyed stereo (paper Section 6, after Pereira et al. 2002): one robot
// estimates, from its own bearings and those its neighbours share, the planar
// poses of its neighbours and of the object in its own frame, with covariance;
// and a linear-triangulation baseline on the same bearings.
#pragma once

#include <array>
#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "corral/control/controller.h"
#include "corral/control/footprint.h"
#include "corral/control/geometry.h"
#include "corral/perception/detection.h"

namespace corral {

// What the team knows of itself and of the object before it looks.
struct TeamModel {
  struct RobotModel {
    // T_BS: the camera in the robot frame (robot origin on the floor on the
    // robot's vertical axis, z up), as in sensor.yaml.
    Eigen::Isometry3d robot_from_camera = Eigen::Isometry3d::Identity();
    double collar_height = 0.185;  // mid-band point on the vertical axis above the floor [m]
    Footprint footprint = Footprint::Point();  // copied into RobotEstimate only
  };
  std::map<int, RobotModel> robots;  // by robot id
  // Tag corners in the object frame (z up from the floor) per tag id, in the
  // AprilTag library's corner order (detection.h).
  std::map<int, std::array<Eigen::Vector3d, 4>> object_tags;

  bool IsValid(std::string* error) const;
};

// The corners of one tag per side face of a vertical prism of `polygon`
// (object frame, counter-clockwise) and `height` [m], centred on the face, as
// sim/renderer.h's ObjectTagCorners places them: face f runs from vertex f to
// f + 1, the tag's x axis along it, corners 0..3 at tag coordinates (-1, 1),
// (1, 1), (1, -1), (-1, -1) with tag y down. tag_ids[f] < 0 leaves face f bare.
std::map<int, std::array<Eigen::Vector3d, 4>> PrismTagCorners(const ConvexPolygon& polygon,
                                                              double height,
                                                              const std::vector<int>& tag_ids,
                                                              double tag_size);

enum class RobustLoss { kTrivial, kHuber, kCauchy };

// How observations older than the reference stamp are used (estimator.cc).
enum class MotionModel {
  // As if taken at the reference stamp, their covariance grown by the motion
  // the entities may have made meanwhile (eq. A1); only the newest detection
  // per (observer, target).
  kAgeing,
  // Every entity (robot i too) has a constant body velocity; an observation
  // dt old predicts from the poses propagated back by dt (eq. M1), and every
  // frame in the window is used (an observer's older frames are what make
  // the velocities observable). What constant velocity leaves unexplained is
  // aged by the acceleration sigmas (eq. A2).
  kConstantVelocity,
};

// A planar body-frame velocity with its covariance.
struct BodyVelocity {
  Eigen::Vector3d twist = Eigen::Vector3d::Zero();  // (vx, vy, omega) [m/s, m/s, rad/s]
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

struct EstimatorOptions {
  // Observations older than this before the reference stamp are dropped.
  Nanoseconds window = FromSeconds(0.3);
  // Robust loss of the first solve, on whitened residuals (scale in sigmas).
  // Cauchy redescends, so a wrong detection's pull fades; Huber's does not.
  RobustLoss loss = RobustLoss::kCauchy;
  double loss_scale = 2.0;
  // After the robust solve, a bearing whose whitened squared residual exceeds
  // this is rejected (chi^2 with 2 dof: 13.8 is the 99.9% quantile), and the
  // rest are solved again without the loss so the covariance is the plain
  // Gauss-Newton one. A range uses half of it (1 dof).
  double outlier_chi2 = 13.8;
  bool refine_after_gating = true;
  // detection.h derives a collar's range from its bearing's elevation and the
  // known heights, so a range residual beside the bearing counts the same
  // information twice (covariance too small by up to 2 in range). Ranges
  // always seed the initialization; set this when the detector measures
  // range independently (e.g. from the band's apparent height).
  bool collar_range_residuals = false;
  double min_bearing_sigma = 1e-4;  // floor added to every bearing sigma [rad]
  // Constant velocity: on datasets/sample as accurate as ageing with no
  // delay and 2.6x better at the 95th percentile with neighbours 0.1 s late.
  MotionModel motion = MotionModel::kConstantVelocity;
  // The entities' speeds and turn rates, per axis: kAgeing's motion bound
  // (eq. A1; robot i's frame is its pose at the reference stamp, so its own
  // older frames age too); kConstantVelocity's zero-mean velocity priors and
  // the spread its velocities revert to (eq. M2), so there they must be > 0.
  double robot_speed_sigma = 0.15;      // [m/s]
  double robot_turn_rate_sigma = 0.5;   // [rad/s]
  double object_speed_sigma = 0.1;      // [m/s]
  double object_turn_rate_sigma = 0.5;  // [rad/s]
  // kConstantVelocity: the velocities drift by white acceleration of these
  // spectral densities' square roots (eqs. M2, A2); datasets/sample's robots
  // and object show 0.03-0.04 m/s^1.5 and 0.1 rad/s^1.5.
  double acceleration_sigma = 0.1;          // [m/s^1.5]
  double angular_acceleration_sigma = 0.3;  // [rad/s^1.5]
  // Seed each solve from the previous estimate as well as from scratch and
  // keep whichever seed has the lower robust cost, and (kConstantVelocity)
  // take its velocities as priors; a previous estimate older than
  // max_warm_start_age is ignored.
  bool warm_start = true;
  Nanoseconds max_warm_start_age = FromSeconds(1.0);
  // Initialization: a detection agrees with a candidate placement when each
  // of its rays passes within consensus_distance of the point it predicts;
  // the seed is the placement most detections agree with, searched from up to
  // max_seeds different first placements.
  double consensus_distance = 0.1;  // [m]
  int max_seeds = 3;
  // With warm_start: when every detection agrees with the previous estimate
  // (each of its rays within consensus_distance of the point the previous
  // poses predict, every observer and target estimated there), that estimate
  // is the seed and the search is skipped: no seed it could find has more
  // detections agreeing. When some disagree (a wrong detection, a robot seen
  // for the first time), the previous estimate improved by the search's
  // climb seeds the solve if the last search is younger than
  // search_interval, else the search runs. The search costs O(N^3) in the
  // team's size N, the climb from a good seed O(N^2). Off by default: a
  // wrong previous estimate that misnamed detections agree with (look-alike
  // collars) then survives until the next search, where the search every
  // update finds the placement most detections agree with.
  bool skip_search_when_warm_agrees = false;
  Nanoseconds search_interval = FromSeconds(0.5);
  int max_iterations = 50;
  bool compute_covariance = true;

  bool IsValid(std::string* error) const;
};

struct EstimatorSummary {
  MotionModel motion = MotionModel::kAgeing;  // the model that ran
  bool odometry = false;                      // robot i's own velocity was given
  int iterations = 0;                         // Levenberg-Marquardt iterations, both solves
  double initial_cost = 0.0;
  double final_cost = 0.0;    // 0.5 * sum of squared whitened residuals of the used ones
  bool warm_started = false;  // the previous estimate won the seed comparison
  // The seed search ran (else the previous estimate seeded the solve:
  // EstimatorOptions::skip_search_when_warm_agrees).
  bool searched = true;
  int used_bearings = 0;
  int used_ranges = 0;
  int rejected_outliers = 0;  // bearings and ranges gated after the robust solve
  // Detections refused before solving, and why.
  int rejected_invalid = 0;  // NaN / non-unit bearing, bad covariance, wrong corner count
  int rejected_unknown = 0;  // unknown observer, robot or tag id; a robot seeing itself
  int rejected_future = 0;   // frame stamped after the reference stamp
  int dropped_stale = 0;     // frame older than the window
  int superseded = 0;        // an older detection of the same (observer, target) (kAgeing)
  int ignored_goal = 0;      // goal detections (not used yet)
  int unplaced = 0;          // bearings whose observer or target could not be placed
  bool covariance_ok = false;
  std::string message;

  std::string BriefReport() const;
  std::string FullReport() const;
};

// A neighbour as robot i estimates it in its own frame.
struct NeighbourEstimate {
  RobotEstimate estimate;  // robot.pose = robot_i_from_robot_j; covariance of (x, y, theta)
  // False when no used observation was made by this robot: its orientation is
  // then unobserved, held from the previous estimate (or 0), and its
  // covariance's theta variance is pi^2 / 3 (uniform).
  bool heading_observed = true;
  // kConstantVelocity: robot j's body velocity at the stamp.
  std::optional<BodyVelocity> velocity;
};

struct TeamEstimate {
  Nanoseconds stamp{0};  // the reference stamp: robot i at the origin of its frame
  RobotEstimate self;    // identity pose, zero covariance
  std::vector<NeighbourEstimate> neighbours;  // only those with an estimate, by id
  // The object in robot i's frame (ObjectEstimate::position's "world" is that
  // frame). Absent until a tag has been seen; when no tag is in the window
  // the previous estimate is held with its old stamps and object_fresh false.
  std::optional<ObjectEstimate> object;
  bool object_fresh = false;
  Eigen::Matrix3d object_covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
  // kConstantVelocity: robot i's and the (fresh) object's body velocities at
  // the stamp.
  std::optional<BodyVelocity> self_velocity;
  std::optional<BodyVelocity> object_velocity;
  EstimatorSummary summary;

  // The neighbours as the controller takes them (ControllerInput::others).
  std::vector<RobotEstimate> Others() const;
  const NeighbourEstimate* Find(int robot_id) const;
};

// One robot's multi-eyed stereo. It sees only what it is given: its own
// frames and those its neighbours share.
class TeamEstimator {
 public:
  // Preconditions: model.IsValid(), options.IsValid(), model.robots holds self_id.
  TeamEstimator(int self_id, TeamModel model, EstimatorOptions options = {});

  // Buffers one frame (own or a neighbour's); a frame of the same observer and
  // stamp replaces the earlier one. Checked when solved.
  void Add(const FrameDetections& frame);

  // Solves at reference stamp `now` over the buffered frames within the
  // window (options.motion says how older ones are used), frames stamped
  // after `now` rejected. Never fails: what could not be estimated is
  // absent, and the summary says why.
  TeamEstimate Solve(Nanoseconds now);
  // The same with robot i's own body velocity at `now`, measured (odometry)
  // or commanded, as kConstantVelocity's measurement of it (the gauge's
  // prior; kAgeing ignores it). Precondition: finite twist, symmetric
  // positive definite covariance.
  TeamEstimate Solve(Nanoseconds now, const BodyVelocity& odometry);

  // Add(frame) for each, then Solve.
  TeamEstimate Update(Nanoseconds now, const std::vector<FrameDetections>& frames);
  TeamEstimate Update(Nanoseconds now, const std::vector<FrameDetections>& frames,
                      const BodyVelocity& odometry);

  int self_id() const { return self_id_; }
  const TeamModel& model() const { return model_; }
  const EstimatorOptions& options() const { return options_; }
  const std::optional<TeamEstimate>& previous() const { return previous_; }
  void Reset();

 private:
  TeamEstimate SolveAt(Nanoseconds now, const BodyVelocity* odometry);

  int self_id_;
  TeamModel model_;
  EstimatorOptions options_;
  std::vector<FrameDetections> buffer_;
  std::optional<TeamEstimate> previous_;
  std::optional<Nanoseconds> last_search_;  // the stamp of the last seed search
};

// The baseline: the same bearings (same window and validation; the newest
// detection per observer and target whatever options.motion says), no
// iterations, no covariance. Neighbours: robot i's collar ray meets the
// collar's height plane (or the range when given), headings from their
// bearings back to known robots; robots i does not see: linear least-squares
// intersection of the rays of robots already placed. The object: each tag
// corner by linear least-squares intersection of every placed robot's ray
// to it (with the corner's known height as one more equation), then a 2D
// Procrustes fit of the corners. Poses in robot i's frame; covariances zero.
TeamEstimate LinearTriangulation(int self_id, const TeamModel& model,
                                 const std::vector<FrameDetections>& frames, Nanoseconds now,
                                 const EstimatorOptions& options = {});

}  // namespace corral
