// Draws simulated runs with cairo: trajectories with C_OBJ snapshots (paper
// Figures 11 and 12) and video frames piped to ffmpeg.
#include "corral/viz/trajectory_plot.h"

#include <cairo-svg.h>
#include <cairo.h>
#include <unistd.h>
#include <csignal>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <vector>

#include "corral/control/oracle.h"
#include "corral/viz/video.h"
#include "figure.h"

namespace corral {
namespace {

using viz::Commit;
using viz::Context;
using viz::kClosure;
using viz::kCObj;
using viz::kGrid;
using viz::kInk;
using viz::kMuted;
using viz::Rgb;
using viz::SetColour;
using viz::Surface;
using viz::TempBeside;

constexpr double kPi = 3.14159265358979323846;

constexpr Rgb kObject{0.45, 0.45, 0.50};
constexpr Rgb kGoal{0.49, 0.25, 0.75};
// Mode colours, indexed by Mode: Enclose red, MaintainClosure blue, GoToGoal green.
constexpr Rgb kModeColour[] = {{0.84, 0.24, 0.16}, {0.16, 0.44, 0.80}, {0.13, 0.59, 0.29}};

const Rgb& ModeColour(Mode m) { return kModeColour[static_cast<int>(m)]; }

// The boundary of a rounded convex set, arcs sampled every 3 degrees.
std::vector<Vec2> Outline(const RoundedConvex& s) {
  std::vector<Vec2> out;
  if (!s.core) {
    for (int k = 0; k < 120; ++k) {
      const double a = 2 * kPi * k / 120;
      out.push_back(s.centre + s.radius * Vec2(std::cos(a), std::sin(a)));
    }
    return out;
  }
  if (s.radius <= 0.0) return s.core->vertices();
  const ConvexPolygon& p = *s.core;
  for (int i = 0; i < p.size(); ++i) {
    const Vec2 e0 = p.Edge(i - 1), e1 = p.Edge(i);
    const double a0 = std::atan2(-e0.x(), e0.y());
    double a1 = std::atan2(-e1.x(), e1.y());
    while (a1 < a0) a1 += 2 * kPi;
    const int steps = std::max(1, static_cast<int>((a1 - a0) / (2 * kPi) * 120));
    for (int k = 0; k <= steps; ++k) {
      const double a = a0 + (a1 - a0) * k / steps;
      out.push_back(p.vertex(i) + s.radius * Vec2(std::cos(a), std::sin(a)));
    }
  }
  return out;
}

// World [m] to device units, y up, over a fixed box.
struct View {
  Vec2 lo, hi;
  double scale = 1.0;
  double left = 0.0, top = 0.0;
  Vec2 Px(const Vec2& w) const {
    return {left + (w.x() - lo.x()) * scale, top + (hi.y() - w.y()) * scale};
  }
  double width() const { return (hi.x() - lo.x()) * scale; }
  double height() const { return (hi.y() - lo.y()) * scale; }
};

void Path(cairo_t* cr, const View& v, const std::vector<Vec2>& pts, bool close) {
  cairo_new_path(cr);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec2 p = v.Px(pts[i]);
    if (i == 0) {
      cairo_move_to(cr, p.x(), p.y());
    } else {
      cairo_line_to(cr, p.x(), p.y());
    }
  }
  if (close) cairo_close_path(cr);
}

void Text(cairo_t* cr, double x, double y, const std::string& s, double size, const Rgb& c,
          bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  SetColour(cr, c);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, s.c_str());
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// A box around every pose of the run, the footprints and the goal.
View Fit(const Scenario& s, const SimResult& run, double left, double top, double width,
         double max_height) {
  double reach = s.scene.object.Reach();
  for (const Robot& r : s.scene.robots) reach = std::max(reach, r.footprint.Reach());
  Vec2 lo = *s.scene.goal, hi = *s.scene.goal;
  for (const Frame& f : run.frames) {
    lo = lo.cwiseMin(f.object.t);
    hi = hi.cwiseMax(f.object.t);
    for (const Pose2& p : f.robots) {
      lo = lo.cwiseMin(p.t);
      hi = hi.cwiseMax(p.t);
    }
  }
  const double pad = 2.0 * reach + 0.1;
  lo -= Vec2(pad, pad);
  hi += Vec2(pad, pad);
  View v{lo, hi, 1.0, left, top};
  v.scale = std::min(width / (hi.x() - lo.x()), max_height / (hi.y() - lo.y()));
  return v;
}

void DrawGrid(cairo_t* cr, const View& v, double unit) {
  const double span = std::max(v.hi.x() - v.lo.x(), v.hi.y() - v.lo.y());
  const double step = span > 8 ? 1.0 : span > 3 ? 0.5 : 0.25;
  cairo_set_line_width(cr, 1.0 * unit);
  for (double x = std::ceil(v.lo.x() / step) * step; x <= v.hi.x(); x += step) {
    SetColour(cr, kGrid);
    Path(cr, v, {{x, v.lo.y()}, {x, v.hi.y()}}, false);
    cairo_stroke(cr);
    Text(cr, v.Px({x, v.lo.y()}).x() + 3 * unit, v.Px({x, v.lo.y()}).y() - 4 * unit, Fixed(x, 2),
         10 * unit, kMuted);
  }
  for (double y = std::ceil(v.lo.y() / step) * step; y <= v.hi.y(); y += step) {
    SetColour(cr, kGrid);
    Path(cr, v, {{v.lo.x(), y}, {v.hi.x(), y}}, false);
    cairo_stroke(cr);
    Text(cr, v.Px({v.lo.x(), y}).x() + 3 * unit, v.Px({v.lo.x(), y}).y() - 3 * unit, Fixed(y, 2),
         10 * unit, kMuted);
  }
}

void DrawGoal(cairo_t* cr, const View& v, const Scenario& s, double unit) {
  const Vec2 g = v.Px(*s.scene.goal);
  SetColour(cr, kGoal, 0.12);
  cairo_new_path(cr);
  cairo_arc(cr, g.x(), g.y(), s.goal_tolerance * v.scale, 0, 2 * kPi);
  cairo_fill_preserve(cr);
  SetColour(cr, kGoal);
  cairo_set_line_width(cr, 1.5 * unit);
  cairo_stroke(cr);
  const double a = 7 * unit;
  cairo_move_to(cr, g.x() - a, g.y() - a);
  cairo_line_to(cr, g.x() + a, g.y() + a);
  cairo_move_to(cr, g.x() - a, g.y() + a);
  cairo_line_to(cr, g.x() + a, g.y() - a);
  cairo_stroke(cr);
  Text(cr, g.x() + 9 * unit, g.y() - 9 * unit, "goal", 12 * unit, kGoal, true);
}

std::vector<Robot> RobotsAt(const Scenario& s, const Frame& f) {
  std::vector<Robot> robots = s.scene.robots;
  for (size_t i = 0; i < robots.size(); ++i) robots[i].pose = f.robots[i];
  return robots;
}

// One instant: the union of C_OBJ_i (its boundary dashed) and C_cls in gold,
// the object and the robots filled with their mode's colour.
void DrawSnapshot(cairo_t* cr, const View& v, const Scenario& s, const ObjectModel& object,
                  const Frame& f, double unit, const std::string& label) {
  const std::vector<Robot> robots = RobotsAt(s, f);
  OracleRegions regions = OracleRegionsAt(object, f.object, robots);
  if (regions.closure_region.empty() && f.caged) {
    // Pushed: the object touches a robot, so C_cls is drawn as the oracle
    // judged it, with the touching robots shrunk (OracleCagedInContact).
    regions.closure_region =
        OracleRegionsAt(object, f.object,
                        ReleaseContacts(object, f.object, robots, SimOptions{}.contact_tolerance))
            .closure_region;
  }
  if (!regions.closure_region.empty()) {
    SetColour(cr, kClosure, 0.55);
    Path(cr, v, regions.closure_region, true);
    cairo_fill(cr);
  }
  const double dash[] = {5 * unit, 3 * unit};
  cairo_set_dash(cr, dash, 2, 0);
  cairo_set_line_width(cr, 1.1 * unit);
  for (size_t k = 0; k < regions.outers.size(); ++k) {
    SetColour(cr, kCObj, 0.85);
    Path(cr, v, regions.outers[k], true);
    cairo_stroke(cr);
    for (const auto& hole : regions.holes[k]) {
      Path(cr, v, hole, true);
      cairo_stroke(cr);
    }
  }
  cairo_set_dash(cr, nullptr, 0, 0);
  SetColour(cr, kObject, 0.85);
  Path(cr, v, Outline(object.At(f.object)), true);
  cairo_fill_preserve(cr);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1.2 * unit);
  cairo_stroke(cr);
  const Vec2 o = v.Px(f.object.t);
  SetColour(cr, {1, 1, 1});
  cairo_new_path(cr);
  cairo_arc(cr, o.x(), o.y(), 3.5 * unit, 0, 2 * kPi);
  cairo_fill_preserve(cr);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1.2 * unit);
  cairo_stroke(cr);
  for (size_t i = 0; i < robots.size(); ++i) {
    const RoundedConvex shape = robots[i].footprint.At(robots[i].pose);
    const Rgb& c = ModeColour(f.modes[i]);
    if (robots[i].footprint.kind() == Footprint::Kind::kPoint) {
      const Vec2 p = v.Px(robots[i].pose.t);
      SetColour(cr, c);
      cairo_new_path(cr);
      cairo_arc(cr, p.x(), p.y(), 4 * unit, 0, 2 * kPi);
      cairo_fill(cr);
    } else {
      SetColour(cr, c, 0.85);
      Path(cr, v, Outline(shape), true);
      cairo_fill_preserve(cr);
      SetColour(cr, kInk);
      cairo_set_line_width(cr, 1.0 * unit);
      cairo_stroke(cr);
    }
    const Vec2 p = v.Px(robots[i].pose.t);
    Text(cr, p.x() + 5 * unit, p.y() - 5 * unit, std::to_string(robots[i].id), 10 * unit, kInk,
         true);
  }
  if (!label.empty()) {
    Text(cr, o.x() - 24 * unit, o.y() + s.scene.object.Reach() * v.scale + 18 * unit, label,
         12 * unit, kInk, true);
  }
}

