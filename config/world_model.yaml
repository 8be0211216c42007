# world model (src/eyeinhand/world/): fruit hypotheses in base fused from the detections of many views,
# kept per plant in an SQLite map file.

# the fusion, the ROS-free core's settings (eyeinhand.world.model.SPEC)
centre_sigma_px: 2.0             # noise of a region's centre in the image, px (standard deviation per axis)
centre_sigma_fraction: 0.1       # more centre noise per px of the region's equivalent radius (partial
                                 #   occlusion shifts the centre), dimensionless
depth_sigma_m: 0.005             # noise of a metric depth (kinematic SLAM's fruit depth), m
depth_sigma_fraction: 0.02       # more depth noise per m of depth, dimensionless
nominal_radius_m: 0.045          # fruit radius of the size-based depth (a fruit seen from one view only), m
size_depth_sigma_fraction: 0.3   # standard deviation of a size-based depth, as a fraction of that depth
min_ray_spread_deg: 5.0          # rays all within this angle of their mean direction do not triangulate, deg
association_gate: 4.0            # a detection's ray joins a hypothesis up to this Mahalanobis distance, sigma
merge_gate: 3.0                  # two hypotheses this close (Mahalanobis distance of their positions) merge, sigma
drop_after_misses: 3             # views in a row that should have seen a hypothesis and did not, before it is
                                 #   dropped (harvested ones are kept)
visibility_margin_px: 20.0       # a hypothesis should be seen when it projects at least this far inside the image, px
visibility_max_range_m: 1.0      # ... and lies at most this far in front of the camera, m
revisit_sigma_m: 0.01            # position standard deviation added to a stored fruit when its map is loaded for
                                 #   another visit (the plant may have grown or been touched), m
stem_gate_m: 0.02                # a stem detection (the plane through the camera and its image line) joins a mapped
                                 #   stem whose axis lies this close to the plane, m
stem_angle_gate_deg: 8.0         # ... and whose axis is within this angle of the plane, deg
stem_extent_margin_m: 0.1        # ... and where both ends of the image line meet the axis at most this far beyond
                                 #   the stem's ends (a stem is seen a piece at a time), m
border_margin_px: 2.0            # a region whose box comes this close to the image border is cut by it, px. Cut by
                                 #   one border, its circle is completed from the box (the border is a chord): a
                                 #   bearing, not a size; cut by more, it only keeps the fruit it fits seen (no
                                 #   position, no size, never a new hypothesis)
cut_min_visible: 0.4             # a region cut by one border is completed when it shows at least this fraction of its
                                 #   completed diameter away from the border (a thinner slice is a sighting only)
cut_centre_sigma_fraction: 0.2   # more centre noise of a completed region, per px of its completed radius
hidden_sigma_fraction: 1.0       # more centre noise of a region smaller than its fruit's projection (partly hidden by
                                 #   a leaf or a fruit in front), per unit of the missing angular radius
overlap_merge_fraction: 0.6      # two hypotheses, both located (confirm_max_sigma_m), whose centres are nearer than
                                 #   this fraction of the sum of their radii are one fruit and merge, dimensionless
# a hypothesis is a confirmed fruit (what a session plans with) when the map's evidence says so:
confirm_min_seen: 10             # seen in at least this many frames
confirm_radius_range_m: [0.02, 0.08]  # with a radius in [min, max], m
confirm_max_sigma_m: 0.03        # located to this position standard deviation (largest axis), m
plant_position_m: [1.17, -0.50]  # [x, y] of the plant's stem in base (launch arg plant_position), m
plant_radius_m: 0.25             # within this horizontal distance of the stem, m

# the world_model node's (eyeinhand.ros.world_model.NODE_SPEC)
plant_id: default                  # key of the plant in the map file
db_path: ~/.ros/eyeinhand/world_map.sqlite  # the SQLite map file (~ is the user's home); `eyeinhand map` reads it too
load_on_start: true                # start from the plant's stored map (a second visit), else from an empty one
base_frame: base                   # frame of the map, the markers and the map message
tf_timeout_s: 0.2                  # wait for base -> camera at a detection's stamp at most this long, s
update_rate_hz: 10.0               # rate at which queued detections are fused and the outputs published, Hz
queue_size: 30                     # detection messages kept for the next update (the oldest are dropped), messages
save_period_s: 5.0                 # the map is saved this often when it changed (status changes are saved at once), s
marker_alpha: 0.8                  # opacity of the fruit spheres, [0, 1]

# scoring a map against a scene's ground truth (eyeinhand.world.score.score_map; bench/bench_world.py)
score_gate_m: 0.05                 # a map fruit farther than this from a true fruit's centre is not that fruit, m
