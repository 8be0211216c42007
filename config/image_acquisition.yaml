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
exposure_ms: 50.0           # paper: 50 ms; <= 0 leaves auto exposure on; with exposure_control (below, sim
                            # too) the exposure the loop starts from, ms
camera_gain: -1.0           # the camera's own (analogue) gain; < 0 leaves it alone

# Exposure control (sources sim and opencv; src/eyeinhand/camera/exposure.py): starting from exposure_ms,
# the exposure is scaled after each frame whose median grey level (0-255) lies outside target +- band.
# The sim source sends it to baxter_sim on sim_exposure_topic. Off: the paper's fixed exposure.
exposure_control: false
exposure_target_grey: 75.0   # grey level, 0-255 (the paper scenes' approach frames at 50 ms: about 40-100)
exposure_band_grey: 25.0     # grey levels
exposure_min_ms: 5.0         # ms
exposure_max_ms: 200.0       # ms; the simulator's exposure is a brightness gain, a real camera at 20 frames/s
                             # exposes at most 50 ms (give it exposure_max_ms 50 and raise camera_gain instead)
exposure_settle_frames: 3    # frames to wait after a change (the new exposure reaches the images later)
sim_exposure_topic: /sim/camera/exposure_ms

# source: bag -- replay an image topic of a ROS 1 .bag (read with the rosbags library).
bag_file: ""                # path of the .bag
bag_topic: /cameras/right_hand_camera/image
bag_original_stamps: false  # true: publish the bag's header stamps; false: stamp with the current time
loop: true                  # bag and folder: start again after the last image

# source: folder -- image files in name order.
folder: ""                  # directory
folder_pattern: "*"         # glob of the files to use (non-images are ignored)
