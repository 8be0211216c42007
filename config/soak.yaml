# make soak (bench/soak.py): many cycles in one launch, then back-to-back `eyeinhand harvest` runs,
# watching every node for leaks (issue 18). Not part of `make test`: the full soak takes hours.
cycles: 100               # cycles in one harvest_sim.launch
runs: 30                  # back-to-back `eyeinhand harvest --json` runs
warmup_cycles: 5          # a node's memory, files and threads are compared from this cycle on (caches fill first)
window: 5                 # the median of this many samples at each end is compared
growth_limit: 0.05        # a node grows "flat" when its last window's median is within this fraction of its first's
cycle_timeout_s: 900.0    # wall clock per cycle in the launch (a longer one is a stuck state; a loaded machine is slow), s
run_timeout_s: 420.0      # wall clock per `eyeinhand harvest` run (its --timeout), s
sample_period_s: 1.0      # during a run, the run's processes are sampled this often (their peak memory and files), s
