# Five point robots (the paper's Figure 3 model) enclose a pentagon of
# circumradius 0.3 m and carry it to the goal.
# Noise: positions 3 mm, orientation 0.02 rad at 10 Hz, 30 ms latency.
name: pentagon-5-points
object:
  polygon: [[0.2866, 0.08866], [0.004248, 0.3], [-0.284, 0.09674], [-0.1798, -0.2402], [0.1729, -0.2452]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.686, 0.139, 1.771], footprint: point}
  - {id: 2, pose: [0.403, 0.572, 2.527], footprint: point}
  - {id: 3, pose: [-0.605, 0.353, 4.184], footprint: point}
  - {id: 4, pose: [-0.391, -0.581, 5.691], footprint: point}
  - {id: 5, pose: [0.114, -0.691, 6.447], footprint: point}
goal: [-2.0, 2.0]
duration: 90
start_jitter: 0.05
noise: {position_sigma: 0.003, theta_sigma: 0.02, latency: 0.03, orientation_rate: 10}