// Paths up to frame `last`: the object's dark, each robot's coloured by the
// mode it was in along each piece.
void DrawPaths(cairo_t* cr, const View& v, const SimResult& run, size_t last, double unit) {
  if (run.frames.empty()) return;
  const size_t n = run.frames[0].robots.size();
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(cr, 2.0 * unit);
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 1; k <= last && k < run.frames.size(); ++k) {
      SetColour(cr, ModeColour(run.frames[k].modes[i]), 0.8);
      Path(cr, v, {run.frames[k - 1].robots[i].t, run.frames[k].robots[i].t}, false);
      cairo_stroke(cr);
    }
  }
  std::vector<Vec2> object;
  for (size_t k = 0; k <= last && k < run.frames.size(); ++k)
    object.push_back(run.frames[k].object.t);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 2.5 * unit);
  Path(cr, v, object, false);
  cairo_stroke(cr);
}

void DrawLegend(cairo_t* cr, double x, double y, double unit) {
  struct Item {
    Rgb colour;
    const char* text;
    bool dashed;
  };
  const Item items[] = {
      {kModeColour[0], "Enclose", false},  {kModeColour[1], "MaintainClosure", false},
      {kModeColour[2], "GoToGoal", false}, {kInk, "object path", false},
      {kCObj, "C_OBJ,i (union)", true},    {kClosure, "C_cls", false}};
  for (const Item& it : items) {
    const double dash[] = {5 * unit, 3 * unit};
    cairo_set_dash(cr, dash, it.dashed ? 2 : 0, 0);
    SetColour(cr, it.colour);
    cairo_set_line_width(cr, (it.colour.r == kClosure.r ? 8 : 3) * unit);
    cairo_move_to(cr, x, y - 4 * unit);
    cairo_line_to(cr, x + 26 * unit, y - 4 * unit);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    Text(cr, x + 32 * unit, y, it.text, 12 * unit, kInk);
    cairo_text_extents_t ext;
    cairo_text_extents(cr, it.text, &ext);
    x += 32 * unit + ext.x_advance + 22 * unit;
  }
}

