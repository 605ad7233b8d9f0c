// The decentralized test for object closure (Pereira, Campos, Kumar, Sections
// 2-3): configuration-space objects C_obj, the difference body D_theta, the
// constraints g_j (eqs. 8-13), the rotation-robust sets J_i (Section 3.3) and
// polygonal robots (Section 3.4), per robot and for the team.
#pragma once

#include <numbers>
#include <string>
#include <vector>

#include "corral/control/footprint.h"
#include "corral/control/geometry.h"

namespace corral {

// Absolute object orientations [theta_min, theta_max] [rad] (Section 3.3:
// theta_o -+ dT * omega_max). theta_min == theta_max is a single slice.
struct RotationInterval {
  double theta_min = 0.0;
  double theta_max = 0.0;

  static RotationInterval Fixed(double theta) { return {theta, theta}; }
  static RotationInterval Around(double theta, double half_width) {
    return {theta - half_width, theta + half_width};
  }
  double Width() const { return theta_max - theta_min; }
  bool Contains(double theta) const { return theta >= theta_min && theta <= theta_max; }
  // A full turn (2 pi rad) or more: every orientation is reachable.
  bool IsFullTurn() const { return Width() >= 2.0 * std::numbers::pi; }
  // The same set of orientations as a full turn at most wide: a full turn
  // or more becomes [theta - pi, theta + pi] (theta the object's orientation),
  // anything narrower is returned unchanged.
  RotationInterval ClampedToOneTurn(double theta) const {
    return IsFullTurn() ? Around(theta, std::numbers::pi) : *this;
  }
};

// The object O in its body frame and what every robot precomputes from it
// (Section 5: I_i can be computed off-line): the difference body
// D_0 = O (+) (-O), centrally symmetric with up to 2m edges in parallel pairs.
class ObjectModel {
 public:
  explicit ObjectModel(Footprint shape);

  const Footprint& shape() const { return shape_; }
  // O as a rounded convex set in the body frame.
  RoundedConvex Body() const { return shape_.At(Pose2()); }
  // The polygonal core of D_0 (absent for a circular object) and its radius:
  // D_0 = core (+) B(2 r_O).
  const std::optional<ConvexPolygon>& DifferenceCore() const { return d_core_; }
  double DifferenceRadius() const { return 2.0 * shape_.radius(); }
  // Outward normal angles a_j and support values h_j of D_0's core edges.
  const std::vector<double>& NormalAngles() const { return normal_angles_; }
  const std::vector<double>& Offsets() const { return offsets_; }
  const std::vector<Vec2>& Normals() const { return normals_; }
  // rho_max: the largest radius of D_0's core [m] (0 for a circle); bounds how
  // fast D_theta moves as theta turns.
  double RhoMax() const { return rho_max_; }

  // The object at world_from_object.
  RoundedConvex At(const Pose2& world_from_object) const { return shape_.At(world_from_object); }

 private:
  Footprint shape_;
  std::optional<ConvexPolygon> d_core_;
  std::vector<double> normal_angles_;
  std::vector<double> offsets_;
  std::vector<Vec2> normals_;
  double rho_max_ = 0.0;
};

// C_OBJ_i = A_i (+) (-R(theta) O) (eq. 1, Section 3.4), the object positions
// at orientation theta that would overlap robot i, in the world frame. For a
// point robot at p it is p + (-O_theta) (Figure 2).
RoundedConvex CObj(const ObjectModel& object, double theta, const RoundedConvex& robot);

// How a polygonal (or circular) robot's pair test is done.
enum class PolygonMethod {
  // Proposition 3: point robots at the closest pair of points. Conservative.
  kVirtualPoints,
  // C_OBJ_k and C_OBJ_l overlap iff 0 in int(A_l (+) (-A_k) (+) D_theta). Over
  // an interval this is certified with a Lipschitz bound in theta and, where
  // the virtual-point test is tighter, falls back to it (either sound test
  // accepting is sound). The default.
  kExact,
};

const char* ToString(PolygonMethod method);

struct ClosureOptions {
  PolygonMethod method = PolygonMethod::kExact;
  // The exact method over an interval refines theta until its margin is
  // certified to within this [m] of the true worst slice.
  double margin_tolerance = 1e-3;
  // ... or this many slices have been evaluated per pair.
  int max_slices = 128;
  // Constraints within this [m] of the largest are "equally close": their
  // gradients are combined into the generalized gradient (Section 4).
  double tie_tolerance = 1e-9;

