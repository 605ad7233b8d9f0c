# The paper's Figure 4: essential and non-essential robots around the
# five-sided object of Figure 3.
#
# Document 1: six point robots. R3 and R5 stand back: C_obj_2 already overlaps
# C_obj_4, and C_obj_4 overlaps C_obj_6, so R3 and R5 are non-essential.
# Every robot's constraints hold: caged for both tests.
name: figure4-six-robots
object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.254, -0.022], footprint: point}
  - {id: 2, pose: [0.042, 0.236], footprint: point}
  - {id: 3, pose: [-0.172, 0.246], footprint: point}
  - {id: 4, pose: [-0.240, 0.051], footprint: point}
  - {id: 5, pose: [-0.229, -0.179], footprint: point}
  - {id: 6, pose: [-0.033, -0.233], footprint: point}
expect: {caged: true, exact: true, exact_interval: true}
---
# Document 2: R3 and R5 removed. The oracle still finds the object caged
# (closure is preserved, as the paper says). The decentralized test agrees
# here: R2 and R4, now neighbours, have overlapping C_obj (margin about
# -0.056 m), as do R4 and R6 (about -0.034 m). It would not agree if the
# remaining ring closed only through non-neighbour overlaps: the test checks
# neighbours only, so it is sufficient, not necessary.
name: figure4-without-R3-R5
object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.254, -0.022], footprint: point}
  - {id: 2, pose: [0.042, 0.236], footprint: point}
  - {id: 4, pose: [-0.240, 0.051], footprint: point}
  - {id: 6, pose: [-0.033, -0.233], footprint: point}
expect: {caged: true, exact: true, exact_interval: true}
---
# Document 3: R3 and R5 wander off. Their C_obj no longer overlap their
# neighbours', so the decentralized test, which only checks neighbours, says
# not caged, while the oracle still finds the object caged by R1, R2, R4 and
# R6. The test is sufficient, not necessary: it never claims a cage that is
# not there, but it can miss one.
name: figure4-R3-R5-astray
object:
  polygon: [[0.22, 0.0], [0.08, 0.2], [-0.17, 0.14], [-0.19, -0.1], [0.03, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.254, -0.022], footprint: point}
  - {id: 2, pose: [0.042, 0.236], footprint: point}
  - {id: 3, pose: [-0.360, 0.429], footprint: point}
  - {id: 4, pose: [-0.240, 0.051], footprint: point}
  - {id: 5, pose: [-0.459, -0.321], footprint: point}
  - {id: 6, pose: [-0.033, -0.233], footprint: point}
expect: {caged: false, exact: true, exact_interval: true}
