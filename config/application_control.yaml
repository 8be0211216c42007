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
coldboot_timeout_s: 30.0             # s
coldboot_poll_s: 0.2                 # ColdBoot asks the master for what is missing at this period, s
poll_period_s: 0.05                  # Ready and a pause poll for their end at this period, s
# Where the plant stands and where the camera looks from (base frame, m). home_pose, when given, is
# the gripper pose [x y z qx qy qz qw] of the home position (the 2015 launch file's style); when
# empty, home is computed: camera home_distance_m in front of the stem, at scan_height_m, facing it.
# scene_file, when given, is a scene YAML (config/scenes/README.md) whose plant position and
# robot_home replace plant_position_m and home_pose (the rostests pass the scene they simulate).
scene_file: ""
plant_position_m: [1.17, -0.50]
approach_origin_m: [0.064, -0.259]   # right shoulder (s0 axis) seen from above
home_pose: []
scan_height_m: 0.25
home_distance_m: 0.40                # paper: home 0.40 m in front of the plant
scan_angles_deg: [0.0, 10.0, -10.0]  # waypoints around the stem from the frontal view, deg: azimuth in the
                                     # horizontal plane (paper), or [azimuth, elevation], e.g. [0.0, 25.0] for a
                                     # view from above
move_timeout_s: 40.0                 # a MoveArm goal without a result after this is a fault, s
feature_rate_hz: 20.0                # features taken at this rate during moves (paper: detection at 20 Hz), Hz
feature_timeout_s: 1.5               # no new features this long = detection dead or slow -> Error, s
stale_features_s: 0.1                # VisualServo: no new features this long (2 frames at 20 Hz) -> the servo stream
                                     # stops (servo_stop: robot_control's damped stop, servo_stop_s) until they return, s
controller_timeout_s: 0.5            # no sign of life (MoveArm action status, 5 Hz) from robot_control_right_arm this
                                     # long, during a move or the servo -> Error naming it, s (below the 0.9 s after
                                     # which a stopped arm reads as fully extended)
min_fruit_area_px: 150               # smaller regions are not fruit, px
servo_rate_hz: 20.0                  # paper: 20 Hz servo loop
forward_speed_mps: 0.03              # paper: 0.03 m/s along the camera axis; the speed near the stand-off, m/s
# Approach speed scheduled by the distance d left to the stand-off (fruit depth - nominal_fruit_radius_m -
# standoff_m, metric from fruit_depth, else size-based): v = clamp(approach_gain_per_s x d, forward_speed_mps,
# approach_max_speed_mps), faded by forward_gate_px; max_linear_speed_mps grows by v - forward_speed_mps.
# approach_gain_per_s 0.0 or approach_max_speed_mps = forward_speed_mps: the paper's constant speed.
approach_gain_per_s: 1.5             # 1/s
approach_max_speed_mps: 0.03         # m/s; 0.03 = forward_speed_mps: the paper's constant speed (the default: after a
                                     # camera freeze the arm travels about its speed x 0.25 s before the hold stops it,
                                     # issue 18 allows 5 mm); 0.15 is the measured option
forward_gate_px: 60.0                # forward speed fades out as the centring error grows to this, px
centre_tolerance_px: 15.0            # "centred" within this of the image centre, px
stop_coverage: 0.85                  # fruit covers this fraction of the image = at the stand-off (~40 mm for a 9 cm fruit)
standoff_m: 0.035                    # with a metric depth (fruit_depth): stop this far from the surface, m
nominal_fruit_radius_m: 0.045        # for size-based depth, m
max_servo_time_s: 45.0               # servoing longer than this is a fault, s
max_approach_m: 0.60                 # the camera travels at most this far in one servo, m
lost_timeout_s: 0.75                 # fruit out of view this long -> RecoverView, s
recover_look_s: 1.5                  # RecoverView looks this long at the last pose that saw the fruit, s
max_recoveries: 2                    # recovery attempts per cycle before Error
# Target tracking (src/eyeinhand/harvest/tracking.py): a frame whose largest region jumped off the fruit the
# servo follows (another fruit, the stem, a peduncle) counts as a frame without the fruit: the arm holds,
# and after lost_timeout_s of it RecoverView; RecoverView resumes only on a region matching the fruit last
# followed. A jump: the centre of gravity moves more than the larger of track_max_shift x the last accepted
# region's apparent radius and track_min_shift_px, or the area changes by more than track_max_area_ratio.
track_target: true
track_max_shift: 1.2                 # fraction of the apparent radius, per frame
track_min_shift_px: 12.0             # px
track_max_area_ratio: 3.0            # factor, either way
# Fully extended (the servo ends there): over extension_window_s the arm advanced less than the larger of
# extension_min_progress_m and extension_min_ratio of the commanded forward travel, or the controller
# reported ik_failed for longer than ik_failed_grace_s.
extension_window_s: 1.5              # s
extension_min_progress_m: 0.004      # m
extension_min_ratio: 0.4             # fraction of the commanded travel
ik_failed_grace_s: 0.5               # s
translation_only: true               # realise the IBVS rotation by translation: the gripper keeps the view's
                                     # orientation, so the approach stays reachable near the arm's limit
max_goal_lead_m: 0.03                # the streamed servo goal leads the measured gripper by at most this, m
max_linear_speed_mps: 0.06           # camera velocity limits of the servo loop (linear: at forward_speed_mps), m/s
max_angular_speed_radps: 0.35        # rad/s
# ScanPlant's choice of the servo start view (ScanPlant.choose_view): level views (optical axis within
# level_tilt_deg of horizontal) are tried before tilted ones; per group, of the max_views_checked largest
# views, at most max_candidates get an IK check of their approach, skipping views whose camera lies within
# candidate_spacing_m of one already rejected. With no stand-off reachable, each approach is checked
# approach_steps times in approach_step_m steps back along its line; with none reachable, the largest view
# within frontal_cone_deg of the home camera's axis is taken, else the largest.
level_tilt_deg: 10.0                 # deg
max_views_checked: 200
max_candidates: 6
candidate_spacing_m: 0.06            # m
approach_step_m: 0.02                # m
approach_steps: 5                    # the stand-off, then up to 80 mm short of it
frontal_cone_deg: 15.0               # deg
triangulation_min_spread_deg: 5.0    # the fruit is triangulated from the views' rays when one is at least this
                                     # far from their mean direction (else each view's size-based estimate), deg
# LookAndMove (config/transitions_look_and_move.yaml): the stand-off target backs off along the approach
# line in these steps while the robot's IK rejects it (fruit near the reach), at most this far, m.
look_and_move_backoff_step_m: 0.005
look_and_move_max_backoff_m: 0.15
# ROS node only (src/eyeinhand/ros/application_control.py)
tf_timeout_s: 0.2                    # wait for the hand-eye transform, s
endpoint_history: 400                # endpoint states kept to find the pose at a frame's stamp (4 s at 100 Hz)
fruit_depth_timeout_s: 0.5           # a fruit_depth older than this is not used, s
