// TeamEstimator: closed-form seeds chosen by how many detections agree with
// them (seed.cc), a robust Ceres solve over every shared bearing, gating, a
// plain least-squares refinement and its covariance.
//
// Unknowns, in robot i's frame at the reference stamp: robot_i_from_robot_j =
// (x, y, theta) per placed neighbour j, robot_i_from_object likewise; robot i
// is the identity (the gauge). A bearing b seen by observer o of point p (in
// its target's frame: a collar's mid-band point or a tag corner) predicts
//   b^ = normalize(camera_from_robot_o * robot_o_from_robot_i * robot_i_from_target * p)   (B1)
// and its residual is W E^T b^, E = [e1 e2] an orthonormal basis of the
// tangent plane at the observed b (E^T b = 0, so W E^T b^ ~ W * the angle
// error for small errors), W = chol(E^T Sigma E + s_min^2 I)^-1.
// A collar range r seen from camera centre c_o predicts |c_o,xy - t_j,xy|.   (B2)
//
// Motion between stamps (EstimatorOptions::motion).
// Ageing (A1): an observation dt old is used as if taken at the reference
// stamp, Sigma grown by the motion the observer and target may have made:
//   azimuth:   dt^2 (w_o^2 + (v_o^2 + v_t^2 + (w_t r_t)^2) / d^2)
//   elevation: dt^2 (v_o^2 + v_t^2) dh^2 / d^4
// (d the camera-target distance, dh their height difference, r_t the point's
// horizontal lever arm on the target; v, w the speed and turn-rate sigmas).
// While things move its estimate is biased by velocity x age.
// Constant velocity: every entity e, robot i too, has a body velocity
// xi_e = (vx, vy, omega) at the reference stamp, so dt before it
//   robot_i_from_e(-dt) = robot_i_from_e * Exp(-dt xi_e)                    (M1)
// (Exp the SE(2) exponential, an arc; robot i's own pose there is
// Exp(-dt xi_i)), and B1, B2 take the observer's and target's poses at the
// observation's stamp. A common world-frame motion of every entity leaves
// every bearing unchanged (to first order in dt), so the velocities need
// priors (M2): robot i's odometry where given, and for every velocity a
// Gauss-Markov one: zero mean and S = diag(s_v^2, s_v^2, s_w^2) (the speed
// and turn-rate sigmas), or the previous solve's estimate (xi, C) carried
// over the elapsed time D, mean A xi and covariance A C A + S (I - A^2),
// A = exp(-D / tau), tau = 2 S / q per axis (q the acceleration sigma
// squared: white acceleration, so the velocity reverts to the spread S).
// Each entity's prior is its own marginal (no cross terms). A warm prior
// holds information from frames still in the window, counted again; the
// acceleration's process noise has to cover that (with white acceleration of
// 0.01 the synthetic runs' NEES reach 4-5, with the defaults they stay <= 3).
// A2: what constant velocity leaves unexplained over dt, the random walk's
// position spread q dt^3 / 3, ages the bearing as A1 with v^2 -> q_v dt / 3
// and w^2 -> q_w dt / 3.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <utility>

#include <ceres/ceres.h>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "corral/estimation/estimator.h"
#include "covariance.h"
#include "observations.h"
#include "residuals.h"
#include "seed.h"

