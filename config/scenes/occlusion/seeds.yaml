# The severe-occlusion scene set (config/scenes/README.md, `python -m eyeinhand.sim.occlusion`): the seeds
# of each split and kind. view: a reachable view sees the fruit; none: no reachable view does.
# Tune on train only; the bench reports test and train separately.
train:
  view: [1, 2, 3, 4, 5, 6, 7, 8]
  none: [51, 52]
test:
  view: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110]
  none: [151, 152, 153]
