# A camera with a strong, known barrel distortion, for the rectification rostest.
image_width: 640
image_height: 480
camera_name: distorted_test_camera
camera_matrix: {rows: 3, cols: 3, data: [517.0, 0.0, 320.0, 0.0, 517.0, 240.0, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [-0.25, 0.08, 0.0005, -0.0003, 0.0]}
rectification_matrix: {rows: 3, cols: 3, data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]}
projection_matrix: {rows: 3, cols: 4, data: [517.0, 0.0, 320.0, 0.0, 0.0, 517.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]}
