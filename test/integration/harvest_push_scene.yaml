# Test scene of harvest_push.test: config/scenes/default.yaml plus a push of the target fruit during the approach.
name: harvest_push
description: default scene; the fruit is pushed 4 cm sideways and 2 cm up during the
  visual servo approach
seed: 1
plant:
  position:
  - 1.17
  - -0.5
  - -0.92
  stem_height_m: 1.75
  stem_radius_m: 0.008
fruits:
- position:
  - 1.1
  - -0.5
  - 0.2
  diameter_m: 0.09
  height_m: 0.095
  target: true
- position:
  - 1.21
  - -0.43
  - 0.45
  diameter_m: 0.08
  kind: green
leaves:
  count: 14
  height_range_m:
  - 0.75
  - 1.65
  occluders:
  - fruit: 0
    bearing_deg: 150
    elevation_deg: 5
    distance_m: 0.08
lighting:
  direction:
  - -0.6
  - -0.3
  - 1.0
  ambient: 0.55
  diffuse: 0.55
  jitter: 0.05
camera:
  noise_std: 0.01
  exposure_ms: 50.0
robot_home:
- 0.7
- -0.5
- 0.2
- 0.0
- 0.7071068
- 0.0
- 0.7071068
events:
- type: push_fruit
  fruit: 0
  offset_m:
  - 0.0
  - 0.04
  - 0.02
  after_state: VisualServo
  delay_s: 8.0
  duration_s: 0.5
