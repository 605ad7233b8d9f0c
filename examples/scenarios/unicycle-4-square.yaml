# Beyond the paper: four round differential-drive (unicycle) robots, radius 0.08 m,
# track their controllers' u_i with a point 0.1 m ahead of the axle, within
# speed, turn-rate and acceleration limits, around a 0.4 m square box.
# Noise: positions 3 mm, orientation 0.004 rad every step, 50 ms latency: the
# live pipeline's errors on this team's renders (`corral node --trace` against
# the truth: orientation 0.15-0.25 deg median, 0.4-1.5 deg p95). Noisier
# orientation widens the rotation interval and so holds the cage tighter: the
# earlier 0.02 rad at 5 Hz hid the escape the live team had.
name: unicycle-4-square
object:
  polygon: [[0.2, -0.2], [0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2]]
  pose: [0.0, 0.0, 0.0]
robots:
  - {id: 1, pose: [0.658, 0.360, 2.071], footprint: {circle: 0.08}, model: unicycle, limits: {max_speed: 0.3, max_turn_rate: 2.0, max_accel: 1.0, lookahead: 0.1}}
  - {id: 2, pose: [0.000, 0.750, 3.142], footprint: {circle: 0.08}, model: unicycle, limits: {max_speed: 0.3, max_turn_rate: 2.0, max_accel: 1.0, lookahead: 0.1}}
  - {id: 3, pose: [-0.691, -0.292, 5.112], footprint: {circle: 0.08}, model: unicycle, limits: {max_speed: 0.3, max_turn_rate: 2.0, max_accel: 1.0, lookahead: 0.1}}
  - {id: 4, pose: [0.075, -0.746, 6.383], footprint: {circle: 0.08}, model: unicycle, limits: {max_speed: 0.3, max_turn_rate: 2.0, max_accel: 1.0, lookahead: 0.1}}
goal: [3.0, -1.0]
duration: 120
start_jitter: 0.05
noise: {position_sigma: 0.003, theta_sigma: 0.004, latency: 0.05}
