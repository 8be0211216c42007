# Crop profile: green (unripe) sweet pepper. HSV ranges fitted by `eyeinhand calibrate-detector` to the
# simulator's fruit masks on the training scenes (paper locations 01-05, fruit colour 0.22 0.45 0.04).
# Colour alone barely separates a green fruit from green leaves; the shading prior and a tighter elongation
# limit (chosen on the same training scenes) refuse the flat leaf blades: see README "Perception" for what
# this profile reaches. --params file (shape of config/fruit_detection.yaml).
detector: hsv_range
detectors:
  hsv_range:
    hue_min_deg: 36.0         # deg
    hue_max_deg: 180.0        # deg
    saturation_min: 0.79
    saturation_max: 1.0
    value_min: 0.235
    value_max: 1.0
    opening_diameter_px: 5    # px
    smoothing_px: 3           # px
    colour_constancy: white_patch
    white_patch_percentile: 99.0
    max_gain: 4.0
    # fruit size limits as for the red pepper (8-10 cm fruit, 0.1-0.6 m away)
    min_region_px: 50         # px
    min_width_px: 10.0        # px
    # green fruit from green leaves: a leaf blade seen whole is longer than 4x its width, and flat and
    # evenly lit (brightness std / mean under 0.11), a fruit is curved: shaded, with a highlight
    max_elongation: 4.0
    min_shading: 0.11
