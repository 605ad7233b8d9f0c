# Every field of the scene format, each footprint kind; fully valid.
name: all-fields
object:
  polygon: [[0.2, -0.1], [0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1]]
  pose: [0.5, -0.25, 0.1]
robots:
  - {id: 7, pose: [0.9, -0.25, 0.5], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 3, pose: [0.5, 0.2], footprint: {circle: 0.08}}
  - {id: 5, pose: [0.1, -0.25, 0.0], footprint: point}
rotation: {omega_max: 0.5, dt: 0.2}
goal: [3.0, 1.5]
expect: {caged: false, exact_interval: true}
