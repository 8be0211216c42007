# The paper's hand camera (DFK 72AUC02 with a 4.6 mm lens) at 640x480: about 8.9 um per pixel,
# so fx = fy = 4.6 mm / 8.9 um ~ 517 px, principal point at the image centre, no distortion assumed
# until `eyeinhand calibrate-camera` replaces this file with a measured calibration.
# Format: ROS camera_calibration / camera_info_manager.
image_width: 640
image_height: 480
camera_name: eih_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [517.0, 0.0, 320.0, 0.0, 517.0, 240.0, 0.0, 0.0, 1.0]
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
  data: [517.0, 0.0, 320.0, 0.0, 0.0, 517.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
