// The exact caging oracle, for evaluation only (docs/design.md, Closure geometry): global, slow,
// and never used by a robot. It answers whether the object is caged by the
// union of all C_OBJ_i, in one orientation slice or over an interval.
#pragma once

#include <string>
#include <vector>

#include "corral/control/closure.h"

namespace corral {

struct OracleOptions {
  // Circles (and rounded polygons) are replaced by polygons that contain them,
  // with this many vertices per full turn.
  int circle_segments = 64;
  // Slices per radian of the rotation interval; the object's own orientation
  // is always a slice (a zero-width interval is that slice alone). At least
  // 1 / pi.
  double slices_per_radian = 90.0;
  // Free regions smaller than this [m^2] (numerical slivers) are ignored.
  double min_region_area = 1e-10;

  bool IsValid(std::string* error) const;
};

// One slice: C_cls (eq. 2's complement) at theta holds the object's position
// (x, y) in a bounded component.
struct OracleSlice {
  bool caged = false;
  bool object_in_collision = false;  // (x, y) lies inside the union of C_OBJ_i
};

OracleSlice OracleCagedAt(const ObjectModel& object, const Pose2& object_pose,
                          const std::vector<Robot>& robots, const OracleOptions& options = {});

// A pushed object touches robots, and physics engines keep touching shapes
// overlapping (Box2D by up to b2_linearSlop, 5 mm), so its position lies
// just inside some C_OBJ_i, where a slice has no answer. This asks the slice
// again with each robot that reaches into the object by at most max_depth [m]
// (or lies nearer it than the polygons' overshoot of circles) shrunk until it
// clears the object; robots not touching it keep their size. Smaller robots
// cage less, so a cage found this way is one the true shapes have, and a
// contact costs only its own depth: shrinking every robot by a fixed
// tolerance instead widens every gap of the ring by twice it.
// object_in_collision: still so after the contacts are released (a robot
// deeper than max_depth).
OracleSlice OracleCagedInContact(const ObjectModel& object, const Pose2& object_pose,
                                 const std::vector<Robot>& robots, double max_depth,
                                 const OracleOptions& options = {});

// The signed distance from the robot's footprint to the object at
// object_pose [m]: negative when they overlap, by the contact's depth.
double ContactDistance(const ObjectModel& object, const Pose2& object_pose, const Robot& robot);

// The robots OracleCagedInContact judges with.
std::vector<Robot> ReleaseContacts(const ObjectModel& object, const Pose2& object_pose,
                                   std::vector<Robot> robots, double max_depth,
                                   const OracleOptions& options = {});

// Over [theta_min, theta_max]: the component of free (x, y, theta) space that
// holds the object's configuration is bounded. Flooded across sampled slices;
// a slice the object cannot reach (the robots block that rotation) is not an
// escape. Neighbouring slices connect only through positions free while the
// object turns between them (each C_OBJ_i's sweep bounded by the hull of its
// two ends grown by rho (1 - cos(step / 2))), so a reported escape is real;
// with coarse slices a narrow escape may be missed. An interval of a full
// turn or more is any orientation: one turn of slices, closed on itself.
// Preconditions: interval contains object_pose.theta; options.IsValid().
bool OracleCagedOver(const ObjectModel& object, const Pose2& object_pose,
                     const std::vector<Robot>& robots, const RotationInterval& interval,
                     const OracleOptions& options = {});

// For drawing: the union of all C_OBJ_i at theta as polygons with holes (outer
// ring counter-clockwise, holes clockwise), and the hole holding the object's
// position if any (C_cls).
struct OracleRegions {
  std::vector<std::vector<Vec2>> outers;
  std::vector<std::vector<std::vector<Vec2>>> holes;  // per outer
  std::vector<Vec2> closure_region;                   // empty when not caged
};

OracleRegions OracleRegionsAt(const ObjectModel& object, const Pose2& object_pose,
                              const std::vector<Robot>& robots, const OracleOptions& options = {});

}  // namespace corral
