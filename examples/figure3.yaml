# The paper's Figure 3: four point robots around a five-sided object. Every
# C_obj_i overlaps its neighbours' and the object's origin lies in the bounded
# hole C_cls: caged, for the decentralized test and for the oracle.
name: figure3
object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.222, 0.104], footprint: point}
  - {id: 2, pose: [-0.088, 0.218], footprint: point}
  - {id: 3, pose: [-0.234, -0.072], footprint: point}
  - {id: 4, pose: [0.073, -0.223], footprint: point}
expect: {caged: true, exact: true, exact_interval: true}
