# Live battery: six robots, circles and rectangles, around an octagon of
# circumradius 0.32 m; ids 3, 14, 8, 1, 20, 6 counter-clockwise, listed out of
# order; robots 3 and 1 start close on opposite sides, each hidden from the
# other behind the object.
name: octagon-6-hidden
object:
  polygon: [[0.2956, 0.1225], [0.1225, 0.2956], [-0.1225, 0.2956], [-0.2956, 0.1225], [-0.2956, -0.1225], [-0.1225, -0.2956], [0.1225, -0.2956], [0.2956, -0.1225]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 20, pose: [-0.317, -0.68, 1.134], footprint: {circle: 0.08}}
  - {id: 3, pose: [0.6, 0.0, 3.142], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 8, pose: [-0.325, 0.563, 5.236], footprint: {circle: 0.08}}
  - {id: 14, pose: [0.296, 0.634, 4.276], footprint: {circle: 0.08}}
  - {id: 1, pose: [-0.55, 0.0, 0.0], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 6, pose: [0.31, -0.537, 2.094], footprint: {circle: 0.08}}
goal: [-2.0, 1.5]
duration: 90
start_jitter: 0.05
controller: {control_rate: 10}
