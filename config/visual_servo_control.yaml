# visual_servo_control_node: image-based visual servoing, v = -lambda L^+ (s - s*) (paper eq. 1, 7-9).
# One point feature (the fruit's centre of gravity), desired at the principal point (cx, cy) of the
# calibration received on camera_info. Intrinsics always come from camera_info, never from here.

# --- control law ---
backend: visp                  # visp (ViSP 3.5 vpServo via eyeinhand._visp) or numpy (same maths)
allow_backend_fallback: false  # true: use numpy when the ViSP extension cannot load (logged once); false: exit
gain: constant                 # constant (lambda) or adaptive (ViSP vpAdaptiveGain: lambda_zero ... slope_zero)
lambda: 0.3                    # constant gain, 1/s, (0, 1]; paper 3.3.4: 0.3
lambda_zero: 0.6               # adaptive gain at |L^+ e|_inf = 0, 1/s, (0, 1], > lambda_infinity
lambda_infinity: 0.3           # adaptive gain for large |L^+ e|_inf, 1/s, (0, 1]
slope_zero: 5.0                # adaptive gain slope at 0, > 0
interaction: current           # interaction matrix: current L(s, Z), desired L(s*, Z*) or mean of both
pinv_threshold: 1.0e-6         # singular values below this times the largest are ignored, [0, 1)

# --- depth Z of the feature ---
initial_depth_m: 0.40          # Z0 at initialisation, m; paper 3.3.4: 0.40 m (the scan distance)
min_depth_m: 0.05              # the estimate is clamped to [min_depth_m, max_depth_m], m
max_depth_m: 2.0
depth_timeout_s: 0.5           # a fruit_depth message older than this is ignored, s

# --- output ---
max_linear_speed_mps: 0.05     # saturation of |v| (whole twist scaled, direction kept), m/s, > 0
max_angular_speed_rps: 0.3     # saturation of |w|, rad/s, > 0
streaming: true                # subscribe features and publish ~camera_twist while a task runs
auto_initialize: false         # start a task as soon as a calibrated camera_info arrives
rate_hz: 20.0                  # streaming control rate, Hz (the camera's 20 frames/s)
feature_timeout_s: 0.25        # features older than this give a zero twist, s

# --- frames (REP 103) ---
base_frame: base               # fixed frame for the camera's travel (depth by odometry)
camera_frame: eih_camera_optical  # frame of the published twist and of fruit_depth
tf_timeout_s: 0.05             # timeout of each tf lookup, s

# --- `eyeinhand servo-check` (not read by the node) ---
servo_check:
  camera: {width: 640, height: 480, fx: 517.0, fy: 517.0, cx: 320.0, cy: 240.0}  # paper's camera, for --case
  lambda: 0.3                  # gain of --case and of the convergence runs, 1/s
  cases: 240                   # random backend-comparison cases (1-5 points, all interaction types)
  convergence_runs: 50         # random closed-loop starts per available backend
  seed: 4                      # random seed, for repeatable checks
  tolerance: 1.0e-9            # max |visp - numpy| allowed
  decay_rate_tolerance: 1.0e-3 # max |fitted decay rate / lambda - 1| allowed
  timing_calls: 2000           # control-law calls timed per backend
