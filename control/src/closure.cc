// The decentralized closure test: C_obj, D_theta, g_j, J_i, polygonal robots.
#include "corral/control/closure.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "corral/base/check.h"
#include "geometry_internal.h"

namespace corral {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Vec2 Unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

// One candidate for the largest constraint: its value, gradient w.r.t. d
// (= p_k - p_i), label and worst orientation.
struct Candidate {
  double value;
  Vec2 d_value_d_d;
  int constraint;
  double theta_star;
};

// Keeps the largest candidate and the distinct gradients of those within
// tolerance of it, for the generalized gradient (Section 4, eq. 4 remark).
class Argmax {
 public:
  explicit Argmax(double tolerance) : tolerance_(tolerance) {}

  void Add(const Candidate& c) {
    if (c.value > best_.value + tolerance_) {
      best_ = c;
      ties_.clear();
      ties_.push_back(c.d_value_d_d);
      return;
    }
    if (c.value < best_.value - tolerance_) return;
    if (c.value > best_.value) {
      const std::vector<Vec2> keep = ties_;
      best_ = c;
      ties_.clear();
      for (const Vec2& g : keep) AddTie(g);
      AddTie(c.d_value_d_d);
      return;
    }
    AddTie(c.d_value_d_d);
  }

  const Candidate& best() const { return best_; }

  // The largest constraint; its gradient w.r.t. q_i is -d/dd.
  PairConstraint Result() const {
    Vec2 g = Vec2::Zero();
    for (const Vec2& t : ties_) g += t;
    if (ties_.size() > 1 && g.norm() > 1e-9) {
      g.normalize();
    } else {
      g = best_.d_value_d_d;
    }
    return {best_.value, -g, best_.constraint, best_.theta_star};
  }

 private:
  void AddTie(const Vec2& g) {
    for (const Vec2& t : ties_) {
      if ((t - g).squaredNorm() < 1e-18) return;
    }
    ties_.push_back(g);
  }

