# A second ripe fruit beside the target, the target partly behind a leaf (issue 16's target tracking):
# the paper's location 2 (loc02_low) plus a smaller red pepper 9 cm to the target's left (seen from the
# robot), 2 cm behind it, and a leaf 9 cm in front of the target, turned 35 deg to that side. From home
# the target is the largest red region; along the approach the leaf hides more of it while the second
# fruit stays in view, so at about 0.25 m the largest region jumps to the second fruit.
# bench/check_tracking.py config/scenes/decoy.yaml counts how often; eyeinhand harvest --scene it.
name: decoy
description: loc02_low with a second ripe fruit beside the target and a leaf partly in front of the target
seed: 200
plant:
  position: [1.0193, -0.957, -0.92]
  stem_height_m: 1.75
fruits:
- position: [0.9665, -0.9192, 0.25]
  diameter_m: 0.09
  height_m: 0.095
  target: true
- position: [1.0352, -0.8577, 0.25]   # the second ripe fruit, no peduncle
  diameter_m: 0.06
  peduncle: false
- position: [1.0606, -0.9251, 0.47]
  diameter_m: 0.075
  kind: green
leaves:
  count: 8
  height_range_m: [0.9, 1.7]
  occluders:
  - {fruit: 0, bearing_deg: 179.4, elevation_deg: 0.0, distance_m: 0.09, length_m: 0.16, width_m: 0.10}
lighting:
  direction: [-0.6, -0.3, 1.0]
  ambient: 0.55
  diffuse: 0.55
  jitter: 0.08
camera: {noise_std: 0.01, exposure_ms: 50.0}
robot_home: [0.6413, -0.6863, 0.25, 0.2162, 0.6732, -0.2162, 0.6732]
