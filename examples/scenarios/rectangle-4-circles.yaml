# Four circular robots (radius 0.08 m) enclose a 0.6 m x 0.3 m box from
# scattered starts and carry it diagonally to the goal.
# Noise: positions 5 mm, orientation 0.02 rad at 5 Hz, 50 ms latency.
name: rectangle-4-circles
object:
  polygon: [[0.3, -0.15], [0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15]]
  pose: [0.0, 0.0, 0.2]
robots:
  - {id: 1, pose: [0.523, 0.538, 2.371], footprint: {circle: 0.08}}
  - {id: 2, pose: [-0.222, 0.717, 3.442], footprint: {circle: 0.08}}
  - {id: 3, pose: [-0.549, -0.511, 5.462], footprint: {circle: 0.08}}
  - {id: 4, pose: [0.112, -0.742, 6.433], footprint: {circle: 0.08}}
goal: [2.5, 1.5]
duration: 90
start_jitter: 0.05
noise: {position_sigma: 0.005, theta_sigma: 0.02, latency: 0.05, orientation_rate: 5}
