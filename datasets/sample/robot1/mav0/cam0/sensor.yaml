# Camera of robot 1 (EuRoC sensor.yaml with Kalibr's model keys)
sensor_type: camera
comment: robot1 cam0
T_BS:
  cols: 4
  rows: 4
  data: [1, -0, -0, 0, 0, -1, -0, 0, 0, -0, -1, 0.45000000000000001, 0, 0, 0, 1]
rate_hz: 10
resolution: [640, 480]
camera_model: omni
intrinsics: [1, 230.39999999999998, 230.39999999999998, 319.5, 239.5]
distortion_model: radtan
distortion_coefficients: [0, 0, 0, 0]