namespace corral {
namespace {

namespace ei = estimation_internal;
using ei::Bearing;
using ei::BlockCovariances;
using ei::Compose;
using ei::Inverse;
using ei::PoseVec;

// The seed's placement (robot i's frame at the reference stamp) and:
struct State : ei::Placement {
  // kConstantVelocity: body velocities (vx, vy, omega) at the reference
  // stamp, robot i's included.
  std::map<int, PoseVec> velocity;
  std::optional<PoseVec> object_velocity;
};

// One residual: a bearing (B1) or a range (B2).
struct Term {
  const Bearing* bearing = nullptr;
  bool is_range = false;
  bool object_target = false;
  std::unique_ptr<ceres::CostFunction> cost;
  double chi2 = 0;  // gate on the whitened squared norm
  double dt = 0;    // kConstantVelocity: the observation's age [s] (eq. M1)
  bool inlier = true;
  ceres::ResidualBlockId id = nullptr;
};

PoseVec ToVec(const Pose2& p) { return PoseVec(p.t.x(), p.t.y(), p.theta); }

// The previous estimate as a placement of the entities `views` involve (a
// neighbour's heading estimated when it was observed then).
ei::Placement WarmPlacement(const TeamEstimate& previous, const std::vector<ei::View>& views) {
  ei::Placement warm;
  for (const ei::View& v : views) {
    const ei::Bearing& b = v.b();
    const bool tag = b.kind == Detection::Kind::kTag;
    for (const int id : {b.observer, tag ? -1 : b.target}) {
      if (id < 0 || warm.robots.count(id)) continue;
      if (const NeighbourEstimate* n = previous.Find(id)) {
        warm.robots[id] = ToVec(n->estimate.robot.pose);
        if (n->heading_observed) warm.heading_free.insert(id);
      }
    }
    if (tag && previous.object && !warm.object) {
      warm.object = PoseVec(previous.object->position.x(), previous.object->position.y(),
                            previous.object->theta);
    }
  }
  return warm;
}

// Eqs. (A1) or (A2), and the whitening of eq. (B1).
std::vector<Term> MakeTerms(int self_id, const TeamModel& model,
                            const std::vector<Bearing>& bearings, const State& state,
                            Nanoseconds now, const EstimatorOptions& options,
                            EstimatorSummary* summary) {
  std::vector<Term> terms;
  // Earlier's memo per entity (a robot's id; the object's below every id)
  // and age: a frame's bearings share their observer's, a tag's corners
  // their target's.
  constexpr int kObjectEntity = std::numeric_limits<int>::min();
  std::map<std::pair<int, double>, std::shared_ptr<ei::EarlierMemo>> memos;
  auto memo_of = [&](int entity, double dt) -> std::shared_ptr<ei::EarlierMemo> {
    if (!(dt > 0)) return nullptr;
    std::shared_ptr<ei::EarlierMemo>& m = memos[{entity, dt}];
    if (!m) m = std::make_shared<ei::EarlierMemo>();
    return m;
  };
  auto pose_of = [&](int robot) -> std::optional<PoseVec> {
    if (robot == self_id) return PoseVec::Zero();
    const auto it = state.robots.find(robot);
    if (it == state.robots.end()) return std::nullopt;
    return it->second;
  };
  for (const Bearing& b : bearings) {
    const bool object_target = b.kind == Detection::Kind::kTag;
    const bool observer_placed = b.observer == self_id || state.heading_free.count(b.observer);
    const std::optional<PoseVec> target = object_target ? state.object : pose_of(b.target);
    if (!observer_placed || !target) {
      ++summary->unplaced;
      continue;
    }
    const TeamModel::RobotModel& observer = model.robots.at(b.observer);
    const Eigen::Vector3d point_in_target = ei::PointInTarget(model, b);
    const ei::Ray ray = ei::RayInFrame(model, b, *pose_of(b.observer));
    const Eigen::Vector3d point =
        Eigen::Vector3d((*target)(0), (*target)(1), 0) +
        Eigen::AngleAxisd((*target)(2), Eigen::Vector3d::UnitZ()) * point_in_target;
    const double d = std::max((point - ray.origin).norm(), 0.05);
    const double dh = point.z() - ray.origin.z();
    const double dt = std::max(0.0, ToSeconds(now - b.stamp));
    const bool moving = options.motion == MotionModel::kConstantVelocity;
    // Squared speeds and turn rates: the sigmas (A1), or what the random
    // walk adds over dt (A2).
    const double q_v = options.acceleration_sigma * options.acceleration_sigma * dt / 3;
    const double q_w =
        options.angular_acceleration_sigma * options.angular_acceleration_sigma * dt / 3;
    const double r_t2 = object_target ? point_in_target.head<2>().squaredNorm() : 0.0;
    const double v_o2 = moving ? q_v : options.robot_speed_sigma * options.robot_speed_sigma;
    const double w_o2 =
        moving ? q_w : options.robot_turn_rate_sigma * options.robot_turn_rate_sigma;
    const double v_t = object_target ? options.object_speed_sigma : options.robot_speed_sigma;
    const double v_t2 = moving ? q_v : v_t * v_t;
    const double wr_t2 =
        r_t2 * (moving ? q_w : options.object_turn_rate_sigma * options.object_turn_rate_sigma);
    const double az2 = dt * dt * (w_o2 + (v_o2 + v_t2 + wr_t2) / (d * d));
    const double el2 = dt * dt * (v_o2 + v_t2) * dh * dh / (d * d * d * d);

    const Eigen::Vector3d& u = b.bearing;
    const Eigen::Vector3d vertical = observer.robot_from_camera.linear().transpose().col(2);
    Eigen::Matrix3d covariance = b.covariance;
    const Eigen::Vector3d across = vertical.cross(u);
    if (across.norm() > 1e-6) {
      const Eigen::Vector3d azimuth = across.normalized();
      const Eigen::Vector3d elevation = u.cross(azimuth);
      covariance += az2 * azimuth * azimuth.transpose() + el2 * elevation * elevation.transpose();
    } else {
      covariance += (az2 + el2) * (Eigen::Matrix3d::Identity() - u * u.transpose());
    }
    const Eigen::Vector3d helper =
        std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    Eigen::Matrix<double, 3, 2> tangent;
    tangent.col(0) = u.cross(helper).normalized();
    tangent.col(1) = u.cross(tangent.col(0));
    const Eigen::Matrix2d sigma2 =
        tangent.transpose() * covariance * tangent +
        options.min_bearing_sigma * options.min_bearing_sigma * Eigen::Matrix2d::Identity();
    const Eigen::LLT<Eigen::Matrix2d> llt(sigma2);
    if (llt.info() != Eigen::Success || !(llt.matrixL()(0, 0) > 0) ||
        !(llt.matrixL()(1, 1) > 1e-12)) {
      ++summary->rejected_invalid;
      continue;
    }
    const Eigen::Matrix2d whiten =
        llt.matrixL().solve(Eigen::Matrix2d::Identity());  // L^-1: W^T W = Sigma2^-1

    const Eigen::Isometry3d camera_from_robot = observer.robot_from_camera.inverse();
    const bool observer_is_self = b.observer == self_id;
    const bool target_is_self = !object_target && b.target == self_id;
    ei::BearingModel bm{camera_from_robot.linear(), camera_from_robot.translation(),
                        point_in_target, whiten * tangent.transpose()};
    const double term_dt = moving ? dt : 0.0;
    Term term;
    term.bearing = &b;
    term.object_target = object_target;
    const std::shared_ptr<ei::EarlierMemo> observer_memo = memo_of(b.observer, term_dt);
    const std::shared_ptr<ei::EarlierMemo> target_memo =
        memo_of(object_target ? kObjectEntity : b.target, term_dt);
    term.cost =
        ei::MakeCost(bm, observer_is_self, target_is_self, term_dt, observer_memo, target_memo);
    term.chi2 = options.outlier_chi2;
    term.dt = term_dt;
    terms.push_back(std::move(term));

    if (!object_target && b.range && options.collar_range_residuals) {
      const double sigma = std::sqrt(*b.range_sigma * *b.range_sigma + dt * dt * (v_o2 + v_t2));
      ei::RangeModel rm{observer.robot_from_camera.translation(), *b.range, 1.0 / sigma};
      Term range;
      range.bearing = &b;
      range.is_range = true;
      range.dt = term_dt;
      range.cost =
          ei::MakeCost(rm, observer_is_self, target_is_self, term_dt, observer_memo, target_memo);
      range.chi2 = ei::RangeChi2(options);
      terms.push_back(std::move(range));
    }
  }
  return terms;
}

// The Ceres parameter blocks of a State, in one array in a fixed order: the
// robots' poses by id, the object's, the velocities by id, the object's.
// Ceres orders blocks by address (ceres::Covariance sorts them so), which
// changes its round-off; in map nodes, wherever the heap put them, two equal
// solves in one process differed in the last bits.
class Blocks {
 public:
  explicit Blocks(const State& state) {
    int n = 0;
    for (const auto& [k, p] : state.robots) robot_[k] = 3 * n++;
    if (state.object) object_ = 3 * n++;
    for (const auto& [k, v] : state.velocity) velocity_[k] = 3 * n++;
    if (state.object_velocity) object_velocity_ = 3 * n++;
    values_.resize(3 * n);
    Load(state);
  }
  double* robot(int k) { return &values_[robot_.at(k)]; }
  double* velocity(int k) { return &values_[velocity_.at(k)]; }
  double* object() { return &values_[object_]; }
  double* object_velocity() { return &values_[object_velocity_]; }

