# A whole plant for the plant session (issue 14): its fruits come from the seed (generate, below;
# config/scenes/README.md), so one file gives a plant per seed. `eyeinhand harvest-plant --scene
# config/scenes/plant/plant.yaml --seed N`; the training and test seeds are under seeds.
name: plant
description: a seeded plant with 3-8 ripe and unripe fruits, clusters, a fruit behind the stem, ripening by visit 2
seed: 1
seeds:                               # tune on the training seeds only; `make bench` reports the test seeds (plant.*)
  train: [1, 2, 3, 4, 5, 6]
  test: [101, 102, 103, 104, 105, 106]
plant:
  position: [1.16, -0.50, -0.92]     # stem foot on the floor, base frame, m
  stem_height_m: 1.75
  stem_radius_m: 0.008
generate:
  count: [3, 8]                      # fruits per plant
  ripe_fraction: 0.6
  cluster_probability: 0.35          # a placement is a cluster of 2-3 touching fruits
  behind_stem_probability: 0.3       # one fruit behind the stem (seen from the robot)
  ripen_probability: 0.5             # an unripe fruit is ripe at visit 2
  radius_range_m: [0.07, 0.11]       # fruit centre from the stem axis, m
  height_range_m: [0.14, 0.36]       # fruit centre heights in base, m
  azimuth_range_deg: [140, 220]      # around the stem, 180 = towards the robot, deg
  diameter_range_m: [0.075, 0.095]   # m
leaves:
  count: 12
  height_range_m: [0.75, 1.65]       # above the stem foot
lighting:
  direction: [-0.6, -0.3, 1.0]
  ambient: 0.55
  diffuse: 0.55
  jitter: 0.05
camera:
  noise_std: 0.01
  exposure_ms: 50.0
robot_home: [0.72, -0.50, 0.25, 0.0, 0.7071068, 0.0, 0.7071068]
