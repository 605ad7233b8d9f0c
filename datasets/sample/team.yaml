name: sample-3-triangle
object:
  polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0, 0, 0]
  height: 0.2
  colour: [200, 170, 90]
  tags: {family: tag36h11, size: 0.14285714285714288, margin: 0.021428571428571432, ids: [0, 1, 2]}
robots:
  - id: 1
    pose: [0.62, 0.12, 0]
    footprint: {circle: 0.1}
    height: 0.3
    collar: {rgb: [220, 40, 40], z: [0.15, 0.22]}
    camera: {height: 0.45, yaw: 0}
  - id: 2
    pose: [-0.42, 0.55, 2.1]
    footprint: {circle: 0.1}
    height: 0.3
    collar: {rgb: [40, 90, 220], z: [0.15, 0.22]}
    camera: {height: 0.45, yaw: 0}
  - id: 3
    pose: [-0.32, -0.62, 4.2]
    footprint: {circle: 0.1}
    height: 0.3
    collar: {rgb: [230, 180, 30], z: [0.15, 0.22]}
    camera: {height: 0.45, yaw: 0}
goal: [3, 0.5]
goal_marker: {radius: 0.15, rgb: [40, 170, 60]}