  double tolerance_;
  Candidate best_{-kInf, Vec2::Zero(), -1, 0.0};
  std::vector<Vec2> ties_;
};

// max over unit n in the cone [b0, b1] (counter-clockwise, narrower than pi)
// of n . w, and the maximizing n; at_end says which end attains it (-1 none).
struct ConeMax {
  double value;
  Vec2 n;
  int at_end;
};

ConeMax MaxDotOverCone(const Vec2& w, const Vec2& b0, const Vec2& b1) {
  if (Cross(b0, w) > 0.0 && Cross(w, b1) > 0.0) {
    const double len = w.norm();
    return {len, w / len, -1};
  }
  const double d0 = b0.dot(w);
  const double d1 = b1.dot(w);
  return d0 >= d1 ? ConeMax{d0, b0, 0} : ConeMax{d1, b1, 1};
}

// theta in the interval, given the body-frame arc angle s = phi - theta.
double ThetaFor(double phi, const Vec2& n, const RotationInterval& interval) {
  const double t = phi - std::atan2(n.y(), n.x());
  const double mid = 0.5 * (interval.theta_min + interval.theta_max);
  return std::clamp(mid + WrapAngle(t - mid), interval.theta_min, interval.theta_max);
}

// Fixed theta: the signed distance of x (body frame) to D_0's core, with the
// gradient in the body frame and the feature that attains it.
PairConstraint SliceConstraint(const ObjectModel& object, const Vec2& x, double theta,
                               double radius, double tie_tolerance) {
  const ConvexPolygon& d = *object.DifferenceCore();
  const std::vector<Vec2>& normals = object.Normals();
  const std::vector<double>& offsets = object.Offsets();
  const int e = d.size();
  Argmax inside(tie_tolerance);
  bool outside = false;
  for (int j = 0; j < e; ++j) {
    const double g = normals[j].dot(x) - offsets[j];  // eqs. (10)-(13)
    outside = outside || g > 0.0;
    inside.Add({g, Rotate(normals[j], theta), j, theta});
  }
  if (!outside) {
    PairConstraint r = inside.Result();
    r.value -= radius;
    return r;
  }
  // Outside D: the Euclidean distance to its nearest edge or vertex.
  double best = kInf;
  Vec2 grad = Vec2::Zero();
  int feature = -1;
  for (int j = 0; j < e; ++j) {
    const Vec2& a = d.vertex(j);
    const Vec2 edge = d.Edge(j);
    const double t = std::clamp((x - a).dot(edge) / edge.squaredNorm(), 0.0, 1.0);
    const Vec2 q = a + t * edge;
    const double dist = (x - q).norm();
    if (dist < best) {
      best = dist;
      grad = (x - q) / dist;
      feature = t <= 0.0 ? e + j : (t >= 1.0 ? e + (j + 1) % e : j);
    }
  }
  return {best - radius, -Rotate(grad, theta), feature, theta};
}

// Over an interval: max over s in the arc {|d| u(s)} of the signed distance to
// D_0's core, evaluated per edge normal and per vertex arc in closed form.
PairConstraint ArcConstraint(const ObjectModel& object, const Vec2& d, double radius,
                             const RotationInterval& interval, double tie_tolerance) {
  const ConvexPolygon& core = *object.DifferenceCore();
  const std::vector<Vec2>& normals = object.Normals();
  const std::vector<double>& offsets = object.Offsets();
  const int e = core.size();
  const double rho = d.norm();
  const double phi = std::atan2(d.y(), d.x());
  const double half = 0.5 * interval.Width();
  // The arc of body-frame directions s in [phi - theta_max, phi - theta_min].
  const Vec2 u_lo = Unit(phi - interval.theta_max);
  const Vec2 u_hi = Unit(phi - interval.theta_min);
  const Vec2 u_mid = Unit(phi - 0.5 * (interval.theta_min + interval.theta_max));
  const double cos_half = half >= std::numbers::pi ? -2.0 : std::cos(half);
  const Vec2 radial = d / rho;
  auto in_arc = [&](const Vec2& n) { return n.dot(u_mid) >= cos_half; };

  // g_j^Theta = |d| max over the arc of cos(s - a_j) - h_j (docs/design.md, Closure geometry).
  Argmax edges(tie_tolerance);
  for (int j = 0; j < e; ++j) {
    const Vec2& n = normals[j];
    if (in_arc(n)) {
      edges.Add({rho - offsets[j], radial, j, ThetaFor(phi, n, interval)});
    } else {
      const bool lo = n.dot(u_lo) >= n.dot(u_hi);
      const double theta = lo ? interval.theta_max : interval.theta_min;
      edges.Add({rho * n.dot(lo ? u_lo : u_hi) - offsets[j], Rotate(n, theta), j, theta});
    }
  }
  // Inside D_0's core the edges give the exact value; outside, the vertex arcs
  // carry the Euclidean distance (the round parts of D (+) B(radius)).
  if (edges.best().value <= 0.0) {
    PairConstraint r = edges.Result();
    r.value -= radius;
    return r;
  }
  Argmax all = edges;
  const Vec2 u_anti = -u_mid;
  for (int j = 0; j < e; ++j) {
    const Vec2& v = core.vertex(j);
    const Vec2& n0 = normals[(j + e - 1) % e];
    const Vec2& n1 = normals[j];
    // An upper bound: |d| - min(h) over the cone, h >= min(h_{j-1}, h_j).
    if (rho - std::min(offsets[(j + e - 1) % e], offsets[j]) < all.best().value - tie_tolerance) {
      continue;
    }
    // The cone [n0, n1] split where the arc starts or ends and where the
    // nearest arc end switches (the direction opposite the arc's middle).
    std::array<Vec2, 5> cuts;
    std::array<double, 5> key{};
    int k = 1;
    cuts[0] = n0;
    for (const Vec2& b : {u_lo, u_hi, u_anti}) {
      if (!(Cross(n0, b) > 0.0 && Cross(b, n1) > 0.0)) continue;
      int at = k++;
      const double a = std::atan2(Cross(n0, b), n0.dot(b));
      for (; at > 1 && key[at - 1] > a; --at) {
        cuts[at] = cuts[at - 1];
        key[at] = key[at - 1];
      }
      cuts[at] = b;
      key[at] = a;
    }
    cuts[k++] = n1;
    for (int c = 0; c + 1 < k; ++c) {
      const Vec2& b0 = cuts[c];
      const Vec2& b1 = cuts[c + 1];
      const Vec2 mid = (b0 + b1).normalized();
      const bool end0 = c == 0;
      const bool end1 = c + 2 == k;
      auto label = [&](const ConeMax& m) {
        if (m.at_end == 0 && end0) return (j + e - 1) % e;
        if (m.at_end == 1 && end1) return j;
        return e + j;
      };
      if (in_arc(mid)) {
        // max over n of |d| - n . v: the arc reaches every such direction.
        const ConeMax m = MaxDotOverCone(-v, b0, b1);
        all.Add({rho + m.value, radial, label(m), ThetaFor(phi, m.n, interval)});
      } else {
        const bool lo = mid.dot(u_lo) >= mid.dot(u_hi);
        const double theta = lo ? interval.theta_max : interval.theta_min;
        const ConeMax m = MaxDotOverCone(rho * (lo ? u_lo : u_hi) - v, b0, b1);
        all.Add({m.value, Rotate(m.n, theta), label(m), theta});
      }
    }
  }
  PairConstraint r = all.Result();
  r.value -= radius;
  return r;
}

// sd(0, X (+) D_theta) and its gradient, for the exact polygonal test (X is
// A_k (+) (-A_i)); buffers are reused across the slices of one pair.
class ExactSlices {
 public:
  ExactSlices(const ConvexPolygon& x, const ObjectModel& object) : x_(x), object_(object) {}

