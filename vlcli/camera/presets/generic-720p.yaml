# A generic 1280x720 camera with a 90-degree diagonal field of view and no distortion:
# fx = fy = hypot(1280, 720) / 2 / tan(45 deg). Use it only until the real camera is calibrated.
image_width: 1280
image_height: 720
camera_name: generic-720p
camera_matrix:
  rows: 3
  cols: 3
  data: [734.3024, 0.0, 639.5, 0.0, 734.3024, 359.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [734.3024, 0.0, 639.5, 0.0, 0.0, 734.3024, 359.5, 0.0, 0.0, 0.0, 1.0, 0.0]
