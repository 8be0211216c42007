# eyeinhand bench: what the quantitative study runs (see src/eyeinhand/bench/).
micro:
  timeout_s: 900            # per micro-benchmark program under bench/, s
  quick_args:               # extra arguments of each bench/bench_NAME.py with --quick
    detection: [--repeats, 10]
    ibvs: [--calls, 500]
    sim: [--seconds, 5]
    services: [--calls, 200]
    slam: [--frames, 60]
    perception: [--quick]
slam:                       # bench/bench_slam.py, besides its default scan (every run, --quick too)
  sequences:                # extra kinematic scans: the default scan's path over `frames` frames at 20 Hz (its own 120 =
                            #   its motion; 60 = 2x, 40 = 3x the motion between frames), moved back along the optical
                            #   axis by back_m (m; negative = nearer than the 0.40 m home distance), in a test scene
    loc06_3x: {scene: config/scenes/paper/loc06_medium.yaml, frames: 40, back_m: 0.0}
    loc08_2x_near: {scene: config/scenes/paper/loc08_high.yaml, frames: 60, back_m: -0.10}
    loc09_2x_far: {scene: config/scenes/paper/loc09_low.yaml, frames: 60, back_m: 0.20}
    loc10_3x_near: {scene: config/scenes/paper/loc10_medium.yaml, frames: 40, back_m: -0.10}
  compare_rev: "19de093"   # git revision whose SLAM code the kinematic frame rate is compared with, in the same run
                            #   (slam.speedup_kinematic_vs_rev); "" = no comparison
harvest:
  scenes: config/scenes/paper/*.yaml   # the paper's 10 locations x 3 occlusion levels
  seeds: [1, 2, 3]          # full run: every scene with every seed (>= 90 trials)
  quick_seeds: [1]
  quick_scenes: 6           # --quick: this many scenes, spread over the set
  workers: 2                # trials in parallel (one roscore each); this machine has 2 cores
  trial_timeout_s: 300      # wall clock per trial, s; a timeout counts as a failure
  launch: reset             # reset: each worker runs its trials in one launch (eyeinhand harvest-series), the scene
                            #   and the state machine reset between them; fresh: a new ROS graph per trial
                            #   (eyeinhand harvest, the baseline). Trials of another strategy always run fresh.
  compare_launch: true      # also run the same trials the other way (fresh vs reset), reported side by side
                            #   (harvest.launch.*); false = only `launch`
displacement:
  scenes: config/scenes/paper/*medium*.yaml
  seeds: [0]                # full run: each scene once per strategy (20 trials), the push sizes spread over scenes
  quick_seeds: [1]
  quick_scenes: 2
  workers: 2
  trial_timeout_s: 300
  launch: reset             # as harvest.launch (the look-and-move trials run fresh: another transition table)
  push_cm: [2.0, 3.5, 5.0]  # fruit push during the approach, cm; scene k with seed s uses push_cm[(k + s) % 3]
cluster:                    # eyeinhand bench --scheduler ADDRESS (a Dask distributed scheduler)
  connect_timeout_s: 10     # wall clock to reach the scheduler, s
speed:                      # the approach speed trade-off: cycle time vs centring and overshoot
  scenes: config/scenes/paper/loc0[1-5]_medium.yaml   # training scenes only (loc06-loc10 are the test set)
  seeds: [1]                # full run: each scene once per speed (15 trials)
  quick_seeds: [1]
  quick_scenes: 2           # --quick: 2 scenes x 3 speeds = 6 trials
  workers: 2
  trial_timeout_s: 300
  launch: reset             # as harvest.launch (a reset sets each trial's approach speed)
  approach_max_speeds_mps: [0.03, 0.10, 0.15]  # --approach-max-speed of each variant, m/s, slowest first
                                               # (0.03 = forward_speed_mps: the paper's constant speed)
harvest_light:              # harvests under dim and colour-cast light: the default servo vs no target tracking
  set: dim_light            # config/scenes/sets/dim_light.yaml; its scene files go to the run's folder
  split: test               # tune on training, report test
  seeds: [1]                # harvest --seed (full run: 15 scenes x each variant)
  quick_seeds: [1]
  quick_scenes: 6           # --quick: 6 scenes spread over the split x each variant
  workers: 2
  trial_timeout_s: 600      # wall clock per trial, s, above the cycle's own 420 s (harvest.yaml) plus start and stop
  launch: reset             # as harvest.launch (a reset sets each trial's target tracking)
  variants:                 # name: extra `eyeinhand harvest` arguments of each run of a scene
    default: []             # today's defaults (config/*.yaml)
    baseline: [--no-target-tracking]    # the servo before target tracking (VisualServo takes the largest region)

views:                      # active perception (issue 15): the severe-occlusion set of config/scenes/occlusion/seeds.yaml,
                            # test and train seeds reported apart, each scene with its own seed
  strategies: [servo, mts, views]   # eyeinhand harvest --strategy: the fixed scan (paper), Move-To-See, the planner
  quick_scenes:             # --quick: the first this many scenes of each split and kind
    test: {view: 2, none: 1}
    train: {view: 1, none: 0}
  workers: 2
  trial_timeout_s: 900      # wall clock per trial, s (the planner's cycle runs lsd_slam too)
  cycle_timeout_s: 840      # eyeinhand harvest --timeout of each trial: the cycle's wall-clock limit, s

plant:                      # whole-plant sessions (issue 14): eyeinhand harvest-plant --seed N --visit 3
  scene: config/scenes/plant/plant.yaml   # its seeds.test are plant.*, its seeds.train plant.train.*
  visits: 3                 # visits per plant: 1 maps and harvests, 2 finds what ripened, 3 finds nothing new
  quick_test_seeds: 2       # --quick: the first 2 test seeds
  quick_train_seeds: 1      # --quick: and the first training seed
  workers: 2
  session_timeout_s: 600    # wall clock per session (each visit), s; a timeout counts as an incomplete session
