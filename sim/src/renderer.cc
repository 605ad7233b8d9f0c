// Ray casting renderer: cached per-pixel rays, per-tile culling by bounding
// cones, analytic intersections with vertical prisms and cylinders, shading,
// then exposure, vignetting, blur and noise.
#include "corral/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/base/check.h"
#include "tag_family.h"

namespace corral {
namespace {

using sim_internal::TagFamily;

constexpr int kTile = 16;  // tile edge for culling [px]
// Printed tag tones [0, 255] before shading: matte paper and toner.
constexpr float kTagWhite = 235.0f;
constexpr float kTagBlack = 20.0f;

Eigen::Vector3f ToVec(const Rgb& c) { return Eigen::Vector3f(c.r, c.g, c.b); }

Eigen::Isometry3d Iso(const Pose2& pose) {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  iso.translation() << pose.t.x(), pose.t.y(), 0.0;
  return iso;
}

// splitmix64's finalizer: a well-mixed 64-bit hash.
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A value in [-1, 1) from integer cell coordinates and a seed (Wellons'
// lowbias32 hash).
float CellNoise(int32_t ix, int32_t iy, uint32_t seed) {
  uint32_t h =
      static_cast<uint32_t>(ix) * 0x9e3779b1u + static_cast<uint32_t>(iy) * 0x85ebca77u + seed;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return static_cast<float>(h >> 8) * (2.0f / 16777216.0f) - 1.0f;
}

// floor(x) for |x| < 2^31 without a libm call (the x86-64 baseline has no
// rounding instruction).
int32_t Floor(float x) {
  const int32_t i = static_cast<int32_t>(x);
  return i - (x < static_cast<float>(i));
}

// The floor and goal marker in single precision, for the per-sample lookup.
struct FloorLook {
  explicit FloorLook(const RenderWorld& world)
      : inv_cell(static_cast<float>(1 / world.floor.cell)),
        jitter(static_cast<float>(world.floor.jitter)),
        seed_cell(static_cast<uint32_t>(Mix(world.floor.seed))),
        seed_sub(static_cast<uint32_t>(Mix(~world.floor.seed))),
        light(ToVec(world.floor.light)),
        dark(ToVec(world.floor.dark)) {
    if (world.goal) {
      goal_centre = world.goal->centre.cast<float>();
      goal_radius2 = static_cast<float>(world.goal->radius * world.goal->radius);
      goal = ToVec(world.goal->colour);
    }
  }

  // The unshaded colour at (x, y) [m].
  Eigen::Vector3f At(float x, float y) const {
    if ((Eigen::Vector2f(x, y) - goal_centre).squaredNorm() <= goal_radius2) return goal;
    const float u = x * inv_cell, v = y * inv_cell;
    const int32_t ix = Floor(u), iy = Floor(v), sx = Floor(4 * u), sy = Floor(4 * v);
    const float j =
        1.0f + jitter * (CellNoise(ix, iy, seed_cell) + 0.5f * CellNoise(sx, sy, seed_sub));
    return ((ix + iy) & 1 ? dark : light) * j;
  }

  float inv_cell, jitter;
  uint32_t seed_cell, seed_sub;
  Eigen::Vector3f light, dark;
  Eigen::Vector2f goal_centre = Eigen::Vector2f::Zero();
  float goal_radius2 = -1;  // no goal
  Eigen::Vector3f goal = Eigen::Vector3f::Zero();
};

// A vertical solid standing on the floor, z in [0, height]: a prism of a
// convex polygon (world frame) or a cylinder.
template <typename T>
struct Solid {
  using V2 = Eigen::Matrix<T, 2, 1>;
  using V3 = Eigen::Matrix<T, 3, 1>;
  bool cylinder = false;
  std::vector<V2> normals;  // prism: outward unit edge normals
  std::vector<T> offsets;   // prism: normal . vertex of each edge
  V2 centre = V2::Zero();   // cylinder
  T radius = 0;             // cylinder
  T height = 0;
  V3 sphere_centre = V3::Zero();  // a bounding sphere, for a cheap early miss
  T sphere_radius2 = 0;           // its radius squared [m^2]

  // Whether o + t d, |d| = 1, passes within the bounding sphere before t_max.
  bool MayHit(const V3& o, const V3& d, T t_max) const {
    const V3 oc = sphere_centre - o;
    const T along = oc.dot(d), miss2 = oc.squaredNorm() - along * along;
    if (miss2 > sphere_radius2) return false;
    const T half_chord = std::sqrt(sphere_radius2 - miss2);
    return along + half_chord > 0 && along - half_chord < t_max;
  }

  // The entry distance t in (0, t_max) of o + t d and the part entered
  // (prism edge index, or -1 for the top; a cylinder's side is 0).
  bool Intersect(const V3& o, const V3& d, T t_max, T* t, int* part) const {
    if (cylinder) {
      const V2 oc = o.template head<2>() - centre, dxy = d.template head<2>();
      const T a = dxy.squaredNorm(), b = oc.dot(dxy), c = oc.squaredNorm() - radius * radius;
      if (c > 0 && a > 0) {  // outside the infinite cylinder: the side first
        const T disc = b * b - a * c;
        if (disc < 0 || b >= 0) return false;
        const T ts = (-b - std::sqrt(disc)) / a;
        const T z = o.z() + ts * d.z();
        if (z >= 0 && z <= height) {
          if (ts >= t_max) return false;
          *t = ts, *part = 0;
          return true;
        }
      } else if (c > 0) {
        return false;
      }
      if (!(o.z() > height && d.z() < 0)) return false;  // the top, seen from above
      const T tt = (height - o.z()) / d.z();
      if (tt >= t_max || (oc + tt * dxy).squaredNorm() > radius * radius) return false;
      *t = tt, *part = -1;
      return true;
    }
    // Cyrus-Beck: the ray's parameter interval inside every half-space.
    T t_in = 0, t_out = t_max;
    int entered = -2;
    auto clip = [&](T num, T den, int index) {  // the half-space den * t <= num
      if (den == 0) return num >= 0;
      const T s = num / den;
      if (den < 0) {
        if (s > t_in) t_in = s, entered = index;
      } else if (s < t_out) {
        t_out = s;
      }
      return t_in <= t_out;
    };
    if (!clip(height - o.z(), d.z(), -1) || !clip(o.z(), -d.z(), -3)) return false;
    for (size_t i = 0; i < normals.size(); ++i) {
      if (!clip(offsets[i] - normals[i].dot(o.template head<2>()),
                normals[i].dot(d.template head<2>()), static_cast<int>(i))) {
        return false;
      }
    }
    if (entered == -2 || entered == -3) return false;  // origin inside, or from below
    *t = t_in, *part = entered;
    return true;
  }

  V3 Normal(const V3& p, int part) const {
    if (part == -1) return V3::UnitZ();
    if (cylinder) {
      const V2 n = (p.template head<2>() - centre).normalized();
      return V3(n.x(), n.y(), 0);
    }
    return V3(normals[part].x(), normals[part].y(), 0);
  }
};

// What a solid is and looks like.
struct Look {
  RayHit::Kind kind = RayHit::Kind::kBox;
  int id = -1;
  Eigen::Vector3f colour = Eigen::Vector3f::Zero();  // RGB [0, 255]
  Eigen::Vector3f band = Eigen::Vector3f::Zero();
  double band_z0 = 1, band_z1 = 0;  // empty unless a robot
  int robot_index = -1;             // into RenderWorld::robots
};

// A tag on the object's face: where along the face, and its cells.
struct FaceTag {
  int id = -1;
  Eigen::Vector2d start;  // the face's first vertex (world) [m]
  Eigen::Vector2d along;  // unit edge direction (world)
  double length = 0;      // [m]
  std::vector<uint8_t> cells;
};

template <typename T>
Solid<T> PrismOf(const ConvexPolygon& polygon, double height) {
  Solid<T> s;
  s.height = static_cast<T>(height);
  for (int i = 0; i < polygon.size(); ++i) {
    const Vec2 e = polygon.Edge(i).normalized();
    const Vec2 n(e.y(), -e.x());
    s.normals.push_back(n.cast<T>());
    s.offsets.push_back(static_cast<T>(n.dot(polygon.vertex(i))));
  }
  return s;
}

template <typename T>
Solid<T> CylinderOf(const Vec2& centre, double radius, double height) {
  Solid<T> s;
  s.cylinder = true;
  s.centre = centre.cast<T>();
  s.radius = static_cast<T>(radius);
  s.height = static_cast<T>(height);
  return s;
}

ConvexPolygon Rectangle(const Vec2& half) {
  std::string error;
  return *ConvexPolygon::Create({Vec2(half.x(), -half.y()), Vec2(half.x(), half.y()),
                                 Vec2(-half.x(), half.y()), Vec2(-half.x(), -half.y())},
                                &error);
}

// The world's solids, in one scalar type, with their looks and bounding spheres.
template <typename T>
struct SolidScene {
  std::vector<Solid<T>> solids;
  std::vector<Look> looks;
  std::vector<Eigen::Vector4d> spheres;  // centre (world), radius [m]
  std::vector<FaceTag> tags;             // per object face; empty without an object
  int object = -1;                       // solid index of the object

  SolidScene(const RenderWorld& world, const RenderOptions& options, int hidden_robot,
             const TagFamily* family) {
    auto add = [&](Solid<T> s, Look look, const Vec2& centre, double reach) {
      const double h = static_cast<double>(s.height);
      spheres.emplace_back(centre.x(), centre.y(), h / 2, std::hypot(reach, h / 2));
      s.sphere_centre = spheres.back().head<3>().cast<T>();
      s.sphere_radius2 = static_cast<T>(spheres.back()[3] * spheres.back()[3] * (1 + 1e-4));
      solids.push_back(std::move(s));
      looks.push_back(look);
    };
    auto reach = [](const ConvexPolygon& p, const Vec2& c) {
      double r = 0;
      for (const Vec2& v : p.vertices()) r = std::max(r, (v - c).norm());
      return r;
    };
    if (world.object) {
      const RenderObject& o = *world.object;
      const ConvexPolygon p = o.polygon.Transformed(o.world_from_object);
      object = static_cast<int>(solids.size());
      add(PrismOf<T>(p, o.height), {RayHit::Kind::kObject, 0, ToVec(o.colour)}, p.Centroid(),
          reach(p, p.Centroid()));
      for (int i = 0; i < p.size(); ++i) {
        FaceTag tag;
        tag.start = p.vertex(i);
        tag.length = p.Edge(i).norm();
        tag.along = p.Edge(i) / tag.length;
        if (family && i < static_cast<int>(o.tag_ids.size()) && o.tag_ids[i] >= 0) {
          tag.id = o.tag_ids[i];
          tag.cells = family->Cells(tag.id);
        }
        tags.push_back(std::move(tag));
      }
    }
    for (size_t i = 0; i < world.robots.size(); ++i) {
      const RenderRobot& r = world.robots[i];
      if (r.id == hidden_robot) continue;
      Look look{RayHit::Kind::kRobot, r.id,        ToVec(r.body),      ToVec(r.collar),
                r.collar_z0,          r.collar_z1, static_cast<int>(i)};
      const Vec2& c = r.world_from_robot.t;
      if (r.footprint.kind() == Footprint::Kind::kPolygon) {
        const ConvexPolygon p = r.footprint.polygon()->Transformed(r.world_from_robot);
        add(PrismOf<T>(p, r.height), look, c, reach(p, c));
      } else {
        const double radius = r.footprint.kind() == Footprint::Kind::kCircle
                                  ? r.footprint.radius()
                                  : options.point_robot_radius;
        add(CylinderOf<T>(c, radius, r.height), look, c, radius);
      }
    }
    for (size_t i = 0; i < world.walls.size(); ++i) {
      // In pieces no longer than the wall is tall (or thick), so that their
      // bounding spheres, and the rays that test them, stay few.
      const RenderWall& w = world.walls[i];
      const Vec2 d = w.b - w.a;
      const int pieces =
          static_cast<int>(std::ceil(d.norm() / std::max(w.height, w.thickness) - 1e-9));
      for (int j = 0; j < pieces; ++j) {
        const Vec2 mid = w.a + d * ((j + 0.5) / pieces);
        const ConvexPolygon p = Rectangle(Vec2(d.norm() / pieces / 2, w.thickness / 2))
                                    .Transformed(Pose2(mid, std::atan2(d.y(), d.x())));
        add(PrismOf<T>(p, w.height), {RayHit::Kind::kWall, static_cast<int>(i), ToVec(w.colour)},
            mid, reach(p, mid));
      }
    }
    for (size_t i = 0; i < world.boxes.size(); ++i) {
      const RenderBox& b = world.boxes[i];
      const ConvexPolygon p = Rectangle(b.size / 2).Transformed(b.world_from_box);
      add(PrismOf<T>(p, b.height), {RayHit::Kind::kBox, static_cast<int>(i), ToVec(b.colour)},
          b.world_from_box.t, reach(p, b.world_from_box.t));
    }
  }

  // The nearest solid entered by o + t d among `candidates` (all when null).
  int Cast(const Eigen::Matrix<T, 3, 1>& o, const Eigen::Matrix<T, 3, 1>& d, const int* candidates,
           int count, T* t, int* part) const {
    int best = -1;
    T t_best = std::numeric_limits<T>::infinity();
    for (int k = 0; k < count; ++k) {
      const int i = candidates ? candidates[k] : k;
      T ti;
      int pi;
      if (solids[i].MayHit(o, d, t_best) && solids[i].Intersect(o, d, t_best, &ti, &pi)) {
        best = i, t_best = ti, *part = pi;
      }
    }
    *t = t_best;
    return best;
  }
};

// The tag's tone at a point of an object face, or nullopt off the tag's
// white square. u: distance along the face [m], z: height [m].
std::optional<float> TagTone(const FaceTag& tag, const RenderObject& object, int border, double u,
                             double z) {
  if (tag.id < 0) return std::nullopt;
  const double x = u - tag.length / 2, y = object.height / 2 - z;  // from the centre, y down
  const double white = object.tag_size / 2 + object.tag_margin;
  if (std::abs(x) > white || std::abs(y) > white) return std::nullopt;
  const double cell = object.tag_size / border;
  const double cx = x / cell + border / 2.0, cy = y / cell + border / 2.0;
  if (cx < 0 || cy < 0 || cx >= border || cy >= border) return kTagWhite;
  return tag.cells[static_cast<int>(cy) * border + static_cast<int>(cx)] ? kTagWhite : kTagBlack;
}

}  // namespace

RenderCamera MakeRenderCamera(const Camera& camera) {
  CORRAL_CHECK(camera.width > 0 && camera.height > 0, "the camera needs its image size");
  RenderCamera c;
  c.width = camera.width;
  c.height = camera.height;
  c.unproject = [camera](const Eigen::Vector2d& px, Eigen::Vector3d* bearing) {
    return camera.Unproject(px, bearing);
  };
  c.project = [camera](const Eigen::Vector3d& p, Eigen::Vector2d* px) {
    return camera.Project(p, px);
  };
  return c;
}

Camera DownLookingOmniCamera(int width, int height) {
  const double f = 0.48 * std::min(width, height);
  UnifiedCamera<double>::Params p;
  p << 1.0, f, f, (width - 1) / 2.0, (height - 1) / 2.0, 0, 0, 0, 0;
  return {UnifiedCamera<double>(p), width, height};
}

std::vector<TagCorner> ObjectTagCorners(const RenderObject& object) {
  static constexpr int kCornerX[4] = {-1, 1, 1, -1};  // apriltag.c: tcx, tcy
  static constexpr int kCornerY[4] = {1, 1, -1, -1};
  const ConvexPolygon p = object.polygon.Transformed(object.world_from_object);
  std::vector<TagCorner> corners;
  for (int f = 0; f < p.size() && f < static_cast<int>(object.tag_ids.size()); ++f) {
    if (object.tag_ids[f] < 0) continue;
    const Vec2 along = p.Edge(f).normalized();
    const Vec2 mid = p.vertex(f) + p.Edge(f) / 2;
    for (int c = 0; c < 4; ++c) {
      const Vec2 xy = mid + along * (kCornerX[c] * object.tag_size / 2);
      const double z = object.height / 2 - kCornerY[c] * object.tag_size / 2;
      corners.push_back({object.tag_ids[f], c, f, Eigen::Vector3d(xy.x(), xy.y(), z)});
    }
  }
  return corners;
}

bool RenderOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  if (supersampling < 1 || supersampling > 8) return fail("supersampling: must be in [1, 8]");
  if (!TagFamily::Known(tag_family)) {
    return fail("tag_family: '" + tag_family + "' is not tag36h11, tag25h9 or tag16h5");
  }
  if (!(point_robot_radius > 0)) return fail("point_robot_radius: must be > 0");
  if (!(light_direction.norm() > 0) || !light_direction.allFinite()) {
    return fail("light_direction: must be a finite non-zero vector");
  }
  if (!(ambient >= 0) || !(diffuse >= 0)) return fail("ambient, diffuse: must be >= 0");
  if (!(exposure > 0)) return fail("exposure: must be > 0");
  if (!(vignetting >= 0 && vignetting <= 1)) return fail("vignetting: must be in [0, 1]");
  if (!(blur_sigma >= 0) || !(noise_sigma >= 0)) {
    return fail("blur_sigma, noise_sigma: must be >= 0");
  }
  if (min_collar_samples < 1) return fail("min_collar_samples: must be >= 1");
  return true;
}

struct Renderer::Impl {
  RenderCamera camera;
  RenderOptions options;
  TagFamily family;
  int k = 1;
  std::vector<Eigen::Vector3f> rays;  // k^2 per pixel, row-major pixels; NaN x: invalid
  std::vector<uint8_t> valid;         // per pixel: its centre ray is valid
  std::vector<float> gain;            // per pixel: exposure times vignetting
  int tiles_x = 0, tiles_y = 0;
  std::vector<Eigen::Vector3d> tile_axis;  // camera frame, unit
  std::vector<double> tile_half_angle;     // [rad]; negative: no valid ray

