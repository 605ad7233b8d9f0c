# Six round robots around an octagon (circumradius 0.3 m), close enough that
# any five still cage it (`corral closure` with one removed: margin -0.04 m
# at +-0.1 rad), for the non-essential robot case of tests/apps/world_cli_test.cc.
# delta2 = -1 m turns the anti-jamming rule off: with the default -0.08 m the
# team loosens until every pair sits just inside closure, and then each robot
# is essential. The built-in controllers reach the goal in 10.4 s.
name: world-octagon-6
object:
  polygon: [[0.2772, 0.1148], [0.1148, 0.2772], [-0.1148, 0.2772], [-0.2772, 0.1148], [-0.2772, -0.1148], [-0.1148, -0.2772], [0.1148, -0.2772], [0.2772, -0.1148]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.382, 0.077, 3.342], footprint: {circle: 0.08}}
  - {id: 2, pose: [0.124, 0.370, 4.389], footprint: {circle: 0.08}}
  - {id: 3, pose: [-0.258, 0.292, 5.436], footprint: {circle: 0.08}}
  - {id: 4, pose: [-0.382, -0.077, 6.483], footprint: {circle: 0.08}}
  - {id: 5, pose: [-0.124, -0.370, 7.530], footprint: {circle: 0.08}}
  - {id: 6, pose: [0.258, -0.292, 8.578], footprint: {circle: 0.08}}
goal: [1.0, 0.0]
duration: 30
controller: {control_rate: 10, delta2: -1.0}
