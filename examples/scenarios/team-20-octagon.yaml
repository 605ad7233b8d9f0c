# Twenty circular robots (radius 0.1 m) start spread over 270 degrees, 1.3 m
# out, leaving a 90-degree gap a large octagonal object (circumradius 1.5 m,
# 40 kg) could leave through; they close it, enclose the object and carry it 3 m.
# Noise: positions 1 cm, orientation 0.01 rad at 5 Hz, 50 ms latency.
name: team-20-octagon
object:
  polygon: [[1.47, 0.298], [0.8288, 1.25], [-0.298, 1.47], [-1.25, 0.8288], [-1.47, -0.298], [-0.8288, -1.25], [0.298, -1.47], [1.25, -0.8288]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [2.800, 0.000, 1.571], footprint: {circle: 0.1}}
  - {id: 2, pose: [2.714, 0.687, 1.819], footprint: {circle: 0.1}}
  - {id: 3, pose: [2.463, 1.333, 2.067], footprint: {circle: 0.1}}
  - {id: 4, pose: [2.060, 1.896, 2.315], footprint: {circle: 0.1}}
  - {id: 5, pose: [1.531, 2.344, 2.563], footprint: {circle: 0.1}}
  - {id: 6, pose: [0.909, 2.648, 2.811], footprint: {circle: 0.1}}
  - {id: 7, pose: [0.231, 2.790, 3.059], footprint: {circle: 0.1}}
  - {id: 8, pose: [-0.461, 2.762, 3.307], footprint: {circle: 0.1}}
  - {id: 9, pose: [-1.125, 2.564, 3.555], footprint: {circle: 0.1}}
  - {id: 10, pose: [-1.720, 2.210, 3.803], footprint: {circle: 0.1}}
  - {id: 11, pose: [-2.210, 1.720, 4.051], footprint: {circle: 0.1}}
  - {id: 12, pose: [-2.564, 1.125, 4.299], footprint: {circle: 0.1}}
  - {id: 13, pose: [-2.762, 0.461, 4.547], footprint: {circle: 0.1}}
  - {id: 14, pose: [-2.790, -0.231, 4.795], footprint: {circle: 0.1}}
  - {id: 15, pose: [-2.648, -0.909, 5.043], footprint: {circle: 0.1}}
  - {id: 16, pose: [-2.344, -1.531, 5.291], footprint: {circle: 0.1}}
  - {id: 17, pose: [-1.896, -2.060, 5.539], footprint: {circle: 0.1}}
  - {id: 18, pose: [-1.333, -2.463, 5.787], footprint: {circle: 0.1}}
  - {id: 19, pose: [-0.687, -2.714, 6.035], footprint: {circle: 0.1}}
  - {id: 20, pose: [-0.000, -2.800, 6.283], footprint: {circle: 0.1}}
goal: [3.0, 0.0]
duration: 120
object_mass: 40
start_jitter: 0.05
controller: {delta2: -3.0}  # neighbours are far closer than the object is wide: no jamming guard
noise: {position_sigma: 0.01, theta_sigma: 0.01, latency: 0.05, orientation_rate: 5}
