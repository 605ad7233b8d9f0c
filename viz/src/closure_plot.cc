// Draws the closure test of a scene with cairo (paper Figures 2-7 and 12).
#include "corral/viz/closure_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "figure.h"

namespace corral {
namespace {

using viz::kClosure;
using viz::kCObj;
using viz::kGrid;
using viz::kInk;
using viz::kMuted;
using viz::Rgb;

constexpr double kPi = 3.14159265358979323846;

constexpr Rgb kRegion{0.49, 0.25, 0.75};  // I_i / J_i
constexpr Rgb kSatisfied{0.13, 0.59, 0.29};
constexpr Rgb kViolated{0.84, 0.15, 0.16};
// Outlines of the C_OBJ_i, one hue per robot (none green, red or purple).
constexpr Rgb kCObjPalette[] = {{0.12, 0.40, 0.71}, {0.55, 0.34, 0.29}, {0.09, 0.62, 0.69},
                                {0.80, 0.38, 0.66}, {0.55, 0.55, 0.10}, {0.40, 0.40, 0.45}};
const Rgb& CObjColour(size_t i) {
  return kCObjPalette[i % (sizeof(kCObjPalette) / sizeof(kCObjPalette[0]))];
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  std::string s = buf;
  if (s.rfind("-", 0) == 0) s = "\u2212" + s.substr(1);  // a real minus sign
  return s;
}

std::string Signed(double v, int digits) { return (v >= 0.0 ? "+" : "") + Fixed(v, digits); }

// The boundary of a rounded convex set, arcs sampled every ~3 degrees.
std::vector<Vec2> Outline(const RoundedConvex& s) {
  constexpr int kStepsPerTurn = 120;
  std::vector<Vec2> out;
  if (!s.core) {
    for (int k = 0; k < kStepsPerTurn; ++k) {
      const double a = 2.0 * kPi * k / kStepsPerTurn;
      out.push_back(s.centre + s.radius * Vec2(std::cos(a), std::sin(a)));
    }
    return out;
  }
  const ConvexPolygon& p = *s.core;
  if (s.radius <= 0.0) return p.vertices();
  const auto normal_angle = [&](int i) {
    const Vec2 e = p.Edge(i);
    return std::atan2(-e.x(), e.y());
  };
  for (int i = 0; i < p.size(); ++i) {
    const double a0 = normal_angle(i - 1);
    double a1 = normal_angle(i);
    while (a1 < a0) a1 += 2.0 * kPi;
    const int steps =
        std::max(1, static_cast<int>(std::ceil((a1 - a0) / (2.0 * kPi) * kStepsPerTurn)));
    for (int k = 0; k <= steps; ++k) {
      const double a = a0 + (a1 - a0) * k / steps;
      out.push_back(p.vertex(i) + s.radius * Vec2(std::cos(a), std::sin(a)));
    }
  }
  return out;
}

// World [m] to device units, y up.
struct View {
  double scale = 1.0;  // device units per metre
  Vec2 world_min = Vec2::Zero();
  Vec2 world_max = Vec2::Zero();
  double left = 0.0, top = 0.0, width = 0.0, height = 0.0;  // the plot area

