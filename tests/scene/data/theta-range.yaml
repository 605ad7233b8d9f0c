object: {polygon: [[0.1, 0], [0, 0.1], [-0.1, 0]], pose: [0, 0, 0.5]}
robots:
  - {id: 1, pose: [0.3, 0], footprint: point}
  - {id: 2, pose: [-0.3, 0], footprint: point}
rotation: {theta_range: [-0.2, 0.2]}
