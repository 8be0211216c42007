# Crop profile: red (ripe) sweet pepper, the paper's crop. A --params file for `eyeinhand detect` and
# fruit_detection_node (`detection_params`), same shape as config/fruit_detection.yaml, whose
# cielab_blob defaults are this profile; written out so the profile does not change when they do.
detector: cielab_blob
detectors:
  cielab_blob:
    a_min: 25.0               # the paper's CIELab a window, eq. (2)-(6)
    a_max: 70.0
    opening_diameter_px: 5    # px
    smoothing_px: 3           # box filter against sensor noise, px
    colour_constancy: white_patch
    white_patch_percentile: 99.0
    max_gain: 4.0
    # fruit size limits: peppers of 8-10 cm seen from 0.1-0.6 m span 70 px and more, so a region of
    # under 50 px or narrower than 10 px is no pepper; a stem seen along its length is longer than 8x its width
    min_region_px: 50         # px
    min_width_px: 10.0        # px
    max_elongation: 8.0