std::string Summary(const SimResult& run) {
  std::ostringstream s;
  s << "seed " << run.seed << ": ";
  if (run.success) {
    s << "goal reached at " << Fixed(run.time_to_goal, 1) << " s";
  } else {
    s << "goal not reached in " << Fixed(run.time, 1) << " s";
  }
  s << ", closure lost " << run.closure_lost_steps << " of " << run.steps << " steps"
    << (run.escaped ? ", ESCAPED" : "");
  return s.str();
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

bool PlotTrajectories(const Scenario& scenario, const SimResult& run,
                      const TrajectoryPlotOptions& options, const std::filesystem::path& path,
                      std::string* error) {
  const auto fail = [&](const std::string& why) {
    *error = path.string() + ": " + why;
    return false;
  };
  const std::string ext = Lower(path.extension().string());
  if (ext != ".png" && ext != ".svg") return fail("the plot must end in .png or .svg");
  if (run.frames.empty()) return fail("the run recorded no frames (SimOptions::record)");
  if (options.width_px < 200 || options.snapshots < 1) return fail("bad plot options");
  const double unit = options.width_px / 1200.0;
  const double width = options.width_px, header = 70 * unit, legend = 44 * unit;
  const double pad = 16 * unit;
  const View view = Fit(scenario, run, pad, header, width - 2 * pad, 1.2 * width);
  const double height = std::ceil(header + view.height() + legend);
  const ObjectModel object(scenario.scene.object);
  return viz::WriteFigure(
      path, width, height,
      [&](cairo_t* cr) {
        SetColour(cr, {1, 1, 1});
        cairo_paint(cr);
        DrawGrid(cr, view, unit);
        DrawGoal(cr, view, scenario, unit);
        const size_t last = run.frames.size() - 1;
        DrawPaths(cr, view, run, last, unit);
        const int shots = std::min<int>(options.snapshots, static_cast<int>(run.frames.size()));
        for (int k = 0; k < shots; ++k) {
          const size_t index = shots == 1 ? last : last * k / (shots - 1);
          const Frame& f = run.frames[index];
          char label[48];
          std::snprintf(label, sizeof(label), "t%d = %.1f s", k + 1, f.t);
          DrawSnapshot(cr, view, scenario, object, f, unit, label);
        }
        Text(cr, pad, 30 * unit, scenario.scene.name, 20 * unit, kInk, true);
        Text(cr, pad, 54 * unit,
             Summary(run) + "; robots coloured by mode, C_OBJ,i at each snapshot", 13 * unit,
             kMuted);
        DrawLegend(cr, pad, header + view.height() + 30 * unit, unit);
      },
      error);
}

bool WriteVideo(const Scenario& scenario, const SimResult& run, const VideoOptions& options,
                const std::filesystem::path& path, std::string* error) {
  const auto fail = [&](const std::string& why) {
    *error = path.string() + ": " + why;
    return false;
  };
  if (Lower(path.extension().string()) != ".mp4") return fail("the video must end in .mp4");
  if (run.frames.size() < 2) return fail("the run recorded no frames (SimOptions::record)");
  if (options.width_px < 64 || options.fps < 1 || !(options.speed > 0.0)) {
    return fail("bad video options");
  }
  const int width = options.width_px & ~1;
  const double unit = width / 960.0, header = 40 * unit, legend = 34 * unit;
  const View view = Fit(scenario, run, 10 * unit, header, width - 20 * unit, 1.0 * width);
  const int height = static_cast<int>(std::ceil(header + view.height() + legend)) & ~1;
  // Frames are one per control step; keep every k-th for the playback rate.
  const double frame_dt = run.frames[1].t - run.frames[0].t;
  const int every =
      std::max(1, static_cast<int>(std::lround(options.speed / (frame_dt * options.fps))));
  std::optional<VideoWriter> video =
      VideoWriter::Open(path, width, height, options.fps, VideoWriter::PixelFormat::kRgb24, error);
  if (!video) return false;
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  Context ctx(cairo_create(surface.get()));
  cairo_t* cr = ctx.get();
  const ObjectModel object(scenario.scene.object);
  std::vector<unsigned char> rgb(static_cast<size_t>(width) * height * 3);
  bool written = true;
  for (size_t k = 0; k < run.frames.size() && written; k += every) {
    const Frame& f = run.frames[k];
    SetColour(cr, {1, 1, 1});
    cairo_paint(cr);
    DrawGrid(cr, view, unit);
    DrawGoal(cr, view, scenario, unit);
    DrawPaths(cr, view, run, k, unit);
    DrawSnapshot(cr, view, scenario, object, f, unit, "");
    Text(cr, 10 * unit, 27 * unit,
         scenario.scene.name + "   t = " + Fixed(f.t, 1) + " s   " +
             (f.caged ? "caged (oracle)" : "NOT caged (oracle)"),
         17 * unit, f.caged ? kInk : kModeColour[0], true);
    DrawLegend(cr, 10 * unit, header + view.height() + 24 * unit, unit);
    cairo_surface_flush(surface.get());
    const unsigned char* data = cairo_image_surface_get_data(surface.get());
    const int stride = cairo_image_surface_get_stride(surface.get());
    for (int y = 0; y < height; ++y) {
      const uint32_t* row = reinterpret_cast<const uint32_t*>(data + y * stride);
      for (int x = 0; x < width; ++x) {
        unsigned char* px = &rgb[(static_cast<size_t>(y) * width + x) * 3];
        px[0] = (row[x] >> 16) & 0xff;
        px[1] = (row[x] >> 8) & 0xff;
        px[2] = row[x] & 0xff;
      }
    }
    written = video->Write(rgb.data());
  }
  return video->Finish(error);  // fails when a frame did not reach ffmpeg
}

}  // namespace corral
