# The paper's Extension 5: four circular robots (radius 0.1 m) shepherd a
# Nomad-like circular robot (radius 0.25 m) that drives itself at 0.05 m/s
# toward the widest gap between them, away from the nearest ones.
# Noise: positions 5 mm, 50 ms latency (a circle's orientation is irrelevant).
name: adversary-4-nomad
object:
  circle: 0.25
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.660, 0.452, 2.171], footprint: {circle: 0.1}}
  - {id: 2, pose: [-0.120, 0.791, 3.292], footprint: {circle: 0.1}}
  - {id: 3, pose: [-0.612, -0.515, 5.412], footprint: {circle: 0.1}}
  - {id: 4, pose: [0.236, -0.764, 6.583], footprint: {circle: 0.1}}
goal: [2.0, 0.5]
goal_tolerance: 0.2
duration: 120
object_mass: 20
start_jitter: 0.05
adversary: {speed: 0.05, max_accel: 1.0, avoid_radius: 0.45}
noise: {position_sigma: 0.005, latency: 0.05}
