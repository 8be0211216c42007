# The default plant with crop displacement: the fruit is pushed 4 cm sideways (and 1 cm up) over 0.5 s,
# 3 s after the application enters VisualServo (the paper moved the fruit by hand).
# Otherwise identical to default.yaml:
# The red target fruit hangs 0.40 m in front of the home pose below (gripper facing +x), just out
# of the arm's reach (the gripper reaches x = 1.06 at y = -0.5, z = 0.2; the fruit is at x = 1.10).
name: push
description: default plant; the target fruit is pushed during the servo approach
seed: 1
plant:
  position: [1.17, -0.50, -0.92]     # stem foot on the floor, base frame, m
  stem_height_m: 1.75
  stem_radius_m: 0.008
fruits:
  - position: [1.10, -0.50, 0.20]    # centre, base frame, m
    diameter_m: 0.09
    height_m: 0.095
    target: true
  - position: [1.21, -0.43, 0.45]
    diameter_m: 0.08
    kind: green
leaves:
  count: 14
  height_range_m: [0.75, 1.65]       # above the stem foot
  occluders:
    - {fruit: 0, bearing_deg: 222, elevation_deg: 0, distance_m: 0.08}
lighting:
  direction: [-0.6, -0.3, 1.0]
  ambient: 0.55
  diffuse: 0.55
  jitter: 0.05
camera:
  noise_std: 0.01
  exposure_ms: 50.0
robot_home: [0.70, -0.50, 0.20, 0.0, 0.7071068, 0.0, 0.7071068]
events:
  - {type: push_fruit, fruit: 0, offset_m: [0.0, 0.04, 0.01], after_state: VisualServo, delay_s: 3.0, duration_s: 0.5}
