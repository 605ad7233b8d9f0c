# The shipped sample's team (datasets/sample/scenario.yaml) with the goal 1 m
# away and a 10 Hz control step, for the closed-loop DDS tests
# (tests/apps/world_test.cc): the built-in controllers reach the goal in
# about 13 s (`corral simulate`).
name: world-triangle
object:
  polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.62, 0.12, 0.0], footprint: {circle: 0.1}}
  - {id: 2, pose: [-0.42, 0.55, 2.1], footprint: {circle: 0.1}}
  - {id: 3, pose: [-0.32, -0.62, 4.2], footprint: {circle: 0.1}}
goal: [1.0, 0.2]
duration: 25
controller: {control_rate: 10}