  Impl(RenderCamera c, const RenderOptions& o)
      : camera(std::move(c)), options(o), family(o.tag_family), k(o.supersampling) {
    const int w = camera.width, h = camera.height, k2 = k * k;
    rays.resize(static_cast<size_t>(w) * h * k2);
    valid.resize(static_cast<size_t>(w) * h);
    gain.resize(valid.size());
    const double cx = (w - 1) / 2.0, cy = (h - 1) / 2.0, r_corner2 = cx * cx + cy * cy;
    const Eigen::Vector3f invalid(std::numeric_limits<float>::quiet_NaN(), 0, 0);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const size_t p = static_cast<size_t>(y) * w + x;
        Eigen::Vector3d b;
        valid[p] = camera.unproject(Eigen::Vector2d(x, y), &b);
        const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / std::max(r_corner2, 1.0);
        gain[p] = static_cast<float>(o.exposure * (1 - o.vignetting * r2));
        for (int j = 0; j < k; ++j) {
          for (int i = 0; i < k; ++i) {
            const Eigen::Vector2d px(x + (i + 0.5) / k - 0.5, y + (j + 0.5) / k - 0.5);
            rays[p * k2 + j * k + i] = camera.unproject(px, &b) ? b.cast<float>() : invalid;
          }
        }
      }
    }
    tiles_x = (w + kTile - 1) / kTile;
    tiles_y = (h + kTile - 1) / kTile;
    for (int ty = 0; ty < tiles_y; ++ty) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        ForTileRays(tx, ty, [&](const Eigen::Vector3f& r) { sum += r.cast<double>(); });
        double half = -1;
        const Eigen::Vector3d axis =
            sum.norm() > 1e-9 ? sum.normalized() : Eigen::Vector3d::UnitZ();
        ForTileRays(tx, ty, [&](const Eigen::Vector3f& r) {
          half = std::max(half, std::acos(std::clamp(axis.dot(r.cast<double>()), -1.0, 1.0)));
        });
        tile_axis.push_back(axis);
        tile_half_angle.push_back(sum.norm() > 1e-9 || half < 0 ? half : std::numbers::pi);
      }
    }
  }

  template <typename F>
  void ForTileRays(int tx, int ty, F f) const {
    const int w = camera.width, k2 = k * k;
    for (int y = ty * kTile; y < std::min((ty + 1) * kTile, camera.height); ++y) {
      for (int x = tx * kTile; x < std::min((tx + 1) * kTile, w); ++x) {
        for (int s = 0; s < k2; ++s) {
          const Eigen::Vector3f& r = rays[(static_cast<size_t>(y) * w + x) * k2 + s];
          if (!std::isnan(r.x())) f(r);
        }
      }
    }
  }

  float Shade(const Eigen::Vector3d& normal) const {
    const double l = std::max(0.0, normal.dot(options.light_direction.normalized()));
    return static_cast<float>(options.ambient + options.diffuse * l);
  }

  // The shaded colour of a hit on solid `i`.
  template <typename T>
  Eigen::Vector3f SolidColour(const RenderWorld& world, const SolidScene<T>& scene, int i, int part,
                              const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                              bool* collar) const {
    const Look& look = scene.looks[i];
    Eigen::Vector3f base = look.colour;
    *collar = part >= 0 && p.z() >= look.band_z0 && p.z() <= look.band_z1;
    if (*collar) {
      base = look.band;
    } else if (i == scene.object && part >= 0) {
      const FaceTag& tag = scene.tags[part];
      const double u = (p.head<2>() - tag.start).dot(tag.along);
      if (const auto tone = TagTone(tag, *world.object, family.border(), u, p.z())) {
        base = Eigen::Vector3f::Constant(*tone);
      }
    }
    return base * Shade(n);
  }
};

