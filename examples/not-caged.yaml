# The five-sided object of Figure 3 with R1 too far out: C_obj_1 misses
# C_obj_2 and C_obj_4, leaving gaps the object slides through. Not caged for
# the decentralized test nor for the oracle.
name: not-caged
object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.40, 0.05], footprint: point}
  - {id: 2, pose: [-0.088, 0.218], footprint: point}
  - {id: 3, pose: [-0.234, -0.072], footprint: point}
  - {id: 4, pose: [0.073, -0.223], footprint: point}
expect: {caged: false, exact: false, exact_interval: false}
