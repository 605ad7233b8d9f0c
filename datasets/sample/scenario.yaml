# The shipped sample (datasets/sample/README.md): three circular robots
# (radius 0.1 m) around a triangular box enclose it and start carrying it to
# the goal 3 m away; 10 s rendered at 10 Hz through each robot's
# down-looking omnidirectional camera.
name: sample-3-triangle
object:
  polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.62, 0.12, 0.0], footprint: {circle: 0.1}}
  - {id: 2, pose: [-0.42, 0.55, 2.1], footprint: {circle: 0.1}}
  - {id: 3, pose: [-0.32, -0.62, 4.2], footprint: {circle: 0.1}}
goal: [3.0, 0.5]
duration: 10
noise: {position_sigma: 0.005, theta_sigma: 0.02, latency: 0.05, orientation_rate: 5}