Renderer::Renderer(RenderCamera camera, const RenderOptions& options) {
  std::string error;
  CORRAL_CHECK(options.IsValid(&error), error.c_str());
  CORRAL_CHECK(camera.width > 0 && camera.height > 0 && camera.unproject && camera.project,
               "the camera needs a size and both maps");
  impl_ = std::make_unique<Impl>(std::move(camera), options);
}

Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

const RenderCamera& Renderer::camera() const { return impl_->camera; }
const RenderOptions& Renderer::options() const { return impl_->options; }

bool Renderer::WorldValid(const RenderWorld& world, std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  const RenderFloor& f = world.floor;
  if (!(f.cell > 0) || !(f.half_extent > 0) || !(f.jitter >= 0 && f.jitter < 1)) {
    return fail("floor: cell and half_extent must be > 0, jitter in [0, 1)");
  }
  if (world.object) {
    const RenderObject& o = *world.object;
    if (!(o.height > 0)) return fail("object: height must be > 0");
    if (!(o.tag_size > 0) || !(o.tag_margin >= 0)) {
      return fail("object: tag_size must be > 0, tag_margin >= 0");
    }
    const double white = o.tag_size + 2 * o.tag_margin;
    for (size_t i = 0; i < o.tag_ids.size(); ++i) {
      const std::string face = "object: face " + std::to_string(i) + ": ";
      if (o.tag_ids[i] < 0) continue;
      if (o.tag_ids[i] >= impl_->family.codes()) {
        return fail(face + "tag id " + std::to_string(o.tag_ids[i]) + " is not in " +
                    impl_->options.tag_family);
      }
      if (static_cast<int>(i) >= o.polygon.size())
        return fail(face + "the polygon has no such face");
      if (white > o.height || white > o.polygon.Edge(static_cast<int>(i)).norm()) {
        return fail(face + "the tag and its margin do not fit on the face");
      }
    }
  }
  for (const RenderRobot& r : world.robots) {
    const std::string robot = "robot " + std::to_string(r.id) + ": ";
    if (!(r.height > 0)) return fail(robot + "height must be > 0");
    if (!(r.collar_z0 >= 0 && r.collar_z0 < r.collar_z1 && r.collar_z1 <= r.height)) {
      return fail(robot + "the collar band needs 0 <= collar_z0 < collar_z1 <= height");
    }
  }
  for (size_t i = 0; i < world.walls.size(); ++i) {
    const RenderWall& w = world.walls[i];
    if (!((w.b - w.a).norm() > 0) || !(w.height > 0) || !(w.thickness > 0)) {
      return fail("wall " + std::to_string(i) + ": needs a length, height and thickness > 0");
    }
  }
  for (size_t i = 0; i < world.boxes.size(); ++i) {
    const RenderBox& b = world.boxes[i];
    if (!(b.size.x() > 0 && b.size.y() > 0 && b.height > 0)) {
      return fail("box " + std::to_string(i) + ": sizes must be > 0");
    }
  }
  return true;
}

