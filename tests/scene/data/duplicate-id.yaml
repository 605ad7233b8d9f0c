object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.3, 0], footprint: point}
  - {id: 2, pose: [0, 0.3], footprint: point}
  - {id: 1, pose: [-0.3, 0], footprint: point}
