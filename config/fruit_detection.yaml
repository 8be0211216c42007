# fruit_detection_node and `eyeinhand detect --params FILE.yaml` (paper section 3.3.3).
# A --params file / the node's private parameters have the same shape and may give only what they
# change: top-level keys replace these, `detectors.<name>` entries are merged key by key.

# Which detector runs: a registered name (cielab_blob, hsv_range, hsi_range) or a plug-in
# "package.module:factory" (called with the mapping under detectors."package.module:factory").
detector: cielab_blob

# Node only: publish the ~segmentation overlay (Fig. 6/9 style) in streaming mode.
publish_segmentation: true

# Every fruit region for the world model (node: ~detections; eyeinhand.detection.regions), each with a
# ripeness class. A class runs the pipeline of a detector below (colour rule, smoothing, colour
# constancy, opening, min_region_px, shape priors) with `params` merged over that detector's entry.
# min_solidity: regions with a smaller area / convex hull area are refused, [0, 1]; 0 = off.
# split_touching: a region of touching fruits is split at the peaks of its distance transform (inscribed
# circles of at least split_min_radius_fraction of the largest one's radius, [0.05, 1]) and the shape priors
# judge each part. A pixel belongs to the first class in this order whose colour rule it meets. ~features
# (the servo's largest ripe region) comes from `detector` above and is not affected by these classes.
ripeness_classes:
  - name: ripe                # red sweet pepper: the paper's CIELab rule, as the servo's detector
    detector: cielab_blob
    min_solidity: 0.0         # a ripe fruit behind a leaf is not convex; keep it
    split_touching: true
    split_min_radius_fraction: 0.35
  - name: yellow              # yellow cultivars: hue 40-75 deg (hsv_range's defaults below)
    detector: hsv_range
    params:
      min_region_px: 400      # px: not the yellowish specks where stem and peduncles meet
    min_solidity: 0.0
    split_touching: true
    split_min_radius_fraction: 0.35
  - name: unripe              # green fruit: green hue, and round, convex and shaded, unlike a leaf blade
    detector: hsv_range
    params:
      hue_min_deg: 75.0       # deg
      hue_max_deg: 150.0      # deg
      saturation_min: 0.5     # [0, 1]
      value_min: 0.15         # [0, 1]
      opening_diameter_px: 9  # px: cuts the thin links to touching leaves and peduncles
      max_elongation: 1.8     # a fruit's equivalent ellipse is about round
      min_region_px: 400      # px
      min_shading: 0.10       # brightness std / mean: a curved fruit is shaded, a leaf blade seen face-on is flat
    min_solidity: 0.85
    split_touching: true
    split_min_radius_fraction: 0.35

# Stems and peduncles (eyeinhand.detection.stems; node: in ~detections): the thin parts of each class's
# colour mask (what an opening with a max_width_px disc removes) that are long, elongated and straight.
stems:
  classes:                    # a class: the colour rule and colour constancy of a detector below, with params
    - name: brown             # the wooden stem
      detector: hsv_range
      params: {hue_min_deg: 15.0, hue_max_deg: 40.0, saturation_min: 0.3, saturation_max: 0.85, value_min: 0.25}
    - name: green             # peduncles (and a green stem)
      detector: hsv_range
      params: {hue_min_deg: 75.0, hue_max_deg: 150.0, saturation_min: 0.5, value_min: 0.12}
  max_width_px: 41            # stems are narrower than this in the image, px (odd)
  min_length_px: 30.0         # px
  min_elongation: 4.0         # length / mean width
  min_fill: 0.6               # area / minimum-area rectangle area, [0, 1] (a straight bar fills it)

# Node only: ~detections are computed at most this often (on the newest image), Hz.
detections_max_rate_hz: 5.0