  // Copies the values of the blocks the state still holds in or out.
  void Load(const State& state) {
    for (const auto& [k, p] : state.robots) Map(robot(k)) = p;
    if (state.object) Map(object()) = *state.object;
    for (const auto& [k, v] : state.velocity) Map(velocity(k)) = v;
    if (state.object_velocity) Map(object_velocity()) = *state.object_velocity;
  }
  void Store(State* state) {
    for (auto& [k, p] : state->robots) p = Map(robot(k));
    if (state->object) *state->object = Map(object());
    for (auto& [k, v] : state->velocity) v = Map(velocity(k));
    if (state->object_velocity) *state->object_velocity = Map(object_velocity());
  }

 private:
  static Eigen::Map<PoseVec> Map(double* p) { return Eigen::Map<PoseVec>(p); }
  std::vector<double> values_;
  std::map<int, int> robot_, velocity_;  // offsets into values_
  int object_ = -1, object_velocity_ = -1;
};

// The parameter blocks of one term, in the cost function's order: each
// end's pose (none for robot i), followed by its velocity when it moves.
std::vector<double*> BlocksOf(int self_id, const Term& t, Blocks* blocks) {
  const bool moving = t.dt > 0;
  const int observer = t.bearing->observer, target = t.bearing->target;
  std::vector<double*> out;
  if (observer != self_id) out.push_back(blocks->robot(observer));
  if (moving) out.push_back(blocks->velocity(observer));
  if (t.object_target) {
    out.push_back(blocks->object());
    if (moving) out.push_back(blocks->object_velocity());
  } else {
    if (target != self_id) out.push_back(blocks->robot(target));
    if (moving) out.push_back(blocks->velocity(target));
  }
  return out;
}

// r = W (v - mean), W^T W = covariance^-1: a velocity's prior (eq. M2) or
// robot i's odometry.
class VelocityPrior final : public ceres::SizedCostFunction<3, 3> {
 public:
  explicit VelocityPrior(const BodyVelocity& v)
      : mean_(v.twist),
        whiten_(Eigen::LLT<Eigen::Matrix3d>(v.covariance)
                    .matrixL()
                    .solve(Eigen::Matrix3d::Identity())) {}