std::optional<RayHit> Renderer::CastRay(const RenderWorld& world, const Eigen::Vector3d& origin,
                                        const Eigen::Vector3d& direction, int hidden_robot) const {
  const SolidScene<double> scene(world, impl_->options, hidden_robot, nullptr);
  double t;
  int part = 0;
  const int i =
      scene.Cast(origin, direction, nullptr, static_cast<int>(scene.solids.size()), &t, &part);
  RayHit hit;
  if (i >= 0) {
    const Look& look = scene.looks[i];
    hit.kind = look.kind;
    hit.id = i == scene.object ? part : look.id;
    hit.t = t;
    hit.point_in_world = origin + t * direction;
    hit.normal = scene.solids[i].Normal(hit.point_in_world, part);
    hit.collar = part >= 0 && hit.point_in_world.z() >= look.band_z0 &&
                 hit.point_in_world.z() <= look.band_z1;
    return hit;
  }
  if (!(direction.z() < 0 && origin.z() > 0)) return std::nullopt;
  hit.t = -origin.z() / direction.z();
  hit.point_in_world = origin + hit.t * direction;
  if (hit.point_in_world.head<2>().cwiseAbs().maxCoeff() > world.floor.half_extent) {
    return std::nullopt;
  }
  hit.normal = Eigen::Vector3d::UnitZ();
  if (world.goal &&
      (hit.point_in_world.head<2>() - world.goal->centre).norm() <= world.goal->radius) {
    hit.kind = RayHit::Kind::kGoal;
  }
  return hit;
}