  Vec2 Px(const Vec2& w) const {
    return {left + (w.x() - world_min.x()) * scale, top + (world_max.y() - w.y()) * scale};
  }
};

// The set of positions of `neighbour`'s reference point, at its orientation,
// where its pair constraint with `self` holds (I_i; J_i over an interval),
// as a polygon: the boundary is found by bisection along `rays` rays from
// self's origin, refined where it turns. The set is star-shaped about that
// origin for point robots (D_theta is convex and contains 0). Empty when the
// origin itself is outside, where rays would find nothing.
std::vector<Vec2> PairRegion(const ObjectModel& object, const RoundedConvex& self,
                             const Robot& neighbour, const RotationInterval& interval,
                             const ClosureOptions& options, int rays) {
  const Vec2 origin = self.centre;
  const auto holds = [&](const Vec2& at) {
    const RoundedConvex moved = neighbour.footprint.At(Pose2(at, neighbour.pose.theta));
    return RobotPairConstraint(object, self, moved, interval, options).value < 0.0;
  };
  if (!holds(origin)) return {};
  double self_reach = self.radius;
  if (self.core) {
    for (const Vec2& v : self.core->vertices()) {
      self_reach = std::max(self_reach, (v - origin).norm() + self.radius);
    }
  }
  const double far = 1.01 * (self_reach + neighbour.footprint.Reach() + object.RhoMax() +
                             object.DifferenceRadius()) +
                     1e-6;
  // The boundary point along direction a: bisection on [0, far].
  const auto boundary = [&](double a) {
    const Vec2 u(std::cos(a), std::sin(a));
    double lo = 0.0, hi = far;
    if (holds(origin + hi * u)) return Vec2(origin + hi * u);
    for (int it = 0; it < 24; ++it) {
      const double mid = 0.5 * (lo + hi);
      (holds(origin + mid * u) ? lo : hi) = mid;
    }
    return Vec2(origin + lo * u);
  };
  // Rays are added between neighbours whose chord misses the boundary, so
  // corners stay sharp.
  const double tolerance = 2e-4 * far;
  std::vector<Vec2> out;
  const std::function<void(double, const Vec2&, double, const Vec2&, int)> refine =
      [&](double a0, const Vec2& p0, double a1, const Vec2& p1, int depth) {
        const double am = 0.5 * (a0 + a1);
        const Vec2 pm = boundary(am);
        const Vec2 chord = p1 - p0;
        const double off =
            chord.norm() > 0.0 ? std::abs(Cross(chord, pm - p0)) / chord.norm() : (pm - p0).norm();
        if (depth > 0 && off > tolerance) {
          refine(a0, p0, am, pm, depth - 1);
          out.push_back(pm);
          refine(am, pm, a1, p1, depth - 1);
        }
      };
  std::vector<Vec2> coarse;
  for (int k = 0; k <= rays; ++k) coarse.push_back(boundary(2.0 * kPi * k / rays));
  for (int k = 0; k < rays; ++k) {
    out.push_back(coarse[k]);
    refine(2.0 * kPi * k / rays, coarse[k], 2.0 * kPi * (k + 1) / rays, coarse[k + 1], 8);
  }
  return out;
}

class Painter {
 public:
  Painter(cairo_t* cr, double unit) : cr_(cr), unit_(unit) {}

  void Colour(const Rgb& c, double alpha = 1.0) const {
    cairo_set_source_rgba(cr_, c.r, c.g, c.b, alpha);
  }
  void Line(double width_units, std::vector<double> dash = {}) const {
    cairo_set_line_width(cr_, width_units * unit_);
    for (double& d : dash) d *= unit_;
    cairo_set_dash(cr_, dash.data(), static_cast<int>(dash.size()), 0.0);
  }
  void Polygon(const View& view, const std::vector<Vec2>& pts) const {
    cairo_new_sub_path(cr_);
    for (const Vec2& w : pts) {
      const Vec2 p = view.Px(w);
      cairo_line_to(cr_, p.x(), p.y());
    }
    cairo_close_path(cr_);
  }
  void Fill(const Rgb& c, double alpha) const {
    Colour(c, alpha);
    cairo_fill_preserve(cr_);
  }
  void Stroke(const Rgb& c, double alpha, double width, std::vector<double> dash = {}) const {
    Colour(c, alpha);
    Line(width, std::move(dash));
    cairo_stroke(cr_);
  }