  // Moving robot i by delta moves P by -delta: sd(0, P - delta) = sd(delta,
  // P), so the gradient w.r.t. q_i is that of sd at the origin.
  double operator()(double theta, Vec2* d_value_d_qi) {
    if (!object_.DifferenceCore()) {
      const ClosestPoints c = Closest(x_, Vec2::Zero());
      *d_value_d_qi = c.direction;
      return c.distance;
    }
    const std::vector<Vec2>& core = object_.DifferenceCore()->vertices();
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    d_theta_.resize(core.size());
    for (size_t i = 0; i < core.size(); ++i) {
      d_theta_[i] = {c * core[i].x() - s * core[i].y(), s * core[i].x() + c * core[i].y()};
    }
    sum_.clear();
    internal::MergeByAngle(x_.vertices(), d_theta_,
                           [&](const Vec2& p, int, int) { sum_.push_back(p); });
    const internal::BoundaryHit hit = internal::NearestBoundaryToOrigin(sum_);
    *d_value_d_qi = hit.normal;
    return hit.sd;
  }

 private:
  const ConvexPolygon& x_;
  const ObjectModel& object_;
  std::vector<Vec2> d_theta_;
  std::vector<Vec2> sum_;
};

// A point in the interiors of both rounded sets, if their interiors meet.
std::optional<Vec2> InteriorWitness(const RoundedConvex& a, const RoundedConvex& b) {
  const RoundedConvex ca{a.core, a.centre, 0.0};
  const RoundedConvex cb{b.core, b.centre, 0.0};
  const ClosestPoints c = Closest(ca, cb);
  const double r = a.radius + b.radius;
  if (c.distance > 0.0) {
    if (c.distance >= r) return std::nullopt;
    return c.point_a + (c.point_b - c.point_a) * (a.radius / r);
  }
  if (a.core && b.core) {
    // Clip one core by the other's half-planes (Sutherland-Hodgman).
    std::vector<Vec2> poly = a.core->vertices();
    for (const HalfPlane& h : b.core->HalfPlanes()) {
      std::vector<Vec2> next;
      for (size_t i = 0; i < poly.size(); ++i) {
        const Vec2& p = poly[i];
        const Vec2& q = poly[(i + 1) % poly.size()];
        const double gp = h.normal.dot(p) - h.offset;
        const double gq = h.normal.dot(q) - h.offset;
        if (gp <= 0.0) next.push_back(p);
        if ((gp < 0.0) != (gq < 0.0) && gp != gq) next.push_back(p + (q - p) * (gp / (gp - gq)));
      }
      poly.swap(next);
      if (poly.empty()) break;
    }
    if (auto inter = ConvexPolygon::Hull(poly); inter && inter->Area() > 1e-16) {
      return inter->Centroid();
    }
    if (r > 0.0 && a.radius > 0.0 && b.radius > 0.0) return c.point_a;
    return std::nullopt;
  }
  // One core is a point inside (or on) the other; its own radius is positive.
  const Vec2 p = a.core ? cb.centre : ca.centre;
  const double other_radius = a.core ? a.radius : b.radius;
  if (c.distance < 0.0 || other_radius > 0.0) return p;
  return std::nullopt;
}

Vec2 InteriorPoint(const RoundedConvex& s) { return s.core ? s.core->Centroid() : s.centre; }

// The set moved by `offset` [m].
RoundedConvex Shifted(const RoundedConvex& s, const Vec2& offset) {
  RoundedConvex moved = s;
  moved.centre += offset;
  if (moved.core) moved.core = moved.core->Translated(offset);
  return moved;
}

}  // namespace

