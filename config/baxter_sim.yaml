# baxter_sim: the pybullet Baxter shim (node baxter_sim and eyeinhand.sim.Simulator).
# Every key is declared with its unit and range in eyeinhand/sim/simulator.py (SPEC; the robot keys in
# eyeinhand/sim/commands.py).

# --- scene and pacing ---
scene: ""                       # scene YAML; "" = config/scenes/default.yaml; relative paths: from the package root
real_time_factor: 1.0           # pacing of sim time against wall time: 1.0 = real time, 0 = as fast as possible
step_s: 0.005                   # simulation step, s
renderer: auto                  # hand camera renderer: auto = pybullet's EGL plugin if it loads, else tiny;
                                # egl = pybullet's EGL plugin (OpenGL on Mesa, with its shadow pass); tiny =
                                # pybullet's CPU ER_TINY_RENDERER; gl = ours (eyeinhand.sim.render_gl: OpenGL
                                # via moderngl on headless EGL, pybullet's shading and geometry, no shadows)

# --- publishing (sim-time rates) ---
clock_rate_hz: 100.0            # /clock, Hz: every other step (every node receives it; none loops above 50 Hz)
joint_state_rate_hz: 100.0      # /robot/joint_states and /robot/limb/right/endpoint_state
robot_state_rate_hz: 20.0       # /robot/state and the gripper, head, digital IO and navigator states
ground_truth_rate_hz: 5.0       # /sim/ground_truth (evaluation only)
ground_truth_mask_step: 4       # px: the ground truth's visible fraction counts every 4th camera pixel across and
                                # down (a 160x120 mask for 640x480); 1 = every pixel

# --- robot ---
start_enabled: true             # the real robot boots disabled; publish true on /robot/set_super_enable to enable
command_timeout_s: 0.2          # s, 0.01-10: no joint_command for this long -> leave the mode and hold (Baxter: 0.2 s)
                                # the joint angles of that moment
speed_ratio: 0.3                # 0-1: POSITION mode speed as a fraction of the joint velocity limits (Baxter default)
position_gain: 10.0             # motor position servo gain, 1/s (deceleration near the target)
series_elastic: true            # spring/damper between motor and link (Baxter's SEAs)
# per joint, order right_s0 s1 e0 e1 w0 w1 w2: spring (1/s^2 = omega_n^2) and damper (1/s = 2 zeta omega_n)
sea_stiffness: [150.0, 150.0, 150.0, 150.0, 250.0, 250.0, 250.0]
sea_damping: [5.0, 5.0, 5.0, 5.0, 7.0, 7.0, 7.0]
# a hold (command timeout, disable) keeps the link angles: the motor is servoed at hold_gain to the held angles
# minus hold_damping_s x the link velocity, so the links come to rest instead of ringing (0 = no damping)
hold_gain: 20.0                 # 1/s
hold_damping_s: 0.1             # s (rad per rad/s)
initial_right_positions: [0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5]   # rad, Baxter's "untuck" pose
left_positions: [-0.08, -1.0, -1.19, 1.94, 0.67, 1.03, -0.5]          # rad, the left arm stays untucked
ik_position_tolerance_m: 0.001  # a valid IK solution is at most this far from the requested position
ik_orientation_tolerance_rad: 0.005
ik_fallback_seeds: 20           # extra deterministic seeds tried in SEED_AUTO after the user/current seeds
ik_budget_s: 0.2                # IK service: CPU time per pose, s; a pose not solved by then is RESULT_INVALID
                                # (poses outside the arm's reach are rejected at once, without solving)
ik_max_poses: 50                # IK service: poses solved per request, the later ones are answered RESULT_INVALID

# --- hand camera (the paper's DFK 72AUC02 with a 4.6 mm lens at 640x480) ---
camera_rate_hz: 20.0
camera_width: 640
camera_height: 480
camera_fx: 517.0                # px
camera_fy: 517.0                # px
camera_cx: 320.0                # px
camera_cy: 240.0                # px
camera_near_m: 0.02
camera_far_m: 6.0
camera_noise_std: 0.01          # additive Gaussian noise, fraction of full scale (a scene may override)
camera_exposure_ms: 50.0        # exposure (a scene may override); brightness scales with exposure/reference
camera_reference_exposure_ms: 50.0
camera_noise_seed: 1
# the harvest action (/sim/harvest): the fruit nearest the optical axis comes off the plant when its centre
# lies within harvest_max_lateral_m of the axis and its surface within harvest_max_distance_m of the camera
# (the cycle scorer's "reached": lateral error <= 10 mm, stop distance <= 60 mm)
harvest_max_lateral_m: 0.010    # m
harvest_max_distance_m: 0.060   # m

# --- node only ---
state_topic: /application_control_node/current_state   # eyeinhand/State; entering a state starts scene events
                                # and sets the camera's rate (camera_idle_states)
camera_idle_rate_hz: 2.0        # Hz (sim time): frames while the application waits in camera_idle_states
                                # (ColdBoot needs the detector's first features); 0 = none. In every other
                                # state, and before any state was heard, the camera runs at camera_rate_hz.
                                # Whatever the rate, a frame is rendered only while someone subscribes to
                                # the images (camera_info alone is still published)
camera_idle_states: [ColdBoot, Ready]
clock: wall                     # time base of the node: sim = its own clock, published on /clock, every stamp in
                                # sim time, paced by real_time_factor (needs /use_sim_time true; lets a cycle
                                # run slower or faster than real time); wall = paced to real time, stamps from
                                # the wall clock, no /clock (needs /use_sim_time false and real_time_factor
                                # 1.0), as a real Baxter: the SDK's start-up deadlines from rospy time hold.
                                # baxter_sim.launch sets it from its clock arg (default wall; harvest_sim.launch: sim)
