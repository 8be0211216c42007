# lsd_slam node and `eyeinhand slam-eval`: semi-dense direct SLAM (our Python LSD-SLAM).
# LSD-SLAM's own parameter names are kept; defaults are the values Barth et al. (2016) ran, except where a comment
# says "not in LSD-SLAM" or gives LSD-SLAM's value.

# --- SLAM core (eyeinhand.slam.system.SLAM_SPEC) ---
mode: monocular              # monocular (relative scale) | kinematic (poses from tf, metric depth)
width: 160                   # working resolution, px: 640x480 input is box-averaged to 160x120 so that
height: 120                  #   pose >= 10 Hz and keyframes >= 5 Hz on 2 shared cores (see bench/bench_slam.py)
minUseGrad: 9.0              # grey levels; pixels with a 3x3-max gradient below this get no depth
cameraPixelNoise: 5.0        # sigma_I, grey levels (variance = cameraPixelNoise^2)
KFUsageWeight: 19.0          # keyframe selection weight of lost point usage
KFDistWeight: 19.0           # keyframe selection weight of distance / mean depth
useSubpixelStereo: true
depthSmoothingFactor: 1.0    # regularisation distance-weight factor
shiftedWindows: kinematic    # never | kinematic | always: line stereo also tries the 5-sample descriptors ending at the pixel
                             #   (-4..0, 0..4); one replaces the centred match where both pass and it halves the SSD (less edge
                             #   fattening; not in LSD-SLAM); kinematic: in kinematic mode only
propagationMaxDiff: 5.0      # grey levels: a depth point warped into a new keyframe is kept if its grey differs by less than
                             #   sqrt(this^2 + (0.5 |grad|)^2) (LSD-SLAM: 40; 5 drops backdrop depth landing on leaves)
fillHoles: false             # LSD-SLAM's hole filling from 5x5 neighbours; off: filled guesses smear depth across outlines
edgeAwareFill: true          # with fillHoles: fill holes only from 5x5 neighbours of similar grey (<= 12) agreeing within 25 % (not in LSD-SLAM)
publishFilter: always        # never | kinematic | always: keyframe messages carry only well-observed pixels (not in LSD-SLAM):
publishMinSupport: 6         #   at least this many more consistent than failed line-stereo observations of the hypothesis
publishMaxRelStd: 0.08       #   and inverse-depth std <= this fraction of the inverse depth (0 = test off)
publishEdgeRatio: 1.1        #   and the regularised inverse depths within publishEdgeRadius px span at most this ratio (0 = test
publishEdgeRadius: 2         #   off): drops the edge-fattened pixels beside occluding outlines; the pixels are marked so
                             #   slam_bridge skips its near-support test on them (the neighbours it needs are withheld)
trackingMinLevel: 0          # finest pyramid level tracked (0 = working resolution; LSD's 1 at 640x480)
trackingMaxLevel: 2          # coarsest pyramid level tracked: 40x30 px at 160x120, as LSD-SLAM's level 4 at 640x480
trackingEdgeRatio: 1.25      # tracking leaves out keyframe points whose 3x3 inverse depths span more than this ratio
trackingEdgeRadius: 1        #   (radius of that window, px): occluding outlines bias the pose (ratio 0 = off, as LSD-SLAM)
kinematic_refine: false      # kinematic mode: refine the tf pose photometrically (seeded by kinematics)
kinematic_refine_max_m: 0.005  # largest accepted refinement of the camera position, m
kinematic_initial_depth_m: 0.4 # depth unit of the first kinematic keyframe, m (rescaled at each keyframe)
monocularInit: two_view      # two_view | random: how a monocular map starts (LSD-SLAM: random inverse depth). two_view
                             #   solves the first frames' motion from tracked corners (essential matrix, bundle adjustment;
                             #   eyeinhand.slam.bootstrap) and maps the first keyframe with it; no pose until then
initMinFlowPx: 30.0          # two_view: solve once the median corner has moved this far, px of the input image
initMaxFrames: 60            # two_view: frames without a solution before falling back to the random start
lost_reinit_frames: 10       # consecutive lost frames before the map is re-initialised from the current frame
seed: 0                      # random-initialisation seed

# --- node only (eyeinhand.ros.lsd_slam) ---
world_frame: base            # frame of /lsd_slam/pose in kinematic mode (monocular: the first keyframe's frame)
camera_frame: eih_camera_optical
tf_timeout_s: 0.05           # wait for the camera pose at the image stamp, s
keyframe_rate_hz: 10.0       # at most this many current-keyframe updates on /lsd_slam/keyframes per second of ROS time, Hz
stats_period_s: 10.0         # period of the "images processed, dropped" log line, s of ROS time (sim time under /use_sim_time)
