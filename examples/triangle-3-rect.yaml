# The paper's Figures 10 and 12: three rectangular robots (0.2 m x 0.12 m)
# around a triangular box, the box's orientation known to within +-0.3 rad.
# Caged over the whole interval for the decentralized test (J_i, Section 3.3)
# and for the oracle.
name: triangle-3-rect
object:
  polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.14, 0.242, 2.618], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 2, pose: [-0.28, 0.0, 4.712], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
  - {id: 3, pose: [0.14, -0.242, 0.524], footprint: {polygon: [[0.1, 0.06], [-0.1, 0.06], [-0.1, -0.06], [0.1, -0.06]]}}
rotation: {theta_range: [-0.3, 0.3]}
goal: [3.0, 0.0]
expect: {caged: true, exact: true, exact_interval: true}