  bool IsValid(std::string* error) const;
};

// g between robot i and one neighbour k over a rotation interval: the largest
// of the constraints g_j (eqs. 10-13; with rotation, J_i of Section 3.3, Figure
// 6). value < 0 iff C_OBJ_i and C_OBJ_k overlap for every theta of the
// interval (sufficient condition for the polygonal methods).
struct PairConstraint {
  double value = 0.0;                // [m]; the margin
  Vec2 d_value_d_qi = Vec2::Zero();  // unit gradient w.r.t. robot i's position
                                     // (generalized gradient on ties);
                                     // d/dq_k = -d/dq_i (Lemma 2, eq. 14)
  int constraint = -1;               // j: 0..E-1 the edges of D_0's core (CCW),
                                     // E..2E-1 the arcs at its vertices; -1 for
                                     // a circular object or the exact polygon test
  double theta_star = 0.0;           // the worst orientation in the interval [rad]
  bool satisfied() const { return value < 0.0; }
};

// The point-robot constraint (robots grown by their radii, Section 3.5):
// d = p_k - p_i [m] in the world frame, radius = r_i + r_k [m]. Exact: value is
// max over theta in the interval of the signed distance of d to the boundary
// of D_theta (+) B(radius) (the arc formula of docs/design.md, Closure geometry), so for a single
// slice it is the Euclidean signed distance.
PairConstraint PointPairConstraint(const ObjectModel& object, const Vec2& d, double radius,
                                   const RotationInterval& interval,
                                   const ClosureOptions& options = {});

// The constraint between robot i (`self`) and neighbour k, both placed in the
// world frame, by the chosen method.
PairConstraint RobotPairConstraint(const ObjectModel& object, const RoundedConvex& self,
                                   const RoundedConvex& neighbour, const RotationInterval& interval,
                                   const ClosureOptions& options = {});

// Robot i's test against its left (i-1) and right (i+1) neighbours
// (Propositions 1 and 2: q_i in Gamma_i, or J_{i-1} and J_{i+1} with
// rotation).
struct RobotClosure {
  PairConstraint left;
  PairConstraint right;
  bool satisfied() const { return left.satisfied() && right.satisfied(); }
  // The active side: the neighbour whose constraint is the largest.
  bool right_active() const { return right.value >= left.value; }
  const PairConstraint& active() const { return right_active() ? right : left; }
  double margin() const { return active().value; }  // [m]
};

RobotClosure TestRobot(const ObjectModel& object, const RoundedConvex& self,
                       const RoundedConvex& left, const RoundedConvex& right,
                       const RotationInterval& interval, const ClosureOptions& options = {});

// A robot of the team as the test sees it.
struct Robot {
  int id = 0;
  Pose2 pose;  // world_from_robot
  Footprint footprint = Footprint::Point();
};

// Indices into robots, sorted counter-clockwise by the angle of each robot's
// position around `centre` (the object's position). The project computes the
// paper's numbering itself and never trusts input order.
std::vector<int> CounterClockwiseOrder(const std::vector<Robot>& robots, const Vec2& centre);

// The ring check: with robots in counter-clockwise order, the closed curve
// through each C_OBJ_i and a witness point of every consecutive overlap winds
// around the object's position, and that position lies in no C_OBJ_i. Evaluated
// at object_pose's theta. With the pair constraints over an interval holding,
// it makes the object caged over the interval (Proposition 1's annulus
// argument, slice by slice).
bool RingEnclosesObject(const ObjectModel& object, const Pose2& object_pose,
                        const std::vector<Robot>& robots, const std::vector<int>& ccw_order);

struct TeamRobotVerdict {
  int index = 0;  // into the input robots
  int left = 0;   // index of the left (clockwise) neighbour
  int right = 0;  // index of the right (counter-clockwise) neighbour
  RobotClosure closure;
};

// The team verdict: every robot's test (in counter-clockwise order) and the
// ring check. caged means object closure holds over the whole interval.
struct TeamClosure {
  bool all_satisfied = false;
  bool encloses = false;
  bool caged = false;
  std::vector<TeamRobotVerdict> robots;  // in counter-clockwise order
};

// Precondition: at least two robots; interval contains object_pose.theta.
TeamClosure TestTeam(const ObjectModel& object, const Pose2& object_pose,
                     const std::vector<Robot>& robots, const RotationInterval& interval,
                     const ClosureOptions& options = {});

}  // namespace corral
