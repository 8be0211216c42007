# Dim and colour-cast variants of the paper's scenes (issue 16), drawn from seeds by
# src/eyeinhand/sim/scene_sets.py: seed s of a split takes scene s mod N of the split's scenes (sorted) and
# cast (s + s // 3) mod 3 (of the 3 below, sorted by name), and draws its light level, exposure and sensor
# noise with numpy's default_rng(s). The variant
# is the scene with camera.colour_gains = cast x light level, camera.exposure_ms and camera.noise_std set.
# `python -m eyeinhand.sim.scene_sets dim_light SPLIT OUT_DIR` writes the split's scene files; the bench
# section harvest_light (config/bench.yaml) harvests the test split. Tune on training, report test.
training:
  scenes: ["paper/loc0[1-5]_*.yaml"]                   # locations 01-05, globs under config/scenes/
  seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
test:
  scenes: ["paper/loc0[6-9]_*.yaml", "paper/loc10_*.yaml"]  # locations 06-10
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115]
light_level: [0.4, 0.8]      # relative light level (1 = the paper scenes' light), drawn uniformly
casts:                       # per-channel gains (R, G, B) of the light's colour
  neutral: [1.0, 1.0, 1.0]
  warm: [1.25, 1.0, 0.7]
  cool: [0.8, 1.0, 1.25]
exposure_ms: [25.0, 50.0]    # camera exposure, drawn uniformly, ms (50 = as rendered)
noise_std: [0.01, 0.03]      # sensor noise, fraction of full scale, drawn uniformly
