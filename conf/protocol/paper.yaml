# The §3.1 protocol (hybridnav.trials.protocol.ProtocolSettings): 5 trials of 100,000
# steps of 1.024 s, a test every 10,000 steps with 50 random targets.
n_trials: 5
train_steps: 100000
test_interval_steps: 10000
train_disc_radius_m: 0.4          # training targets uniform over this disc around the origin
train_tolerance_m: 0.002            # a training target is reached within this; then the next
train_step_cap: 30                  # ... or given up after this many ticks
test_targets: 50
test_disc_radius_m: 0.5           # test targets uniform over this disc around the origin
test_step_cap: 50                   # a test target is given up after this many ticks
stop_rule: coast                    # coast: stop once the predicted rest point is within stop_radius_m; radius: once the robot is
stop_radius_m: 0.002
stop_speed_mps: 0.001               # stopped: both wheels slower than this
epsilons_m: [0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009, 0.01, 0.011, 0.012, 0.013, 0.014, 0.015, 0.016, 0.017, 0.018, 0.019, 0.02, 0.021, 0.022, 0.023, 0.024, 0.025]
workers: 0                          # trial processes; 0: one per core
oracle_grid: 15
chunk_steps: 4096
