# eyeinhand bench: what the quantitative study runs (see src/eyeinhand/bench/).
micro:
  timeout_s: 900            # per micro-benchmark program under bench/, s
  quick_args:               # extra arguments of each bench/bench_NAME.py with --quick
    detection: [--repeats, 10]
    ibvs: [--calls, 500]
    sim: [--seconds, 5]
    slam: [--frames, 60]
    perception: [--quick]
harvest:
  scenes: config/scenes/paper/*.yaml   # the paper's 10 locations x 3 occlusion levels
  seeds: [1, 2, 3]          # full run: every scene with every seed (>= 90 trials)
  quick_seeds: [1]
  quick_scenes: 6           # --quick: this many scenes, spread over the set
  workers: 2                # trials in parallel (one roscore each); this machine has 2 cores
  trial_timeout_s: 300      # wall clock per trial, s; a timeout counts as a failure
displacement:
  scenes: config/scenes/paper/*medium*.yaml
  seeds: [0]                # full run: each scene once per strategy (20 trials), the push sizes spread over scenes
  quick_seeds: [1]
  quick_scenes: 2
  workers: 2
  trial_timeout_s: 300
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
  approach_max_speeds_mps: [0.03, 0.10, 0.15]  # --approach-max-speed of each variant, m/s, slowest first
                                               # (0.03 = forward_speed_mps: the paper's constant speed)
plant:                      # whole-plant sessions (issue 14): eyeinhand harvest-plant --seed N --visit 3
  scene: config/scenes/plant/plant.yaml   # its seeds.test are plant.*, its seeds.train plant.train.*
  visits: 3                 # visits per plant: 1 maps and harvests, 2 finds what ripened, 3 finds nothing new
  quick_test_seeds: 2       # --quick: the first 2 test seeds
  quick_train_seeds: 1      # --quick: and the first training seed
  workers: 2
  session_timeout_s: 600    # wall clock per session (each visit), s; a timeout counts as an incomplete session