detectors:
  # The paper's pipeline: RGB -> CIELab by eq. (2)-(6) (no gamma, no white point), a in [a_min, a_max],
  # opening with a round element, largest region; before it a 3x3 box smoothing and white-patch colour
  # constancy, and shape priors that refuse stem-like and thin regions (the paper's own pipeline is
  # smoothing_px 1, colour_constancy none, max_elongation 0, min_width_px 0, min_region_px 1). Chosen
  # on bench/bench_perception.py's training scenes (paper locations 01-05), see README "Perception".
  cielab_blob:
    a_min: 25.0               # lower bound of the a channel, inclusive; range [-200, 200]
    a_max: 70.0               # upper bound of the a channel, inclusive; range [-200, 200]
    opening_diameter_px: 5    # diameter of the round opening element, px; [1, 51] (1 = no opening)
    min_region_px: 50         # ignore regions smaller than this after the opening, px; >= 1
    smoothing_px: 3           # box filter over the image before the colour rule (sensor noise), px, odd; 1 = off
    colour_constancy: white_patch  # none, grey_world or white_patch: per-channel gains before segmentation
    white_patch_percentile: 99.0  # white_patch: this percentile of each channel is taken as white, %; [50, 100]
    max_gain: 4.0             # colour constancy gains are clamped to [1/max_gain, max_gain]; [1, 16]
    max_elongation: 8.0       # refuse regions whose equivalent ellipse is longer than this ratio; 0 = off
    min_width_px: 10.0        # refuse regions whose equivalent-ellipse minor axis is narrower, px; 0 = off
    min_shading: 0.0          # refuse regions whose brightness std / mean (brightest channel) is smaller; 0 = off

  # Hexcone HSV ranges. Defaults pick a yellow fruit; a red one is hue_min_deg 340, hue_max_deg 20 (wraps).
  hsv_range:
    hue_min_deg: 40.0         # deg in [0, 360]; min > max wraps through 0
    hue_max_deg: 75.0         # deg in [0, 360], inclusive
    saturation_min: 0.45      # [0, 1]
    saturation_max: 1.0       # [0, 1]
    value_min: 0.25           # [0, 1]
    value_max: 1.0            # [0, 1]
    opening_diameter_px: 5
    min_region_px: 50
    smoothing_px: 3           # box filter over the image before the colour rule (sensor noise), px, odd; 1 = off
    colour_constancy: white_patch  # none, grey_world or white_patch: per-channel gains before segmentation
    white_patch_percentile: 99.0  # white_patch: this percentile of each channel is taken as white, %; [50, 100]
    max_gain: 4.0             # colour constancy gains are clamped to [1/max_gain, max_gain]; [1, 16]
    max_elongation: 8.0       # refuse regions whose equivalent ellipse is longer than this ratio; 0 = off
    min_width_px: 10.0        # refuse regions whose equivalent-ellipse minor axis is narrower, px; 0 = off
    min_shading: 0.0          # refuse regions whose brightness std / mean (brightest channel) is smaller; 0 = off

  # HSI ranges (the paper: "for other use cases or colours ... the HSI colourspace might be more suitable").
  hsi_range:
    hue_min_deg: 40.0         # deg in [0, 360]; min > max wraps through 0
    hue_max_deg: 75.0
    saturation_min: 0.4       # HSI saturation 1 - min/I, [0, 1]
    saturation_max: 1.0
    intensity_min: 0.12       # (R + G + B) / 3, [0, 1]
    intensity_max: 1.0
    opening_diameter_px: 5
    min_region_px: 50
    smoothing_px: 3           # box filter over the image before the colour rule (sensor noise), px, odd; 1 = off
    colour_constancy: white_patch  # none, grey_world or white_patch: per-channel gains before segmentation
    white_patch_percentile: 99.0  # white_patch: this percentile of each channel is taken as white, %; [50, 100]
    max_gain: 4.0             # colour constancy gains are clamped to [1/max_gain, max_gain]; [1, 16]
    max_elongation: 8.0       # refuse regions whose equivalent ellipse is longer than this ratio; 0 = off
    min_width_px: 10.0        # refuse regions whose equivalent-ellipse minor axis is narrower, px; 0 = off
    min_shading: 0.0          # refuse regions whose brightness std / mean (brightest channel) is smaller; 0 = off
