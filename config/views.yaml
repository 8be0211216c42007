# Active perception (issue 15): the states PlanView (next-best-view planner on an occupancy grid,
# config/transitions_views.yaml) and MoveToSee (3D-Move-To-See style baseline, config/transitions_mts.yaml),
# src/eyeinhand/harvest/views.py and src/eyeinhand/viewplan/. Units in the comments.
# Where the fruit is expected when no view has seen it: the region of interest (ROI), a sphere around the
# point roi_front_m in front of the stem (towards the home camera) at the home camera's height.
roi_front_m: 0.065                 # m
roi_radius_m: 0.12                 # m
# The occupancy grid: a cube around the ROI centre.
grid_size_m: 0.8                   # edge, m
grid_resolution_m: 0.01            # cell edge, m
grid_max_range_m: 1.0              # depths beyond this carve free space up to it and hit nothing, m
grid_stride_px: 1                  # every this-th pixel of a depth frame is integrated
# Candidate views: camera distance from the target (fruit hypothesis, else ROI centre) and offsets from the
# straight-on approach (the ROI centre's horizontal direction to the home camera): azimuth about z,
# elevation > 0 from above (looking down), < 0 from below.
view_distances_m: [0.30]           # m
view_azimuths_deg: [-75, -60, -45, -30, -15, 0, 15, 30, 45, 60, 75]   # deg
view_elevations_deg: [-45, -30, -15, 0, 15, 30, 45, 60]             # deg
unknown_decay_m: 0.15              # a ray through this much unknown space counts 1/e of a clear one, m
motion_cost_per_m: 0.2             # score = expected gain (fraction of targets seen) - this x camera travel, 1/m
min_gain: 0.05                     # planning stops when the best view's expected gain is below this
max_views: 6                       # views the planner (or MoveToSee) may visit per cycle
max_time_s: 30.0                   # hard time limit of PlanView / MoveToSee (sim clock), s: a move still under way
                                   # at it is stopped, a look cut short, and PlanView starts no view whose estimated
                                   # time does not fit in what is left
unseen_time_s: 13.0                # while neither the scan nor a view has seen the fruit, PlanView starts no view
                                   # whose estimated time ends after this (and MoveToSee no probe after it), s: a
                                   # scene no reachable view sees into ends soon, with the reason
# PlanView's estimate of a view's time (from planning it to the map update after looking, fitted to views of the
# training scenes): move_s_per_m x camera travel + move_s_per_rad x camera turn + view_overhead_s.
move_s_per_m: 7.3                  # s/m
move_s_per_rad: 6.1                # s/rad
view_overhead_s: 1.3               # s
stem_clearance_m: 0.05             # candidate cameras and their approach lines keep this from the stem axis
                                   # (plus stem_radius_m), m
stem_radius_m: 0.008               # m
revisit_spacing_m: 0.05            # candidates this near a camera already visited are skipped, m
revisit_angle_deg: 20.0            # until a view sees the fruit (a glimpse under min_seen_px does not count),
                                   # candidates whose direction from the target lies within this of a camera that
                                   # looked (the scan's waypoints, the views taken) are skipped: a leaf close in
                                   # front of the fruit hides it from them too, deg
surface_points: 200                # points on the fruit hypothesis scored for visibility
roi_targets: 200                   # unknown ROI cells scored for visibility (evenly subsampled)
# What counts as seen: the detector's fruit area at a view.
good_area_px: 2500                 # seen well enough to hand the view to VisualServo at once, px
min_seen_px: 1500                  # the least area of a view handed to VisualServo (about 8% of the fruit at 0.3 m);
                                   # less is a glimpse: it places the planner's fruit hypothesis, counts as unseen for
                                   # unseen_time_s and is not servoed from, px
look_s: 1.0                        # at each view, take the features and depth frames of this long, s
map_timeout_s: 3.0                 # no depth frame this long (at the start or after a view) = no map, s
fruit_moved_m: 0.04                # the fruit estimate moving more than this between views = the fruit moved, m
# MoveToSee: finite-difference gradient ascent of the fruit area over the view's azimuth and elevation.
mts_step_deg: 15.0                 # deg
mts_min_improvement_px: 50.0       # a step must add at least this much fruit area, px
# application_control_node (ROS) only: the depth frames it keeps from lsd_slam/keyframes, and how near in time
# the features must be whose fruit box marks a keyframe's fruit pixels.
depth_frames_kept: 200             # frames
features_kept: 100                 # feature messages (5 s at 20 Hz)
keyframe_feature_gap_s: 0.1        # s
