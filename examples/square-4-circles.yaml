# Four circular robots (radius 0.08 m) around a 0.3 m square box whose
# orientation is known to within dt * omega_max = 0.4 s * 0.5 rad/s = 0.2 rad.
# A circle's C_OBJ is the reflected square grown by its radius (a rounded
# square), handled exactly. Caged for both tests.
name: square-4-circles
object:
  polygon: [[0.15, -0.15], [0.15, 0.15], [-0.15, 0.15], [-0.15, -0.15]]
  pose: [1.0, 0.5, 0.1]
robots:
  - {id: 1, pose: [1.27, 0.52], footprint: {circle: 0.08}}
  - {id: 2, pose: [0.99, 0.77], footprint: {circle: 0.08}}
  - {id: 3, pose: [0.72, 0.49], footprint: {circle: 0.08}}
  - {id: 4, pose: [1.02, 0.23], footprint: {circle: 0.08}}
rotation: {omega_max: 0.5, dt: 0.4}
goal: [2.0, 0.5]
expect: {caged: true, exact: true, exact_interval: true}
