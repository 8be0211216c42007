# Crop profile: red tomato (round, 6-7 cm). CIELab a window fitted by `eyeinhand calibrate-detector` to
# the simulator's fruit masks on the training scenes (paper locations 01-05, a round fruit of 6.5 cm,
# colour 0.70 0.10 0.05). --params file (shape of config/fruit_detection.yaml).
detector: cielab_blob
detectors:
  cielab_blob:
    a_min: 8.3                # CIELab a of eq. (2)-(6), inclusive
    a_max: 65.3
    opening_diameter_px: 5    # px
    smoothing_px: 3           # px
    colour_constancy: white_patch
    white_patch_percentile: 99.0
    max_gain: 4.0
    # fruit size limits: a 6 cm tomato 0.6 m away spans 50 px, so under 30 px area or 8 px width is no
    # tomato; a truss stem is longer than 8x its width
    min_region_px: 30         # px
    min_width_px: 8.0         # px
    max_elongation: 8.0
