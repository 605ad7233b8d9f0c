object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.3, 0], footprint: point}
