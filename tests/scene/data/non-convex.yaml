object:
  polygon: [[0.2, 0], [0.2, 0.2], [0.05, 0.05], [0, 0.2], [0, 0]]
  pose: [0, 0, 0]
robots:
  - {id: 1, pose: [0.5, 0], footprint: point}
  - {id: 2, pose: [-0.5, 0], footprint: point}