ObjectModel::ObjectModel(Footprint shape) : shape_(std::move(shape)) {
  CORRAL_CHECK(shape_.kind() != Footprint::Kind::kPoint, "the object needs an area");
  if (!shape_.polygon()) return;
  const ConvexPolygon& o = *shape_.polygon();
  d_core_ = MinkowskiSum(o, o.Reflected());
  for (const HalfPlane& h : d_core_->HalfPlanes()) {
    normals_.push_back(h.normal);
    normal_angles_.push_back(std::atan2(h.normal.y(), h.normal.x()));
    offsets_.push_back(h.offset);
  }
  rho_max_ = d_core_->MaxRadius();
}

RoundedConvex CObj(const ObjectModel& object, double theta, const RoundedConvex& robot) {
  RoundedConvex c;
  c.centre = robot.centre;
  c.radius = robot.radius + object.shape().radius();
  if (const auto& o = object.shape().polygon()) {
    const ConvexPolygon minus_o = o->Transformed(Pose2(0.0, 0.0, theta)).Reflected();
    c.core = robot.core ? MinkowskiSum(*robot.core, minus_o) : minus_o.Translated(robot.centre);
  } else if (robot.core) {
    c.core = robot.core;
  }
  return c;
}

const char* ToString(PolygonMethod method) {
  return method == PolygonMethod::kExact ? "exact" : "virtual";
}

bool ClosureOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(margin_tolerance > 0.0)) return fail("margin_tolerance must be positive");
  if (max_slices < 1) return fail("max_slices must be at least 1");
  if (!(tie_tolerance >= 0.0)) return fail("tie_tolerance must not be negative");
  return true;
}

PairConstraint PointPairConstraint(const ObjectModel& object, const Vec2& d, double radius,
                                   const RotationInterval& interval,
                                   const ClosureOptions& options) {
  CORRAL_CHECK(interval.theta_max >= interval.theta_min, "theta_max < theta_min");
  const double total = radius + object.DifferenceRadius();
  const double rho = d.norm();
  if (!object.DifferenceCore()) {
    // A circular object: D is a disc of radius 2 r_O, the same at every theta.
    return {rho - total, rho > 0.0 ? Vec2(-d / rho) : Vec2::Zero(), -1, interval.theta_min};
  }
  if (rho < 1e-12) {
    const auto& h = object.Offsets();
    const int j = static_cast<int>(std::min_element(h.begin(), h.end()) - h.begin());
    return {-h[j] - total, Vec2::Zero(), j, interval.theta_min};
  }
  if (interval.Width() <= 0.0) {
    return SliceConstraint(object, Rotate(d, -interval.theta_min), interval.theta_min, total,
                           options.tie_tolerance);
  }
  return ArcConstraint(object, d, total, interval, options.tie_tolerance);
}