  bool Evaluate(double const* const* v, double* r, double** jacobians) const override {
    Eigen::Map<Eigen::Vector3d> residual(r);
    residual = whiten_ * (Eigen::Map<const Eigen::Vector3d>(v[0]) - mean_);
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> d_r_d_v(jacobians[0]);
      d_r_d_v = whiten_;
    }
    return true;
  }

 private:
  Eigen::Vector3d mean_;
  Eigen::Matrix3d whiten_;
};

// Eq. (M2): a velocity's prior `elapsed` [s] after its estimate (none: zero
// mean), reverting to the per-axis spread `sigma` with white acceleration
// `acceleration` (per-axis square roots of the spectral density).
BodyVelocity PriorAfter(const std::optional<BodyVelocity>& previous, double elapsed,
                        const Eigen::Vector3d& sigma, const Eigen::Vector3d& acceleration) {
  const Eigen::Vector3d s2 = sigma.cwiseAbs2();
  BodyVelocity prior;
  prior.covariance = s2.asDiagonal();
  if (!previous) return prior;
  Eigen::Vector3d a;
  for (int k = 0; k < 3; ++k) {
    a(k) = std::exp(-elapsed * acceleration(k) * acceleration(k) / (2 * s2(k)));
  }
  prior.twist = a.cwiseProduct(previous->twist);
  prior.covariance = a.asDiagonal() * previous->covariance * a.asDiagonal();
  prior.covariance.diagonal() += s2 - a.cwiseAbs2().cwiseProduct(s2);
  return prior;
}

// The product of two Gaussians on one velocity.
BodyVelocity Fuse(const BodyVelocity& a, const BodyVelocity& b) {
  const Eigen::Matrix3d ia = a.covariance.inverse(), ib = b.covariance.inverse();
  BodyVelocity f;
  f.covariance = (ia + ib).inverse();
  f.twist = f.covariance * (ia * a.twist + ib * b.twist);
  return f;
}

// kConstantVelocity's priors, owned here (the problems do not take ownership).
struct VelocityPriors {
  std::map<int, BodyVelocity> robot;  // robot i's included
  std::optional<BodyVelocity> object;
  std::map<int, std::unique_ptr<ceres::CostFunction>> robot_cost;
  std::unique_ptr<ceres::CostFunction> object_cost;
  std::unique_ptr<ceres::CostFunction> odometry_cost;  // on robot i's velocity
};

ceres::Problem::Options ProblemOptions() {
  ceres::Problem::Options o;
  o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.enable_fast_removal = false;
  return o;
}

// Adds the inlier terms, and the priors of the velocities they involve;
// robots whose heading is not estimated keep theta.
void Build(int self_id, std::vector<Term>* terms, const State& state, Blocks* blocks,
           ceres::LossFunction* loss, ceres::Manifold* fixed_heading, const VelocityPriors& priors,
           ceres::Problem* problem) {
  for (Term& t : *terms) {
    if (!t.inlier) continue;
    t.id = problem->AddResidualBlock(t.cost.get(), loss, BlocksOf(self_id, t, blocks));
  }
  for (const auto& [k, p] : state.robots) {
    if (problem->HasParameterBlock(blocks->robot(k)) && !state.heading_free.count(k)) {
      problem->SetManifold(blocks->robot(k), fixed_heading);
    }
  }
  for (const auto& [k, v] : state.velocity) {
    double* block = blocks->velocity(k);
    if (!problem->HasParameterBlock(block)) continue;
    problem->AddResidualBlock(priors.robot_cost.at(k).get(), nullptr, block);
    if (k == self_id && priors.odometry_cost) {
      problem->AddResidualBlock(priors.odometry_cost.get(), nullptr, block);
    }
  }
  if (state.object_velocity && problem->HasParameterBlock(blocks->object_velocity())) {
    problem->AddResidualBlock(priors.object_cost.get(), nullptr, blocks->object_velocity());
  }
}

// Problems with more parameters than this solve with a sparse Cholesky.
constexpr int kDenseParameters = 40;

// The relative cost change that ends a solve: the final one's, and the
// robust solve's, which only places the residuals for the gate (with the
// Cauchy loss its convergence turns linear after the first few steps, each
// then moving the poses by far less than their sigmas).
constexpr double kFunctionTolerance = 1e-10;
constexpr double kGatingFunctionTolerance = 1e-6;

int RunSolver(int max_iterations, double function_tolerance, ceres::Problem* problem,
              double* initial, double* final) {
  ceres::Solver::Options o;
  // Each bearing involves at most four blocks (two poses, two velocities),
  // so J^T J is sparse once the team is large: the dense product costs
  // rows x parameters^2, the sparse one rows x 12^2.
  o.linear_solver_type = problem->NumParameters() > kDenseParameters ? ceres::SPARSE_NORMAL_CHOLESKY
                                                                     : ceres::DENSE_NORMAL_CHOLESKY;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = function_tolerance;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-10;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary s;
  ceres::Solve(o, problem, &s);
  if (initial) *initial = s.initial_cost;
  *final = s.final_cost;
  return s.num_successful_steps + s.num_unsuccessful_steps;
}

std::unique_ptr<ceres::LossFunction> MakeLoss(const EstimatorOptions& o) {
  switch (o.loss) {
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(o.loss_scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(o.loss_scale);
    case RobustLoss::kTrivial:
      break;
  }
  return nullptr;
}

double Cost(ceres::Problem* problem) {
  double cost = 0;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return cost;
}

}  // namespace

TeamEstimator::TeamEstimator(int self_id, TeamModel model, EstimatorOptions options)
    : self_id_(self_id), model_(std::move(model)), options_(std::move(options)) {
  std::string error;
  CHECK(model_.IsValid(&error)) << "TeamEstimator: model: " << error;
  CHECK(options_.IsValid(&error)) << "TeamEstimator: options: " << error;
  CHECK(model_.robots.count(self_id_)) << "TeamEstimator: robot " << self_id_ << " not in model";
}

void TeamEstimator::Add(const FrameDetections& frame) {
  for (FrameDetections& f : buffer_) {
    if (f.observer == frame.observer && f.stamp == frame.stamp) {
      f = frame;
      return;
    }
  }
  buffer_.push_back(frame);
}

void TeamEstimator::Reset() {
  buffer_.clear();
  previous_.reset();
  last_search_.reset();
}

TeamEstimate TeamEstimator::Update(Nanoseconds now, const std::vector<FrameDetections>& frames) {
  for (const FrameDetections& f : frames) Add(f);
  return Solve(now);
}

TeamEstimate TeamEstimator::Update(Nanoseconds now, const std::vector<FrameDetections>& frames,
                                   const BodyVelocity& odometry) {
  for (const FrameDetections& f : frames) Add(f);
  return Solve(now, odometry);
}

TeamEstimate TeamEstimator::Solve(Nanoseconds now) { return SolveAt(now, nullptr); }

TeamEstimate TeamEstimator::Solve(Nanoseconds now, const BodyVelocity& odometry) {
  const Eigen::Matrix3d& c = odometry.covariance;
  CHECK(odometry.twist.allFinite() && c.allFinite() && c.isApprox(c.transpose()) &&
        Eigen::LLT<Eigen::Matrix3d>(c).info() == Eigen::Success && c.determinant() > 0)
      << "TeamEstimator::Solve: odometry needs a finite twist and a positive definite covariance";
  return SolveAt(now, &odometry);
}

TeamEstimate TeamEstimator::SolveAt(Nanoseconds now, const BodyVelocity* odometry) {
  TeamEstimate out;
  out.stamp = now;
  out.self.robot = {self_id_, Pose2(), model_.robots.at(self_id_).footprint};
  out.self.stamp = now;
  EstimatorSummary& summary = out.summary;
  const bool moving = options_.motion == MotionModel::kConstantVelocity;
  summary.motion = options_.motion;
  summary.odometry = moving && odometry;

  const std::vector<Bearing> bearings =
      ei::SelectBearings(model_, buffer_, now, options_, &summary);
  // Stale frames never become fresh; future ones were refused and counted.
  std::erase_if(buffer_, [&](const FrameDetections& f) {
    return f.stamp < now - options_.window || f.stamp > now;
  });

  const TeamEstimate* previous = previous_ && options_.warm_start &&
                                         now - previous_->stamp <= options_.max_warm_start_age &&
                                         now >= previous_->stamp
                                     ? &*previous_
                                     : nullptr;
  // Seeds from the newest detection per (observer, target): an observer's
  // older views of a moving target disagree with its present pose.
  std::vector<Bearing> newest;
  std::copy_if(bearings.begin(), bearings.end(), std::back_inserter(newest),
               [](const Bearing& b) { return b.newest; });
  const std::vector<ei::View> views = ei::LocalViews(model_, newest);
  // The previous estimate as the seed when every view agrees with it (the
  // search could not find a seed more views agree with), or, climbed, while
  // the last search is recent; else the search.
  std::optional<ei::Placement> warm;
  if (previous && options_.skip_search_when_warm_agrees) {
    ei::WarmSeed w =
        ei::ClimbFrom(self_id_, model_, views, options_, WarmPlacement(*previous, views));
    const bool recent =
        last_search_ && now >= *last_search_ && now - *last_search_ < options_.search_interval;
    if (w.all_agree || recent) warm = std::move(w.placement);
  }
  summary.searched = !warm;
  if (summary.searched) last_search_ = now;
  State state{
      warm ? *std::move(warm) : ei::Seed(self_id_, model_, views, options_, previous), {}, {}};
  std::vector<Term> terms = MakeTerms(self_id_, model_, bearings, state, now, options_, &summary);

  // Eq. (M2): priors, and the velocities start at their means.
  VelocityPriors priors;
  if (moving) {
    const double elapsed = previous ? ToSeconds(now - previous->stamp) : 0.0;
    const Eigen::Vector3d acceleration(options_.acceleration_sigma, options_.acceleration_sigma,
                                       options_.angular_acceleration_sigma);
    const Eigen::Vector3d robot_sigma(options_.robot_speed_sigma, options_.robot_speed_sigma,
                                      options_.robot_turn_rate_sigma);
    const Eigen::Vector3d object_sigma(options_.object_speed_sigma, options_.object_speed_sigma,
                                       options_.object_turn_rate_sigma);
    auto add_robot = [&](int k, const std::optional<BodyVelocity>& before) {
      priors.robot[k] = PriorAfter(before, elapsed, robot_sigma, acceleration);
      priors.robot_cost[k] = std::make_unique<VelocityPrior>(priors.robot[k]);
      state.velocity[k] = priors.robot[k].twist;
    };
    add_robot(self_id_, previous ? previous->self_velocity : std::nullopt);
    for (const auto& [k, p] : state.robots) {
      const NeighbourEstimate* n = previous ? previous->Find(k) : nullptr;
      add_robot(k, n ? n->velocity : std::nullopt);
    }
    if (state.object) {
      priors.object = PriorAfter(previous ? previous->object_velocity : std::nullopt, elapsed,
                                 object_sigma, acceleration);
      priors.object_cost = std::make_unique<VelocityPrior>(*priors.object);
      state.object_velocity = priors.object->twist;
    }
    if (odometry) priors.odometry_cost = std::make_unique<VelocityPrior>(*odometry);
  }

  ceres::SubsetManifold fixed_heading(3, {2});
  const std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options_);
  Blocks blocks(state);
  auto problem = std::make_unique<ceres::Problem>(ProblemOptions());
  Build(self_id_, &terms, state, &blocks, loss.get(), &fixed_heading, priors, problem.get());

