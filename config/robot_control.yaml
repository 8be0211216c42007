# robot_control_right_arm (src/eyeinhand/ros/robot_control.py): pre-emptable MoveArm moves and servo
# streaming for Baxter's right arm, through Baxter's IK service. Units in the comments.
joint_names: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
velocity_limits_radps: [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0]  # Baxter URDF limits, rad/s
speed_ratio: 0.8              # MoveArm peak joint speed = speed_ratio x limit (the paper kept 0.3: Baxter's springy
                              # joints oversteer when fast, paper 3.3.1; move_damping_gain_s takes the ringing out)
move_damping_gain_s: 0.1      # a MoveArm move's command moves against the links' ringing by this much per rad/s of
                              # measured joint velocity above the trajectory's, s (0 = the plain trajectory)
servo_speed_ratio: 0.3        # joint speed cap while servo streaming, fraction of the limits
command_rate_hz: 50.0         # JointCommand rate, Hz (the robot holds 0.2 s after the last command)
feedback_rate_hz: 20.0        # MoveArm feedback (distance_to_goal) rate, Hz (>= 10)
position_tolerance_m: 0.005   # goal reached within 5 mm (the 2015 code's tolerance), m
orientation_tolerance_rad: 0.05
settle_timeout_s: 3.0         # after the trajectory ends, time allowed to get within tolerance, s
settle_speed_mps: 0.01        # ... and to slow below this: the series-elastic links swing through the tolerance, m/s
ik_wait_s: 10.0               # how long ColdBoot-style waits for the IK service may take, s
tf_timeout_s: 0.2             # tf lookup timeout, s
base_frame: base
tip_frame: right_gripper
servo_rate_hz: 20.0           # IK solves per second for streamed servo goals, Hz
servo_goal_timeout_s: 0.15    # no servo goal or camera twist this long (sim s), or its sender's connection closed: the arm stops, s
servo_stop_s: 0.2             # a servo stop decelerates the command from the measured joints and velocities to rest over this long, s
stop_damping_s: 1.0           # ... and for this long from its start moves the command against the links' ringing, s
stop_damping_gain_s: 0.1      # ... by this much per rad/s of measured joint velocity above the planned deceleration, s
max_linear_speed_mps: 0.08    # camera_twist saturation, m/s
max_angular_speed_radps: 0.4  # camera_twist saturation, rad/s
max_goal_lead_m: 0.03         # an integrated twist goal leads the measured gripper by at most this, m
state_timeout_s: 0.5          # joint or endpoint states older than this abort a move, s
start_state_wait_s: 10.0      # a MoveArm goal that arrives before fresh joint and endpoint states waits this long, s (wall)
# Hand-eye transform of the paper's camera on top of the TCP. In simulation the URDF carries it
# (robot_state_publisher); for the real robot set publish_hand_eye: true (harvest_baxter.launch does)
# and measure hand_eye_pose on your mount. The default equals urdf/baxter.urdf: 5 cm from the gripper
# axis, rotated -90 deg about z (the 2015 code's static transform).
publish_hand_eye: false
camera_frame: eih_camera_optical
hand_eye_pose: [-0.05, 0.0, 0.0, 0.0, 0.0, 0.7071068, -0.7071068]
