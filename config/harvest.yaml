# eyeinhand harvest (src/eyeinhand/eval/harvest.py). --push-cm X adds this push of the target fruit to
# a per-run copy of the scene (a push_fruit event, config/scenes/README.md), the same for both strategies.
push:
  direction: [0.0, 1.0, 0.0]   # base frame (normalised): sideways, +y
  delay_s: 3.0                 # sim s after the approach state (VisualServo / LookAndMove) is entered
  duration_s: 0.5              # the push is spread over this long, s