  // Text with `_{...}` subscripts, anchored by (ax, ay) in [0, 1] of its box.
  double Text(double x, double y, const std::string& markup, double size, const Rgb& c,
              bool bold = false, double ax = 0.0, double ay = 0.0, double alpha = 1.0,
              bool halo = false) const {
    struct Run {
      std::string text;
      bool sub;
    };
    std::vector<Run> runs;
    for (size_t i = 0; i < markup.size();) {
      const size_t end = markup.compare(i, 2, "_{") == 0 ? markup.find('}', i) : std::string::npos;
      if (end != std::string::npos) {
        runs.push_back({markup.substr(i + 2, end - i - 2), true});
        i = end + 1;
      } else if (markup.compare(i, 2, "_{") == 0) {  // unclosed: the rest is plain text
        runs.push_back({markup.substr(i), false});
        break;
      } else {
        const size_t next = std::min(markup.find("_{", i), markup.size());
        runs.push_back({markup.substr(i, next - i), false});
        i = next;
      }
    }
    const auto font = [&](bool sub) {
      cairo_select_font_face(cr_, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                             bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
      cairo_set_font_size(cr_, (sub ? 0.72 : 1.0) * size * unit_);
    };
    double width = 0.0;
    for (const Run& r : runs) {
      font(r.sub);
      cairo_text_extents_t ext;
      cairo_text_extents(cr_, r.text.c_str(), &ext);
      width += ext.x_advance;
    }
    const double height = 0.72 * size * unit_;
    double pen = x - ax * width;
    const double base = y + (1.0 - ay) * height;
    for (int pass = halo ? 0 : 1; pass < 2; ++pass) {
      pen = x - ax * width;
      for (const Run& r : runs) {
        font(r.sub);
        cairo_move_to(cr_, pen, base + (r.sub ? 0.28 * size * unit_ : 0.0));
        if (pass == 0) {
          cairo_text_path(cr_, r.text.c_str());
        } else {
          Colour(c, alpha);
          cairo_show_text(cr_, r.text.c_str());
        }
        cairo_text_extents_t ext;
        cairo_text_extents(cr_, r.text.c_str(), &ext);
        pen += ext.x_advance;
      }
      if (pass == 0) {
        cairo_set_source_rgba(cr_, 1, 1, 1, 0.85);
        Line(3.0);
        cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
        cairo_stroke(cr_);
      }
    }
    return width;
  }

  void Dot(const Vec2& p, double radius_units, const Rgb& fill, const Rgb& edge) const {
    cairo_new_sub_path(cr_);
    cairo_arc(cr_, p.x(), p.y(), radius_units * unit_, 0, 2 * kPi);
    Colour(fill);
    cairo_fill_preserve(cr_);
    Stroke(edge, 1.0, 1.0);
  }

  cairo_t* cr() const { return cr_; }
  double unit() const { return unit_; }

 private:
  cairo_t* cr_;
  double unit_;
};

// 1, 2 or 5 times a power of ten, near span / target.
double NiceStep(double span, int target) {
  const double raw = span / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

std::string Metres(double v, double step) {
  if (std::abs(v) < 1e-6 * step) v = 0.0;  // no "-0.0" from accumulated steps
  const int digits = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return Fixed(v, digits);
}

struct Figure {
  const Scene& scene;
  const SceneClosure& verdict;
  const OracleRegions& regions;
  const PlotOptions& options;
  ObjectModel object;
  std::vector<RoundedConvex> bodies;  // robots in the world, input order
  std::vector<RoundedConvex> cobjs;   // C_OBJ_i at the object's orientation
  int focus = -1;                     // index into verdict.team.robots
  std::vector<std::vector<Vec2>> focus_regions;
  std::vector<int> focus_region_neighbours;  // robot indices per region
};

std::string RobotName(const Scene& scene, int index) {
  return "R" + std::to_string(scene.robots[index].id);
}

void Prepare(Figure* f) {
  const Scene& scene = f->scene;
  const double theta = scene.object_pose.theta;
  for (const Robot& r : scene.robots) {
    f->bodies.push_back(r.footprint.At(r.pose));
    f->cobjs.push_back(CObj(f->object, theta, f->bodies.back()));
  }
  const auto& team = f->verdict.team.robots;
  if (team.empty()) return;
  if (f->options.focus_robot >= 0) {
    for (size_t k = 0; k < team.size(); ++k) {
      if (scene.robots[team[k].index].id == f->options.focus_robot) f->focus = static_cast<int>(k);
    }
  }
  if (f->focus < 0) {
    f->focus = 0;
    for (size_t k = 1; k < team.size(); ++k) {
      if (team[k].closure.margin() > team[f->focus].closure.margin()) {
        f->focus = static_cast<int>(k);
      }
    }
  }
  const TeamRobotVerdict& v = team[f->focus];
  for (int neighbour : {v.left, v.right}) {
    auto region = PairRegion(f->object, f->bodies[v.index], scene.robots[neighbour],
                             f->verdict.interval, f->options.closure, f->options.region_rays);
    if (region.empty()) continue;
    bool duplicate = false;
    for (const auto& other : f->focus_regions) {
      if (other.size() != region.size()) continue;
      double gap = 0.0;
      for (size_t i = 0; i < region.size(); ++i) gap = std::max(gap, (region[i] - other[i]).norm());
      duplicate = duplicate || gap < 1e-6;
    }
    if (duplicate) {
      f->focus_region_neighbours.back() = -1;  // one region serves both neighbours
      continue;
    }
    f->focus_regions.push_back(std::move(region));
    f->focus_region_neighbours.push_back(neighbour);
  }
}

View Frame(const Figure& f, double left, double top, double width, double max_height) {
  Vec2 lo = Vec2::Constant(1e300), hi = Vec2::Constant(-1e300);
  const auto add = [&](const std::vector<Vec2>& pts) {
    for (const Vec2& p : pts) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  };
  for (const auto& c : f.cobjs) add(Outline(c));
  for (const auto& b : f.bodies) add(Outline(b));
  add(Outline(f.object.At(f.scene.object_pose)));
  const Vec2 span = (hi - lo).cwiseMax(Vec2::Constant(1e-3));
  lo -= 0.06 * span;
  hi += 0.06 * span;
  View view;
  view.scale = std::min(width / (hi.x() - lo.x()), max_height / (hi.y() - lo.y()));
  const Vec2 centre = 0.5 * (lo + hi);
  view.width = width;
  view.height = std::min(max_height, (hi.y() - lo.y()) * view.scale);
  view.world_min = centre - 0.5 * Vec2(view.width, view.height) / view.scale;
  view.world_max = centre + 0.5 * Vec2(view.width, view.height) / view.scale;
  view.left = left;
  view.top = top;
  return view;
}

double GridStep(const View& v) {
  return NiceStep(std::max(v.world_max.x() - v.world_min.x(), v.world_max.y() - v.world_min.y()),
                  10);
}

// Tick labels in metres, outside the plot area.
void DrawTicks(const Painter& p, const View& v) {
  const double step = GridStep(v);
  for (double x = std::ceil(v.world_min.x() / step) * step; x <= v.world_max.x(); x += step) {
    const Vec2 a = v.Px({x, v.world_min.y()});
    p.Text(a.x(), a.y() + 5 * p.unit(), Metres(x, step), 10, kMuted, false, 0.5, 0.0);
  }
  for (double y = std::ceil(v.world_min.y() / step) * step; y <= v.world_max.y(); y += step) {
    const Vec2 a = v.Px({v.world_min.x(), y});
    p.Text(a.x() - 5 * p.unit(), a.y(), Metres(y, step), 10, kMuted, false, 1.0, 0.5);
  }
}

void DrawGrid(const Painter& p, const View& v) {
  cairo_t* cr = p.cr();
  const double step = GridStep(v);
  p.Line(1.0);
  for (double x = std::ceil(v.world_min.x() / step) * step; x <= v.world_max.x(); x += step) {
    const Vec2 a = v.Px({x, v.world_min.y()}), b = v.Px({x, v.world_max.y()});
    cairo_move_to(cr, a.x(), a.y());
    cairo_line_to(cr, b.x(), b.y());
    p.Colour(std::abs(x) < 0.5 * step ? Rgb{0.75, 0.76, 0.79} : kGrid);
    cairo_stroke(cr);
  }
  for (double y = std::ceil(v.world_min.y() / step) * step; y <= v.world_max.y(); y += step) {
    const Vec2 a = v.Px({v.world_min.x(), y}), b = v.Px({v.world_max.x(), y});
    cairo_move_to(cr, a.x(), a.y());
    cairo_line_to(cr, b.x(), b.y());
    p.Colour(std::abs(y) < 0.5 * step ? Rgb{0.75, 0.76, 0.79} : kGrid);
    cairo_stroke(cr);
  }
  // Scale bar, bottom right of the plot area.
  const double bar = step * v.scale;
  const double x1 = v.left + v.width - 14 * p.unit(), y = v.top + v.height - 14 * p.unit();
  cairo_rectangle(cr, x1 - bar - 8 * p.unit(), y - 22 * p.unit(), bar + 16 * p.unit(),
                  30 * p.unit());
  p.Colour({1, 1, 1}, 0.85);
  cairo_fill(cr);
  cairo_move_to(cr, x1 - bar, y);
  cairo_line_to(cr, x1, y);
  p.Line(3.0);
  p.Colour(kInk);
  cairo_stroke(cr);
  p.Text(x1 - 0.5 * bar, y - 6 * p.unit(), Metres(step, step) + " m", 11, kInk, false, 0.5, 1.0);
}

// The ring through the robots in counter-clockwise order; each segment green
// when that pair's constraint holds (their C_OBJ overlap over the interval),
// red with its margin when it does not.
void DrawRing(const Painter& p, const View& v, const Figure& f) {
  cairo_t* cr = p.cr();
  const auto& team = f.verdict.team.robots;
  for (const TeamRobotVerdict& r : team) {
    const Vec2 a = v.Px(f.scene.robots[r.index].pose.t);
    const Vec2 b = v.Px(f.scene.robots[r.right].pose.t);
    const bool ok = r.closure.right.satisfied();
    if ((b - a).norm() < 1.0) continue;  // coincident robots: no segment to draw
    cairo_move_to(cr, a.x(), a.y());
    cairo_line_to(cr, b.x(), b.y());
    p.Stroke(ok ? kSatisfied : kViolated, ok ? 0.55 : 0.95, ok ? 1.5 : 2.5,
             ok ? std::vector<double>{} : std::vector<double>{7, 4});
    // An arrowhead at the middle shows the counter-clockwise order.
    const Vec2 mid = 0.5 * (a + b), dir = (b - a).normalized();
    const Vec2 side(-dir.y(), dir.x());
    const double s = 6 * p.unit();
    cairo_move_to(cr, mid.x() + dir.x() * s, mid.y() + dir.y() * s);
    cairo_line_to(cr, mid.x() - dir.x() * s + side.x() * s * 0.6,
                  mid.y() - dir.y() * s + side.y() * s * 0.6);
    cairo_line_to(cr, mid.x() - dir.x() * s - side.x() * s * 0.6,
                  mid.y() - dir.y() * s - side.y() * s * 0.6);
    cairo_close_path(cr);
    p.Colour(ok ? kSatisfied : kViolated, ok ? 0.7 : 1.0);
    cairo_fill(cr);
    if (!ok) {
      p.Text(mid.x() + side.x() * 14 * p.unit(), mid.y() + side.y() * 14 * p.unit(),
             "gap " + Signed(r.closure.right.value, 3) + " m", 11, kViolated, true, 0.5, 0.5, 1.0,
             true);
    }
  }
}

void DrawRobots(const Painter& p, const View& v, const Figure& f) {
  cairo_t* cr = p.cr();
  const Vec2 centre = f.scene.object_pose.t;
  for (const TeamRobotVerdict& r : f.verdict.team.robots) {
    const Robot& robot = f.scene.robots[r.index];
    const RoundedConvex& body = f.bodies[r.index];
    const Rgb colour = r.closure.satisfied() ? kSatisfied : kViolated;
    const Vec2 at = v.Px(robot.pose.t);
    if (robot.footprint.kind() == Footprint::Kind::kPoint) {
      p.Dot(at, 5.0, colour, kInk);
    } else {
      cairo_new_path(cr);
      p.Polygon(v, Outline(body));
      p.Fill(colour, 0.85);
      p.Stroke(kInk, 1.0, 1.2);
    }
    if (robot.footprint.kind() == Footprint::Kind::kPolygon) {  // its heading
      const Vec2 head = v.Px(robot.pose * Vec2(0.7 * robot.footprint.Reach(), 0.0));
      cairo_move_to(cr, at.x(), at.y());
      cairo_line_to(cr, head.x(), head.y());
      p.Stroke({1, 1, 1}, 0.9, 1.5);
    }
    Vec2 out = robot.pose.t - centre;
    out = out.norm() > 1e-9 ? out.normalized() : Vec2(1, 0);
    const Vec2 label = v.Px(robot.pose.t + out * robot.footprint.Reach()) +
                       Vec2(out.x(), -out.y()) * 16 * p.unit();
    const double ax = 0.5 - 0.5 * out.x(), ay = 0.5 + 0.5 * out.y();
    p.Text(label.x(), label.y() - 7 * p.unit(), RobotName(f.scene, r.index), 13, colour, true, ax,
           ay, 1.0, true);
    p.Text(label.x(), label.y() + 8 * p.unit(), Signed(r.closure.margin(), 3) + " m", 10, colour,
           false, ax, ay, 1.0, true);
  }
}

// Names each C_OBJ_i just inside its outer-most point, away from the object.
void DrawCObjLabels(const Painter& p, const View& v, const Figure& f) {
  for (size_t i = 0; i < f.cobjs.size(); ++i) {
    Vec2 u = f.scene.robots[i].pose.t - f.scene.object_pose.t;
    u = u.norm() > 1e-9 ? u.normalized() : Vec2(1, 0);
    const auto outline = Outline(f.cobjs[i]);
    Vec2 far = outline[0];
    for (const Vec2& q : outline) {
      if (u.dot(q) > u.dot(far)) far = q;
    }
    const Vec2 at = v.Px(far - u * (22 * p.unit() / v.scale));
    p.Text(at.x(), at.y(), "C_{OBJ," + std::to_string(f.scene.robots[i].id) + "}", 12,
           CObjColour(i), true, 0.5, 0.5, 1.0, true);
  }
}

void DrawObject(const Painter& p, const View& v, const Figure& f) {
  cairo_t* cr = p.cr();
  const Pose2& pose = f.scene.object_pose;
  const RotationInterval& in = f.verdict.interval;
  if (in.Width() > 0.0) {
    for (double theta : {in.theta_min, in.theta_max}) {
      cairo_new_path(cr);
      p.Polygon(v, Outline(f.object.At(Pose2(pose.t, theta))));
      p.Stroke(kMuted, 0.7, 1.0, {2, 3});
    }
  }
  cairo_new_path(cr);
  p.Polygon(v, Outline(f.object.At(pose)));
  p.Stroke(kInk, 1.0, 1.8, {8, 4});
  const Vec2 o = v.Px(pose.t);
  p.Dot(o, 4.5, {1, 1, 1}, kInk);
  const Vec2 x_axis = v.Px(pose * Vec2(0.25 * f.object.shape().Reach(), 0.0));
  cairo_move_to(cr, o.x(), o.y());
  cairo_line_to(cr, x_axis.x(), x_axis.y());
  p.Stroke(kInk, 0.8, 1.0);
  if (f.scene.goal) {
    const Vec2 to_goal = *f.scene.goal - pose.t;
    const Vec2 g = v.Px(*f.scene.goal);
    const bool inside =
        g.x() > v.left && g.x() < v.left + v.width && g.y() > v.top && g.y() < v.top + v.height;
    const std::string label =
        "goal (" + Fixed(f.scene.goal->x(), 2) + ", " + Fixed(f.scene.goal->y(), 2) + ") m";
    if (inside) {
      p.Dot(g, 5.0, kInk, kInk);
      p.Text(g.x() + 8 * p.unit(), g.y(), label, 11, kInk, false, 0.0, 0.5, 1.0, true);
    } else if (to_goal.norm() > 1e-9) {
      const double length = 0.3 * std::min(v.width, v.height);
      const Vec2 dir = Vec2(to_goal.x(), -to_goal.y()).normalized();
      const Vec2 tip = o + dir * length;
      cairo_move_to(cr, o.x(), o.y());
      cairo_line_to(cr, tip.x(), tip.y());
      p.Stroke(kInk, 0.6, 1.2, {4, 3});
      const Vec2 side(-dir.y(), dir.x());
      const double s = 7 * p.unit();
      cairo_move_to(cr, tip.x(), tip.y());
      cairo_line_to(cr, tip.x() - dir.x() * s * 1.6 + side.x() * s * 0.7,
                    tip.y() - dir.y() * s * 1.6 + side.y() * s * 0.7);
      cairo_line_to(cr, tip.x() - dir.x() * s * 1.6 - side.x() * s * 0.7,
                    tip.y() - dir.y() * s * 1.6 - side.y() * s * 0.7);
      cairo_close_path(cr);
      p.Colour(kInk, 0.6);
      cairo_fill(cr);
      p.Text(tip.x() + side.x() * 12 * p.unit(), tip.y() + side.y() * 12 * p.unit(), "to " + label,
             11, kInk, false, 0.5, 0.5, 0.8, true);
    }
  }
}

std::string Verdicts(const Figure& f) {
  const SceneClosure& c = f.verdict;
  std::string s = "oracle: " + std::string(c.exact ? "caged" : "not caged") +
                  " at \u03b8 = " + Fixed(f.scene.object_pose.theta, 2) + " rad";
  if (c.slice.object_in_collision) s += " (object overlaps a robot)";
  if (f.scene.rotation) {
    s += ", " + std::string(c.exact_interval ? "caged" : "not caged") + " over \u03b8 \u2208 [" +
         Fixed(c.interval.theta_min, 2) + ", " + Fixed(c.interval.theta_max, 2) + "]";
  }
  return s + "   \u00b7   method: " + ToString(f.options.closure.method);
}

// Why the decentralized test decided as it did, in one line.
std::string Reason(const Figure& f) {
  const TeamClosure& team = f.verdict.team;
  const std::string over = f.scene.rotation ? " for every \u03b8 of the interval" : "";
  constexpr int kMaxGapsNamed = 4;  // keeps the line inside the figure
  int satisfied = 0, gap_count = 0;
  std::string gaps;
  for (const TeamRobotVerdict& r : team.robots) {
    satisfied += r.closure.satisfied() ? 1 : 0;
    if (!r.closure.right.satisfied() && ++gap_count <= kMaxGapsNamed) {
      gaps += (gaps.empty() ? "" : ", ") + RobotName(f.scene, r.index) + "\u2013" +
              RobotName(f.scene, r.right) + " (" + Signed(r.closure.right.value, 3) + " m)";
    }
  }
  if (gap_count > kMaxGapsNamed) {
    gaps += " and " + std::to_string(gap_count - kMaxGapsNamed) + " more";
  }
  const std::string count =
      std::to_string(satisfied) + "/" + std::to_string(team.robots.size()) + " robots satisfied";
  if (team.caged) {
    return count + ": each C_{OBJ} overlaps both neighbours'" + over +
           " and the ring encloses the object";
  }
  std::string s = count;
  if (!gaps.empty()) s += "; C_{OBJ} apart for " + gaps;
  if (team.all_satisfied && !team.encloses) s += "; the ring does not enclose the object";
  return s;
}

void DrawLegend(const Painter& p, double left, double top, double width, const Figure& f) {
  cairo_t* cr = p.cr();
  const double u = p.unit();
  double x = left, y = top;
  const auto advance = [&](double w) {
    x += w + 22 * u;
    if (x > left + width - 160 * u) {
      x = left;
      y += 22 * u;
    }
  };
  const auto swatch = [&](const Rgb& fill, double alpha, const Rgb& edge,
                          std::vector<double> dash) {
    cairo_rectangle(cr, x, y, 22 * u, 13 * u);
    p.Fill(fill, alpha);
    p.Stroke(edge, 1.0, 1.2, std::move(dash));
    x += 28 * u;
  };
  swatch(kCObj, 0.18, kCObj, {4, 3});
  advance(p.Text(x, y + 6.5 * u, "C_{OBJ,i} of each robot", 12, kInk, false, 0, 0.5));
  if (!f.regions.closure_region.empty()) {
    swatch(kClosure, 0.75, kInk, {});
    advance(p.Text(x, y + 6.5 * u, "C_{cls}: where the object's origin is trapped", 12, kInk, false,
                   0, 0.5));
  }
  if (!f.focus_regions.empty()) {
    const auto& v = f.verdict.team.robots[f.focus];
    const std::string set = f.verdict.interval.Width() > 0.0 ? "J" : "I";
    const std::string who =
        v.left == v.right ? RobotName(f.scene, v.left)
                          : RobotName(f.scene, v.left) + " and " + RobotName(f.scene, v.right);
    swatch(kRegion, 0.12, kRegion, {6, 3});
    advance(p.Text(
        x, y + 6.5 * u,
        set + "_{" + std::to_string(f.scene.robots[v.index].id) + "}: where " + who + " must be",
        12, kInk, false, 0, 0.5));
  }
  swatch({1, 1, 1}, 0.0, kInk, {8, 4});
  advance(p.Text(x, y + 6.5 * u, "object, \u25cb origin", 12, kInk, false, 0, 0.5));
  p.Dot({x + 6 * u, y + 6.5 * u}, 5.0, kSatisfied, kInk);
  x += 16 * u;
  p.Dot({x + 6 * u, y + 6.5 * u}, 5.0, kViolated, kInk);
  x += 18 * u;
  advance(
      p.Text(x, y + 6.5 * u, "robot satisfied / violated, margin [m]", 12, kInk, false, 0, 0.5));
}

void Draw(cairo_t* cr, const Figure& f, const View& view, double width, double unit) {
  const Painter p(cr, unit);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  const bool caged = f.verdict.team.caged;
  const double pad = 20 * unit;
  double w = p.Text(pad, 14 * unit, f.scene.name + "  ", 20, kInk, true);
  w += p.Text(pad + w, 14 * unit, caged ? "CAGED" : "NOT CAGED", 20, caged ? kSatisfied : kViolated,
              true);
  p.Text(pad + w, 14 * unit, "  (decentralized test)", 14, kMuted, false, 0.0, -0.2);
  p.Text(pad, 44 * unit, Reason(f), 12, kInk);
  p.Text(pad, 64 * unit, Verdicts(f), 12, kMuted);

  cairo_save(cr);
  cairo_rectangle(cr, view.left, view.top, view.width, view.height);
  cairo_clip(cr);
  DrawGrid(p, view);

  // Fills first, outlines over them, so every boundary stays visible.
  for (const auto& c : f.cobjs) {
    cairo_new_path(cr);
    p.Polygon(view, Outline(c));
    p.Fill(kCObj, 0.12);
  }
  cairo_new_path(cr);
  if (!f.regions.closure_region.empty()) {
    p.Polygon(view, f.regions.closure_region);
    p.Fill(kClosure, 0.8);
  }
  for (const auto& region : f.focus_regions) {
    cairo_new_path(cr);
    p.Polygon(view, region);
    p.Fill(kRegion, 0.05);
  }
  cairo_new_path(cr);
  for (const auto& outer : f.regions.outers) p.Polygon(view, outer);
  p.Stroke(kCObj, 0.6, 1.2);
  for (size_t i = 0; i < f.cobjs.size(); ++i) {
    cairo_new_path(cr);
    p.Polygon(view, Outline(f.cobjs[i]));
    p.Stroke(CObjColour(i), 0.95, 1.6, {6, 3});
  }
  if (!f.regions.closure_region.empty()) {
    cairo_new_path(cr);
    p.Polygon(view, f.regions.closure_region);
    p.Stroke(kInk, 0.9, 1.4);
  }
  for (const auto& region : f.focus_regions) {
    cairo_new_path(cr);
    p.Polygon(view, region);
    p.Stroke(kRegion, 0.95, 2.0, {8, 4});
  }
  DrawRing(p, view, f);
  DrawObject(p, view, f);
  DrawRobots(p, view, f);
  DrawCObjLabels(p, view, f);
  if (!f.focus_regions.empty()) {
    const auto& v = f.verdict.team.robots[f.focus];
    const std::string set = f.verdict.interval.Width() > 0.0 ? "J" : "I";
    const Vec2 at = view.Px(f.scene.robots[v.index].pose.t);
    // Label each region where it passes closest to its neighbour: there the
    // neighbour's margin is measured.
    for (size_t k = 0; k < f.focus_regions.size(); ++k) {
      const int n = f.focus_region_neighbours[k];
      const Vec2 neighbour = f.scene.robots[n < 0 ? v.left : n].pose.t;
      Vec2 best = f.focus_regions[k][0];
      for (const Vec2& q : f.focus_regions[k]) {
        if ((q - neighbour).norm() < (best - neighbour).norm()) best = q;
      }
      const Vec2 t = view.Px(best);
      const double margin = 40 * unit;
      const double x = std::clamp(t.x(), view.left + margin, view.left + view.width - margin);
      const double y = std::clamp(t.y(), view.top + margin, view.top + view.height - margin);
      const std::string who = n < 0 ? "" : " for " + RobotName(f.scene, n);
      p.Text(x, y, set + "_{" + std::to_string(f.scene.robots[v.index].id) + "}" + who, 13, kRegion,
             true, 0.5, 0.5, 1.0, true);
    }
    cairo_new_sub_path(cr);
    cairo_arc(cr, at.x(), at.y(), 10 * unit, 0, 2 * kPi);
    p.Stroke(kRegion, 1.0, 2.0);
  }
  cairo_restore(cr);
  cairo_rectangle(cr, view.left, view.top, view.width, view.height);
  p.Stroke(kMuted, 1.0, 1.0);
  DrawTicks(p, view);
  DrawLegend(p, pad, view.top + view.height + 28 * unit, width - 2 * pad, f);
}

}  // namespace

bool PlotOptions::IsValid(std::string* error) const {
  std::string why;
  if (width_px < 200 || width_px > 10000) why = "width_px must be in [200, 10000]";
  if (region_rays < 8) why = "region_rays must be at least 8";
  if (why.empty() && !closure.IsValid(&why)) why = "closure options: " + why;
  if (error) *error = why;
  return why.empty();
}

bool PlotClosure(const Scene& scene, const SceneClosure& verdict, const OracleRegions& regions,
                 const PlotOptions& options, const std::filesystem::path& path,
                 std::string* error) {
  const auto fail = [&](const std::string& why) {
    if (error) *error = path.string() + ": " + why;
    return false;
  };
  std::string why;
  if (!options.IsValid(&why)) return fail(why);
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext != ".png" && ext != ".svg") return fail("the plot must end in .png or .svg");

  Figure f{scene, verdict, regions, options, ObjectModel(scene.object), {}, {}, -1, {}, {}};
  Prepare(&f);
  const double unit = options.width_px / 960.0;
  const double width = options.width_px;
  const double header = 84 * unit, legend = 80 * unit, pad = 20 * unit;
  const View view = Frame(f, pad + 28 * unit, header, width - 2 * pad - 28 * unit, 0.95 * width);
  const double height = header + view.height + legend;

  return viz::WriteFigure(
      path, width, height, [&](cairo_t* cr) { Draw(cr, f, view, width, unit); }, error);
}

}  // namespace corral
