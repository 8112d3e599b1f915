# The onboard camera of seed 002 (1280x720, 3.6 mm lens, ~90 deg diagonal), as calibrated there.
image_width: 1280
image_height: 720
camera_name: seed-002
camera_matrix:
  rows: 3
  cols: 3
  data: [912.5796, 0.0, 669.2593, 0.0, 909.4341, 322.0985, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0486, -0.0907, 0.0003, -0.0009, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [912.5796, 0.0, 669.2593, 0.0, 0.0, 909.4341, 322.0985, 0.0, 0.0, 0.0, 1.0, 0.0]
