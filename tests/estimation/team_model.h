// The estimator tests' team: our datasets' geometry.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "corral/estimation/synthetic.h"
#include "corral/perception/mount.h"

namespace corral::estimation_test {

// Cameras 0.45 m up, collars' mid-band 0.185 m, an object of circumradius
// 0.3 m, 0.2 m tall, one 0.12 m tag per face.
inline TeamModel MakeModel(int robots, int sides) {
  TeamModel model;
  for (int id = 1; id <= robots; ++id) {
    model.robots[id].robot_from_camera = DownLookingMount(0.45, 0);
    model.robots[id].collar_height = 0.185;
  }
  std::vector<int> tag_ids;
  for (int f = 0; f < sides; ++f) tag_ids.push_back(10 + f);
  model.object_tags = PrismTagCorners(ConvexPolygon::Regular(sides, 0.3), 0.2, tag_ids, 0.12);
  return model;
}

}  // namespace corral::estimation_test