  // Warm start: the previous estimate as a second seed, kept when its robust
  // cost is lower (it is in robot i's frame of the previous stamp; the seed
  // only has to land in the right basin).
  if (!summary.searched) {
    summary.warm_started = true;
  } else if (previous && problem->NumResidualBlocks() > 0) {
    State warm = state;
    for (auto& [k, p] : warm.robots) {
      if (const NeighbourEstimate* n = previous->Find(k)) p = ToVec(n->estimate.robot.pose);
    }
    if (warm.object && previous->object) {
      *warm.object = PoseVec(previous->object->position.x(), previous->object->position.y(),
                             previous->object->theta);
    }
    const State scratch = state;
    const double scratch_cost = Cost(problem.get());
    blocks.Load(warm);
    if (Cost(problem.get()) < scratch_cost) {
      summary.warm_started = true;
    } else {
      blocks.Load(scratch);
    }
  }

  if (problem->NumResidualBlocks() > 0) {
    summary.iterations += RunSolver(options_.max_iterations, kGatingFunctionTolerance,
                                    problem.get(), &summary.initial_cost, &summary.final_cost);
    blocks.Store(&state);
    // Gate on the whitened squared norm, without the loss.
    for (Term& t : terms) {
      double cost = 0;
      problem->EvaluateResidualBlock(t.id, false, &cost, nullptr, nullptr);
      if (!(2 * cost <= t.chi2)) {
        t.inlier = false;
        ++summary.rejected_outliers;
      }
    }
  }