RenderedFrame Renderer::RenderRobotView(const RenderWorld& world, int robot_id,
                                        uint64_t noise_seed) const {
  const auto it = std::find_if(world.robots.begin(), world.robots.end(),
                               [&](const RenderRobot& r) { return r.id == robot_id; });
  CORRAL_CHECK(it != world.robots.end(), "no robot with that id");
  return Render(world, Iso(it->world_from_robot) * it->robot_from_camera, robot_id, noise_seed);
}

RenderedFrame Renderer::Render(const RenderWorld& world, const Eigen::Isometry3d& world_from_camera,
                               int hidden_robot, uint64_t noise_seed) const {
  std::string error;
  CORRAL_CHECK(WorldValid(world, &error), error.c_str());
  const Impl& m = *impl_;
  const int w = m.camera.width, h = m.camera.height, k2 = m.k * m.k;
  const SolidScene<float> scene(world, m.options, hidden_robot, &m.family);
  const Eigen::Matrix3d rot = world_from_camera.linear();
  const Eigen::Vector3d origin = world_from_camera.translation();
  const Eigen::Matrix3f rot_f = rot.cast<float>();
  const Eigen::Vector3f origin_f = origin.cast<float>();
  const Eigen::Vector3f background = ToVec(world.floor.background);
  const float floor_shade = m.Shade(Eigen::Vector3d::UnitZ());
  const float extent = static_cast<float>(world.floor.half_extent);
  const FloorLook floor(world);

  // Bounding spheres in the camera frame: direction and angular radius.
  const int n = static_cast<int>(scene.solids.size());
  std::vector<Eigen::Vector3d> sphere_dir(n);
  std::vector<double> sphere_angle(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d c = rot.transpose() * (scene.spheres[i].head<3>() - origin);
    const double d = c.norm(), r = scene.spheres[i][3];
    sphere_dir[i] = d > 0 ? Eigen::Vector3d(c / d) : Eigen::Vector3d::UnitZ();
    sphere_angle[i] = d > r ? std::asin(r / d) : std::numbers::pi;
  }

  std::vector<int> band_samples(world.robots.size(), 0);
  RenderedFrame frame;
  frame.image = cv::Mat(h, w, CV_8UC3, cv::Scalar::all(0));
  std::vector<int> candidates;
  for (int ty = 0; ty < m.tiles_y; ++ty) {
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      const int tile = ty * m.tiles_x + tx;
      if (m.tile_half_angle[tile] < 0) continue;
      candidates.clear();
      for (int i = 0; i < n; ++i) {
        const double angle = std::acos(std::clamp(m.tile_axis[tile].dot(sphere_dir[i]), -1.0, 1.0));
        if (angle <= m.tile_half_angle[tile] + sphere_angle[i] + 1e-6) candidates.push_back(i);
      }
      for (int y = ty * kTile; y < std::min((ty + 1) * kTile, h); ++y) {
        cv::Vec3b* row = frame.image.ptr<cv::Vec3b>(y);
        for (int x = tx * kTile; x < std::min((tx + 1) * kTile, w); ++x) {
          const size_t p = static_cast<size_t>(y) * w + x;
          if (!m.valid[p]) continue;
          Eigen::Vector3f sum = Eigen::Vector3f::Zero();
          for (int s = 0; s < k2; ++s) {
            const Eigen::Vector3f& ray = m.rays[p * k2 + s];
            if (std::isnan(ray.x())) continue;
            const Eigen::Vector3f d = rot_f * ray;
            float t;
            int part = 0;
            const int i = scene.Cast(origin_f, d, candidates.data(),
                                     static_cast<int>(candidates.size()), &t, &part);
            if (i >= 0) {
              const Eigen::Vector3f hit = origin_f + t * d;
              bool collar;
              sum +=
                  m.SolidColour(world, scene, i, part, hit.cast<double>(),
                                scene.solids[i].Normal(hit, part).template cast<double>(), &collar);
              if (collar) ++band_samples[scene.looks[i].robot_index];
            } else if (d.z() < 0 && origin_f.z() > 0) {
              const float tf = -origin_f.z() / d.z();
              const float fx = origin_f.x() + tf * d.x(), fy = origin_f.y() + tf * d.y();
              sum += std::abs(fx) <= extent && std::abs(fy) <= extent
                         ? Eigen::Vector3f(floor.At(fx, fy) * floor_shade)
                         : background;
            } else {
              sum += background;
            }
          }
          sum *= m.gain[p] / k2;
          row[x] =
              cv::Vec3b(cv::saturate_cast<uint8_t>(sum.z()), cv::saturate_cast<uint8_t>(sum.y()),
                        cv::saturate_cast<uint8_t>(sum.x()));
        }
      }
    }
  }

  // The optics blur the quantized image, the sensor adds noise; the invalid
  // region stays black.
  const RenderOptions& o = m.options;
  if (o.blur_sigma > 0) {
    cv::GaussianBlur(frame.image, frame.image, cv::Size(), o.blur_sigma, o.blur_sigma,
                     cv::BORDER_REPLICATE);
  }
  if (o.blur_sigma > 0 || o.noise_sigma > 0) {
    // Zero-mean, approximately Gaussian noise of deviation noise_sigma: the
    // sum of four uniform variates (Irwin-Hall), 16 bits each of one hash.
    const float scale = static_cast<float>(o.noise_sigma * std::sqrt(3.0) / 65536.0);
    const uint64_t base = Mix(noise_seed);
    for (int y = 0; y < h; ++y) {
      uint8_t* row = frame.image.ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        const size_t p = static_cast<size_t>(y) * w + x;
        for (int c = 0; c < 3; ++c) {
          if (!m.valid[p]) {
            row[3 * x + c] = 0;
          } else if (o.noise_sigma > 0) {
            const uint64_t r = Mix(base + 3 * p + c);  // splitmix64 from a seeded start
            const float u = static_cast<float>((r & 0xffff) + ((r >> 16) & 0xffff) +
                                               ((r >> 32) & 0xffff) + (r >> 48)) -
                            2 * 65535.0f;
            row[3 * x + c] = cv::saturate_cast<uint8_t>(row[3 * x + c] + u * scale);
          }
        }
      }
    }
  }

  // Annotations, on the exact (double) geometry.
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  auto in_image = [&](const Eigen::Vector2d& px) {
    return px.x() >= -0.5 && px.y() >= -0.5 && px.x() < w - 0.5 && px.y() < h - 0.5;
  };
  if (world.object) {
    const SolidScene<double> exact(world, m.options, hidden_robot, nullptr);
    for (const TagCorner& c : ObjectTagCorners(*world.object)) {
      const Eigen::Vector3d n = exact.solids[exact.object].Normal(c.point_in_world, c.face);
      const Eigen::Vector3d to_camera = origin - c.point_in_world;
      if (!(n.dot(to_camera) > 0)) continue;
      Eigen::Vector2d px;
      Eigen::Vector3d bearing;
      if (!m.camera.project(camera_from_world * c.point_in_world, &px) || !in_image(px) ||
          !m.camera.unproject(px, &bearing)) {
        continue;
      }
      const double dist = to_camera.norm();
      double t;
      int part;
      const Eigen::Vector3d dir = -to_camera / dist;
      exact.Cast(origin, dir, nullptr, static_cast<int>(exact.solids.size()), &t, &part);
      if (t < dist - 1e-6) continue;  // something (the face itself meets it at dist) is nearer
      frame.tag_corners.push_back({c, px});
    }
  }
  for (size_t i = 0; i < world.robots.size(); ++i) {
    const RenderRobot& r = world.robots[i];
    if (r.id == hidden_robot || band_samples[i] < m.options.min_collar_samples) continue;
    const Eigen::Vector3d centre(r.world_from_robot.t.x(), r.world_from_robot.t.y(),
                                 (r.collar_z0 + r.collar_z1) / 2);
    Eigen::Vector2d px;
    if (!m.camera.project(camera_from_world * centre, &px) || !in_image(px)) continue;
    frame.collars.push_back({r.id, centre, px, band_samples[i]});
  }
  return frame;
}

}  // namespace corral