PairConstraint RobotPairConstraint(const ObjectModel& object, const RoundedConvex& self_in_world,
                                   const RoundedConvex& neighbour_in_world,
                                   const RotationInterval& interval,
                                   const ClosureOptions& options) {
  // Only the relative position matters: self's reference point at 0.
  const RoundedConvex self = Shifted(self_in_world, -self_in_world.centre);
  const RoundedConvex neighbour = Shifted(neighbour_in_world, -self_in_world.centre);
  const double radius = self.radius + neighbour.radius;
  if (!self.core && !neighbour.core) {
    return PointPairConstraint(object, neighbour.centre - self.centre, radius, interval, options);
  }
  // Proposition 3: virtual point robots at the closest pair of points.
  const ClosestPoints c = Closest(RoundedConvex{self.core, self.centre, 0.0},
                                  RoundedConvex{neighbour.core, neighbour.centre, 0.0});
  const Vec2 d = c.distance > 0.0 ? Vec2(c.point_b - c.point_a) : Vec2::Zero();
  const PairConstraint virtual_points = PointPairConstraint(object, d, radius, interval, options);
  if (options.method == PolygonMethod::kVirtualPoints) return virtual_points;

  // Exact: 0 in int(A_k (+) (-A_i) (+) D_theta (+) B(r)).
  const ConvexPolygon x = [&] {
    if (self.core && neighbour.core) return MinkowskiSum(*neighbour.core, self.core->Reflected());
    if (neighbour.core) return neighbour.core->Translated(-self.centre);
    return self.core->Reflected().Translated(neighbour.centre);
  }();
  const double total = radius + object.DifferenceRadius();
  // f(theta) = sd(0, X (+) D_theta) - r is rho_max-Lipschitz in theta (the
  // Hausdorff distance between D_theta and D_theta' is at most
  // rho_max |theta - theta'|). Branch and bound on ternary splits, which
  // reuse the parent's centre, bounds its maximum over the interval.
  struct Leaf {
    double lo, hi, f;
    Vec2 grad;
  };
  ExactSlices slice(x, object);
  auto eval = [&](double lo, double hi) {
    Leaf leaf{lo, hi, 0.0, Vec2::Zero()};
    leaf.f = slice(0.5 * (lo + hi), &leaf.grad) - total;
    return leaf;
  };
  const double lipschitz = object.RhoMax();
  std::vector<Leaf> leaves{eval(interval.theta_min, interval.theta_max)};
  // The virtual points' worst slice is usually the exact test's too: sampling
  // it first raises the lower bound, often to within tolerance at once.
  Leaf probe = eval(virtual_points.theta_star, virtual_points.theta_star);
  int evaluations = 2;
  auto upper = [&](const Leaf& l) { return l.f + 0.5 * lipschitz * (l.hi - l.lo); };
  size_t worst = 0;    // the leaf with the largest sampled f
  size_t loosest = 0;  // the leaf with the largest upper bound
  double lower = std::max(leaves[0].f, probe.f);
  while (true) {
    loosest = 0;
    for (size_t i = 1; i < leaves.size(); ++i) {
      if (upper(leaves[i]) > upper(leaves[loosest])) loosest = i;
    }
    const double gap = upper(leaves[loosest]) - lower;
    if (gap <= options.margin_tolerance || evaluations + 2 > options.max_slices ||
        lower >= virtual_points.value - options.margin_tolerance) {
      break;
    }
    const Leaf parent = leaves[loosest];
    const double w = (parent.hi - parent.lo) / 3.0;
    leaves[loosest] = {parent.lo + w, parent.hi - w, parent.f, parent.grad};
    leaves.push_back(eval(parent.lo, parent.lo + w));
    leaves.push_back(eval(parent.hi - w, parent.hi));
    evaluations += 2;
    for (size_t i = leaves.size() - 2; i < leaves.size(); ++i) {
      if (leaves[i].f > leaves[worst].f) worst = i;
    }
    lower = std::max(lower, leaves[worst].f);
  }
  const double bound = upper(leaves[loosest]);
  if (virtual_points.value <= bound) return virtual_points;
  const Leaf& w = probe.f > leaves[worst].f ? probe : leaves[worst];
  return {bound, w.grad, -1, 0.5 * (w.lo + w.hi)};
}