  // What the inliers still place: a robot that made no inlier bearing has
  // no heading information; an entity in no inlier term is not estimated.
  std::set<int> involved, observing;
  bool object_seen = false;
  for (const Term& t : terms) {
    if (!t.inlier) continue;
    if (!t.is_range && t.bearing->observer != self_id_) observing.insert(t.bearing->observer);
    involved.insert(t.bearing->observer);
    if (t.object_target) {
      object_seen = true;
    } else {
      involved.insert(t.bearing->target);
    }
  }
  for (auto it = state.robots.begin(); it != state.robots.end();) {
    if (!observing.count(it->first)) state.heading_free.erase(it->first);
    it = involved.count(it->first) ? std::next(it) : state.robots.erase(it);
  }
  std::erase_if(state.velocity, [&](const auto& kv) {
    return kv.first != self_id_ && !state.robots.count(kv.first);
  });
  if (!object_seen) {
    state.object.reset();
    state.object_velocity.reset();
  }
  for (Term& t : terms) {
    // Terms whose observer lost its heading cannot be used either.
    if (t.inlier && t.bearing->observer != self_id_ &&
        !state.heading_free.count(t.bearing->observer)) {
      t.inlier = false;
      ++summary.unplaced;
    }
  }

  const bool any = std::any_of(terms.begin(), terms.end(), [](const Term& t) { return t.inlier; });
  if (any) {
    problem = std::make_unique<ceres::Problem>(ProblemOptions());
    ceres::LossFunction* final_loss = options_.refine_after_gating ? nullptr : loss.get();
    Build(self_id_, &terms, state, &blocks, final_loss, &fixed_heading, priors, problem.get());
    summary.iterations += RunSolver(options_.max_iterations, kFunctionTolerance, problem.get(),
                                    nullptr, &summary.final_cost);
    blocks.Store(&state);
  }
  for (const Term& t : terms) {
    if (!t.inlier) continue;
    (t.is_range ? summary.used_ranges : summary.used_bearings)++;
  }

