# slam_bridge node: LSD-SLAM keyframes -> one PointCloud2 in the robot's base frame, plus the fruit's depth.

# LSD-SLAM viewer point filter (KeyFrameDisplay)
scaledDepthVarTH: 0.01       # reject points with idepth_var * depth^4 above this (keyframe units, in which the mean depth is
                             #   1: the squared depth std relative to the keyframe's mean depth). LSD-SLAM's viewer: 0.001, which
                             #   keeps mostly the points nearer than the mean and the edge-fattened ones around their outlines
                             #   (both have the small variance of a near depth); the node's publish filter bounds each
                             #   point's own relative std
absDepthVarTH: 0.1           # reject points with idepth_var * depth^4 * scale^2 above this (absolute)
minNearSupport: 7            # of the 8 neighbours, at least this many with consistent inverse depth; not applied to pixels
                             #   the node's publishFilter kept (marked in the message; their unconfirmed neighbours are left out)
sparsifyFactor: 1            # keep one point in this many

cloud_frame: base            # frame of /slam_pointcloud
slam_frame: base             # frame the keyframe camToWorld poses are expressed in (kinematic: base)
max_points: 300000           # cap of the merged cloud (oldest keyframes are dropped first)
publish_rate_hz: 2.0         # cloud publishing rate
fruit_depth_min_points: 5    # kinematic-mode depth points inside the fruit mask needed for fruit_depth
metric: true                 # keyframes are metric (kinematic mode); fruit_depth needs it
camera_frame: eih_camera_optical  # optical frame of the images the fruit mask comes from
fruit_depth_rate_hz: 5.0     # fruit detection + depth lookup rate, Hz
tf_timeout_s: 0.05           # tf lookup timeout, s
ee_frame: right_gripper      # end-effector frame drawn as a path in ~markers
path_max_points: 2000        # points kept in the end-effector path
path_min_step_m: 0.002       # add a path point after this much motion, m
