# eyeinhand harvest and eyeinhand demo (src/eyeinhand/eval/harvest.py, src/eyeinhand/ros/harvest_runner.py).
cycle_timeout_s: 420.0         # wall-clock limit of one cycle (--timeout), s
master_timeout_s: 60.0         # wall clock for roslaunch's master to come up (with /use_sim_time), s
ready_timeout_s: 180.0         # then for the state machine to reach Ready, s
start_timeout_s: 30.0          # from the first 'start' request to the cycle's start event, s
recorder_timeout_s: 30.0       # --record: for rosbag record and the image throttle to subscribe, s
stop_grace_s: 6.0              # at the end of a run, or on SIGTERM/SIGINT: how long roslaunch, rosbag and every
                               # node get to exit after SIGINT before they are killed, s; at most 6, so that
                               # the whole stop (and the bench's, which waits 3 s longer) stays within 10 s
# --push-cm X adds this push of the target fruit to a per-run copy of the scene (a push_fruit event,
# config/scenes/README.md), the same for both strategies.
push:
  direction: [0.0, 1.0, 0.0]   # base frame (normalised): sideways, +y
  within_m: 0.20               # the push starts when the hand camera first comes this close to the fruit
                               # centre in the approach state (VisualServo / LookAndMove): both strategies
                               # have sensed the fruit by then (the scan views are ~0.33 m from it)
  delay_s: 0.0                 # and this many sim s later
  duration_s: 0.5              # the push is spread over this long, s
