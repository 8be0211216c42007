# application_control_node (src/eyeinhand/ros/application_control.py, states in src/eyeinhand/harvest/):
# the coordinating state machine of the harvest cycle (paper 2.1.1, 3.3.5). Units in the comments.
transitions_file: transitions.yaml   # under config/ unless absolute
auto_start: false                    # true: start one cycle as soon as Ready is reached
# ColdBoot waits for these (resolved names) and names whatever is still missing at the timeout.
required_nodes: [/robot_control_right_arm, /fruit_detection_node, /visual_servo_control_node, /image_acquisition_node]
required_services:
  - /ExternalTools/right/PositionKinematicsNode/IKService
  - /request_right_endpoint_state
  - /visual_servo_control_node/request_servo_velocity_vector
required_topics: [/robot/joint_states, /robot/limb/right/endpoint_state, /fruit_detection_node/features]
coldboot_timeout_s: 30.0
# Where the plant stands and where the camera looks from (base frame, m). home_pose, when given, is
# the gripper pose [x y z qx qy qz qw] of the home position (the 2015 launch file's style); when
# empty, home is computed: camera home_distance_m in front of the stem, at scan_height_m, facing it.
plant_position_m: [1.17, -0.50]
approach_origin_m: [0.064, -0.259]   # right shoulder (s0 axis) seen from above
home_pose: []
scan_height_m: 0.25
home_distance_m: 0.40                # paper: home 0.40 m in front of the plant
scan_angles_deg: [0.0, 10.0, -10.0]  # waypoints around the stem from the frontal view, azimuth in the
                                     # horizontal plane (paper). The arm gets the camera within harvesting
                                     # distance of a fruit at the paper's reach limit only from within about
                                     # 10 deg of straight on, so wider views find fruit it cannot then reach
                                     # (a +-35 scan harvested 0 of 30 high-occlusion fruit). An entry may be
                                     # [azimuth, elevation], e.g. [0.0, 25.0] for a view from above.
move_timeout_s: 40.0
feature_rate_hz: 20.0                # paper: detection at 20 Hz during the scan
feature_timeout_s: 1.5               # no features this long (sim s) = detection dead or slow -> Error; 0.6 s
                                     # was exceeded once in 30 trials with two trials sharing 2 cores
min_fruit_area_px: 150
servo_rate_hz: 20.0                  # paper: 20 Hz servo loop
forward_speed_mps: 0.03              # paper: 0.03 m/s along the camera axis
forward_gate_px: 60.0                # forward speed fades out as the centring error grows to this, px
centre_tolerance_px: 15.0            # "centred" (the clipped blob of a close fruit underestimates the error)
stop_coverage: 0.85                  # fruit covers this much of the image = at the stand-off (~40 mm for a 9 cm fruit)
standoff_m: 0.035                    # with a metric depth (fruit_depth): stop this far from the surface
nominal_fruit_radius_m: 0.045        # for size-based depth
max_servo_time_s: 45.0
max_approach_m: 0.60
lost_timeout_s: 0.75                 # fruit out of view this long -> RecoverView
recover_look_s: 1.5
max_recoveries: 2
extension_window_s: 1.5              # pushing forward without progress for this long = arm fully extended
extension_min_progress_m: 0.004
translation_only: true               # realise the IBVS rotation by translation: the gripper keeps the view's
                                     # orientation, so the approach stays reachable near the arm's limit
max_goal_lead_m: 0.03
max_linear_speed_mps: 0.06           # camera velocity limits of the servo loop
max_angular_speed_radps: 0.35
# LookAndMove (config/transitions_look_and_move.yaml): the stand-off target backs off along the approach
# line in these steps while the robot's IK rejects it (fruit near the reach), at most this far, m.
look_and_move_backoff_step_m: 0.005
look_and_move_max_backoff_m: 0.15
