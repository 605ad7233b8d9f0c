# Documents 1 and 3 are valid; document 2 has a robot without a footprint.
name: square-caged
object: {polygon: [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.15, 0], footprint: point}
  - {id: 2, pose: [0, 0.15], footprint: point}
  - {id: 3, pose: [-0.15, 0], footprint: point}
  - {id: 4, pose: [0, -0.15], footprint: point}
---
name: refused
object: {polygon: [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.15, 0], footprint: point}
  - {id: 2, pose: [0, 0.15]}
---
name: square-open
object: {polygon: [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.15, 0], footprint: point}
  - {id: 2, pose: [0, 0.15], footprint: point}
  - {id: 3, pose: [-0.15, 0], footprint: point}
---
