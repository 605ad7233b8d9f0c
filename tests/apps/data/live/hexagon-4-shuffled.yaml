# Live battery: four circular robots (radius 0.08 m) around a hexagon of
# circumradius 0.3 m; ids neither 1..N nor listed in ring order (7, 11, 2, 5
# counter-clockwise), goal 2.7 m from the start.
name: hexagon-4-shuffled
object:
  polygon: [[0.3, 0.0], [0.15, 0.2598], [-0.15, 0.2598], [-0.3, 0.0], [-0.15, -0.2598], [0.15, -0.2598]]
  pose: [0.0, 0.0, 0.3]
robots:
  - {id: 7, pose: [0.537, 0.31, 3.665], footprint: {circle: 0.08}}
  - {id: 2, pose: [-0.583, -0.212, 0.349], footprint: {circle: 0.08}}
  - {id: 11, pose: [-0.212, 0.583, 5.061], footprint: {circle: 0.08}}
  - {id: 5, pose: [0.212, -0.583, 1.92], footprint: {circle: 0.08}}
goal: [2.5, -1.0]
duration: 90
start_jitter: 0.05
controller: {control_rate: 10}
