# image_acquisition_node (paper 2.1.2, 3.3.2). Every key is a private parameter (~name) of the node.

source: sim                 # where images come from: sim | opencv | bag | folder
rate_hz: 20.0               # maximum publishing rate, Hz (paper: 20); [0.1, 200]
frame_id: eih_camera_optical  # frame_id of every published header (REP 103 optical frame)
# Calibration (camera_info YAML, ROS camera_calibration format: K, D, R, P) and colour gains. A relative
# path is relative to the package root; package://eyeinhand/... is accepted too. camera/set_camera_info
# (the calibrator's COMMIT) writes camera_info_file; while it does not exist, camera_info is uncalibrated.
camera_info_file: config/camera/eih_camera.yaml
gains_file: config/camera/gains.yaml
rectify: true               # false: image_rect_color = image with gains, no undistortion
# Reconnection of a lost or missing source: delays start here and double up to the maximum, s.
retry_initial_s: 0.5        # (0, 60]
retry_max_s: 8.0            # (0, 600]

# source: sim -- the simulator's (or Baxter's) hand camera topic; stamps are copied from it.
sim_image_topic: /cameras/right_hand_camera/image
sim_timeout_s: 2.0          # no image for this long counts as a lost camera, s; (0, 60]

# source: opencv -- a USB/V4L2 camera through OpenCV.
device: "0"                 # index ("0" = /dev/video0) or a device path / URL
width: 640                  # requested frame size, px
height: 480
fps: 20.0                   # requested frame rate, frames/s
exposure_ms: 50.0           # paper: 50 ms; <= 0 leaves auto exposure on
camera_gain: -1.0           # the camera's own (analogue) gain; < 0 leaves it alone

# source: bag -- replay an image topic of a ROS 1 .bag (read with the rosbags library).
bag_file: ""                # path of the .bag
bag_topic: /cameras/right_hand_camera/image
bag_original_stamps: false  # true: publish the bag's header stamps; false: stamp with the current time
loop: true                  # bag and folder: start again after the last image

# source: folder -- image files in name order.
folder: ""                  # directory
folder_pattern: "*"         # glob of the files to use (non-images are ignored)