RobotClosure TestRobot(const ObjectModel& object, const RoundedConvex& self,
                       const RoundedConvex& left, const RoundedConvex& right,
                       const RotationInterval& interval, const ClosureOptions& options) {
  return {RobotPairConstraint(object, self, left, interval, options),
          RobotPairConstraint(object, self, right, interval, options)};
}

std::vector<int> CounterClockwiseOrder(const std::vector<Robot>& robots, const Vec2& centre) {
  std::vector<int> order(robots.size());
  std::vector<double> angle(robots.size());
  for (size_t i = 0; i < robots.size(); ++i) {
    order[i] = static_cast<int>(i);
    const Vec2 r = robots[i].pose.t - centre;
    angle[i] = std::atan2(r.y(), r.x());
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return angle[a] < angle[b]; });
  return order;
}

bool RingEnclosesObject(const ObjectModel& object, const Pose2& object_pose,
                        const std::vector<Robot>& robots, const std::vector<int>& ccw_order) {
  const int n = static_cast<int>(ccw_order.size());
  if (n < 2) return false;
  // Relative to the object's position, which is then 0.
  std::vector<RoundedConvex> c_obj;
  c_obj.reserve(n);
  for (int i : ccw_order) {
    const Pose2 pose(robots[i].pose.t - object_pose.t, robots[i].pose.theta);
    c_obj.push_back(CObj(object, object_pose.theta, robots[i].footprint.At(pose)));
    if (c_obj.back().SignedDistance(Vec2::Zero()) < 0.0) return false;
  }
  // The closed curve through each C_OBJ_i and a witness of each overlap lies
  // in the interior of the union; winding around q means q is in a bounded
  // component of the complement (the annulus of Proposition 1).
  std::vector<Vec2> loop;
  loop.reserve(2 * n);
  for (int k = 0; k < n; ++k) {
    const auto w = InteriorWitness(c_obj[k], c_obj[(k + 1) % n]);
    if (!w) return false;
    loop.push_back(InteriorPoint(c_obj[k]));
    loop.push_back(*w);
  }
  return WindingNumber(loop, Vec2::Zero()) != 0;
}

TeamClosure TestTeam(const ObjectModel& object, const Pose2& object_pose,
                     const std::vector<Robot>& robots, const RotationInterval& interval,
                     const ClosureOptions& options) {
  CORRAL_CHECK(robots.size() >= 2, "the closure test needs at least two robots");
  CORRAL_CHECK(interval.Contains(object_pose.theta),
               "the rotation interval must contain the object's orientation");
  TeamClosure team;
  const std::vector<int> order = CounterClockwiseOrder(robots, object_pose.t);
  const int n = static_cast<int>(order.size());
  // Relative to the object's position: coordinates of the scene's size,
  // wherever the scene is in the world.
  std::vector<RoundedConvex> placed(robots.size());
  for (size_t i = 0; i < robots.size(); ++i) {
    placed[i] =
        robots[i].footprint.At(Pose2(robots[i].pose.t - object_pose.t, robots[i].pose.theta));
  }
  team.all_satisfied = true;
  for (int k = 0; k < n; ++k) {
    TeamRobotVerdict v;
    v.index = order[k];
    v.left = order[(k + n - 1) % n];
    v.right = order[(k + 1) % n];
    v.closure =
        TestRobot(object, placed[v.index], placed[v.left], placed[v.right], interval, options);
    team.all_satisfied = team.all_satisfied && v.closure.satisfied();
    team.robots.push_back(v);
  }
  team.encloses = RingEnclosesObject(object, object_pose, robots, order);
  team.caged = team.all_satisfied && team.encloses;
  return team;
}

}  // namespace corral