  // Covariance of every pose block (ambient 3x3; a held heading gets zero).
  std::map<const double*, Eigen::Matrix3d> covariance;
  if (any && options_.compute_covariance) {
    std::vector<double*> solved;
    auto add = [&](double* b) {
      if (problem->HasParameterBlock(b)) solved.push_back(b);
    };
    for (const auto& [k, p] : state.robots) add(blocks.robot(k));
    if (state.object) add(blocks.object());
    for (const auto& [k, v] : state.velocity) add(blocks.velocity(k));
    if (state.object_velocity) add(blocks.object_velocity());
    summary.covariance_ok = BlockCovariances(problem.get(), solved, &covariance);
    if (!summary.covariance_ok) {
      summary.message = "covariance: rank deficient (some pose is not observed)";
    }
  }
  const double kUniformAngleVariance = M_PI * M_PI / 3;
  auto covariance_of = [&](const double* block, bool heading) {
    const auto it = covariance.find(block);
    Eigen::Matrix3d c =
        it != covariance.end()
            ? it->second
            : Eigen::Vector3d(1, 1, kUniformAngleVariance).asDiagonal().toDenseMatrix();
    if (!heading) {
      c.row(2).setZero();
      c.col(2).setZero();
      c(2, 2) = kUniformAngleVariance;
    }
    return c;
  };

