# Live battery: eight robots of mixed footprints (circles of two sizes and
# rectangles) start 0.5-0.8 m from a 1.2 m x 0.2 m bar and must first enclose
# it; ids 12, 4, 9, 30, 2, 17, 6, 21 counter-clockwise, listed out of order.
name: bar-8-mixed
object:
  polygon: [[0.6, -0.1], [0.6, 0.1], [-0.6, 0.1], [-0.6, -0.1]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 30, pose: [-1.192, 0.503, 5.698], footprint: {circle: 0.07}}
  - {id: 12, pose: [1.401, 0.181, 3.342], footprint: {circle: 0.08}}
  - {id: 17, pose: [-0.790, -0.759, 0.985], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 9, pose: [-0.285, 0.892, 4.912], footprint: {circle: 0.06}}
  - {id: 21, pose: [1.192, -0.503, 2.556], footprint: {circle: 0.07}}
  - {id: 4, pose: [0.790, 0.759, 4.127], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 6, pose: [0.285, -0.892, 1.771], footprint: {circle: 0.06}}
  - {id: 2, pose: [-1.401, -0.181, 0.200], footprint: {circle: 0.08}}
goal: [2.2, 0.3]
duration: 120
start_jitter: 0.05
controller: {control_rate: 10}
