# harvest_plant.test: a plant with two ripe fruits side by side in front of the stem, both within the
# arm's reach, and an unripe one above them.
name: two_fruit_plant
seed: 3
plant:
  position: [1.16, -0.50, -0.92]
  stem_height_m: 1.75
fruits:
  - position: [1.08, -0.545, 0.24]
    diameter_m: 0.085
    target: true
  - position: [1.08, -0.445, 0.24]
    diameter_m: 0.085
  - position: [1.09, -0.50, 0.37]
    diameter_m: 0.08
    kind: green
leaves:
  count: 10
  height_range_m: [0.80, 1.65]
camera:
  noise_std: 0.01
robot_home: [0.72, -0.50, 0.25, 0.0, 0.7071068, 0.0, 0.7071068]
