# Hands-Free calibration profile (handsfree-calibration v1); lengths in m, angles in rad, image in px
schema: handsfree-calibration
version: 1
name: demo
units: {length: m, angle: rad, image: px}
camera:
  image_size_px: [640, 480]
  K_px:
  - [600.0, 0.0, 320.0]
  - [0.0, 600.0, 240.0]
  - [0.0, 0.0, 1.0]
  dist: [0.0, 0.0, 0.0, 0.0, 0.0]
  rms_px: null
  views: []
plane:
  T_camera_plane:
  - [1.0, 0.0, 0.0, -0.1125]
  - [0.0, -1.0, 0.0, 0.175]
  - [0.0, 0.0, -1.0, 0.7]
  - [0.0, 0.0, 0.0, 1.0]
  rms_px: null
  num_points: 0
  pose_covariance: null
workspace:
  scale: 2.0
  rotation_rad: 0.0
  offset_m: [0.0, 0.0]
  affine: null
  bounds_m: [0.0, 0.0, 0.45, 0.7]
robot:
  method: given
  T_robot_workspace:
  - [0.0, 0.0, -1.0, 0.7]
  - [-1.0, 0.0, 0.0, 0.225]
  - [0.0, 1.0, 0.0, -0.1]
  - [0.0, 0.0, 0.0, 1.0]
  pairs:
    points_w_m: []
    points_r_m: []
