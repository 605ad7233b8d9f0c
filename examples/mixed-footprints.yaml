# All three footprint kinds in one team around a hexagonal object whose
# orientation is known to within +-0.2 rad (omega_max 1 rad/s over 0.2 s):
# point robots, circles of radius 0.07 m and a 0.2 m x 0.12 m rectangle.
# Caged over the interval for both tests.
name: mixed-footprints
object:
  polygon: [[0.2, 0.0], [0.1, 0.17], [-0.1, 0.17], [-0.2, 0.0], [-0.1, -0.17], [0.1, -0.17]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.3, 0.0, 1.571], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 2, pose: [0.13, 0.27], footprint: {circle: 0.07}}
  - {id: 3, pose: [-0.16, 0.22], footprint: point}
  - {id: 4, pose: [-0.29, -0.02], footprint: {circle: 0.07}}
  - {id: 5, pose: [-0.07, -0.24], footprint: point}
  - {id: 6, pose: [0.17, -0.22], footprint: {circle: 0.07}}
rotation: {omega_max: 1.0, dt: 0.2}
expect: {caged: true, exact: true, exact_interval: true}