  // Stamps of the newest inlier measurement per entity.
  std::map<int, Nanoseconds> robot_stamp;
  std::map<int, int> group_corners;
  Nanoseconds object_stamp{0}, theta_stamp{0};
  bool theta_seen = false;
  for (const Term& t : terms) {
    if (!t.inlier) continue;
    const Bearing& b = *t.bearing;
    robot_stamp[b.observer] = std::max(robot_stamp[b.observer], b.stamp);
    if (t.object_target) {
      object_stamp = std::max(object_stamp, b.stamp);
      if (++group_corners[b.group] >= 2) {
        theta_stamp = std::max(theta_stamp, b.stamp);
        theta_seen = true;
      }
    } else {
      robot_stamp[b.target] = std::max(robot_stamp[b.target], b.stamp);
    }
  }

  // A velocity no used term involves keeps its prior (robot i's fused with
  // its odometry); a solved one without covariance keeps the prior's.
  auto velocity_of = [&](const PoseVec& v, double* block, const BodyVelocity& prior) {
    if (!any || !problem->HasParameterBlock(block)) return prior;
    BodyVelocity out_v;
    out_v.twist = v;
    const auto it = covariance.find(block);
    out_v.covariance = it != covariance.end() ? it->second : prior.covariance;
    return out_v;
  };
  if (moving) {
    const BodyVelocity& self_prior = priors.robot.at(self_id_);
    out.self_velocity = velocity_of(state.velocity.at(self_id_), blocks.velocity(self_id_),
                                    odometry ? Fuse(self_prior, *odometry) : self_prior);
  }

  for (auto& [k, p] : state.robots) {
    if (!problem->HasParameterBlock(blocks.robot(k))) continue;
    NeighbourEstimate n;
    n.heading_observed = state.heading_free.count(k) > 0;
    n.estimate.robot = {k, Pose2(p.x(), p.y(), WrapAngle(p.z())), model_.robots.at(k).footprint};
    n.estimate.covariance = covariance_of(blocks.robot(k), n.heading_observed);
    n.estimate.stamp = robot_stamp[k];
    if (moving)
      n.velocity = velocity_of(state.velocity.at(k), blocks.velocity(k), priors.robot.at(k));
    out.neighbours.push_back(n);
  }
  if (state.object && problem->HasParameterBlock(blocks.object())) {
    const PoseVec& o = *state.object;
    ObjectEstimate e;
    e.position = o.head<2>();
    e.theta = WrapAngle(o.z());
    out.object_covariance = covariance_of(blocks.object(), true);
    e.position_covariance = out.object_covariance.topLeftCorner<2, 2>();
    e.sigma_theta = std::sqrt(out.object_covariance(2, 2));
    e.stamp = object_stamp;
    e.theta_stamp = theta_seen                       ? theta_stamp
                    : previous_ && previous_->object ? previous_->object->theta_stamp
                                                     : Nanoseconds{0};
    out.object = e;
    out.object_fresh = true;
    if (moving) {
      out.object_velocity =
          velocity_of(*state.object_velocity, blocks.object_velocity(), *priors.object);
    }
  } else if (previous_ && previous_->object) {
    out.object = previous_->object;
    out.object_covariance = previous_->object_covariance;
    out.object_fresh = false;
  }
  previous_ = out;
  return out;
}

}  // namespace corral
