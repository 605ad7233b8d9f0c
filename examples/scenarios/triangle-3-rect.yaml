# The paper's Figure 11: three rectangular robots (0.2 m x 0.12 m) start apart
# from a triangular box, enclose it and carry it 3 m to the goal.
# Noise: positions 5 mm, orientation 0.02 rad at 5 Hz, 50 ms latency.
name: triangle-3-rect
object:
  polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.65, 0.15, 1.57], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 2, pose: [-0.45, 0.6, 0.5], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 3, pose: [-0.35, -0.65, 2.5], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
goal: [3.0, 0.0]
duration: 90
start_jitter: 0.05
noise: {position_sigma: 0.005, theta_sigma: 0.02, latency: 0.05, orientation_rate: 5}
