# hnav compare: the leaderboard. Every controller below drives the same robot through the same
# envs (hybridnav.envs) on each task; writes out_dir/REPORT.md, results.json, runs.jsonl and
# compare.png. Every key is an override, e.g. hnav compare leaderboard=smoke out_dir=/tmp/lb.
defaults:
  - _self_
  - leaderboard: full     # the sizes: full (results/compare) or smoke (a CI-sized check)

task_name: compare
seed: 0
out_dir: results/compare
protocol: paper           # the conf/protocol option the EKMs train with
workers: 0                # processes for training and for the runs; 0: one per core
retrain: false            # train even where out_dir/models keeps a model or policy
run: null                 # a list of controller labels to run (null: all below)
tasks: [reaching, scenarios, suite]

# each row: a controller plugin (hybridnav.leaderboard.controllers) and its parameters
controllers:
  ekm_indirect: {name: ekm, mapping: indirect}
  ekm_direct: {name: ekm, mapping: direct}
  classic: {name: classic}
  oracle: {name: oracle}
  dwa: {name: dwa}
  # RL reachers, trained on the reaching env: at the EKM's period (1.024 s steps) and at the
  # avoidance period (128 ms steps), for one EKM trial's simulated time (28.4 h) and a tenth
  ppo_1s_100k: {name: rl, algorithm: ppo, train_env: hybridnav/Reaching-v1, steps: 100000}
  ppo_1s_10k: {name: rl, algorithm: ppo, train_env: hybridnav/Reaching-v1, steps: 10000}
  ppo_128ms_800k:
    name: rl
    algorithm: ppo
    train_env: hybridnav/Reaching-v1
    steps: 800000
    env_kwargs: {step_ms: 128, step_cap: 400}
  ppo_128ms_80k:
    name: rl
    algorithm: ppo
    train_env: hybridnav/Reaching-v1
    steps: 80000
    env_kwargs: {step_ms: 128, step_cap: 400}
  # SAC's default of one gradient step per env step runs at ~50 steps/s on one CPU core: its
  # rows take one step every 8 (the same experience, an eighth of the updates)
  sac_1s_100k:
    name: rl
    algorithm: sac
    train_env: hybridnav/Reaching-v1
    steps: 100000
    hyperparameters: {train_freq: 8, gradient_steps: 1}
  sac_128ms_80k:
    name: rl
    algorithm: sac
    train_env: hybridnav/Reaching-v1
    steps: 80000
    hyperparameters: {train_freq: 8, gradient_steps: 1}
    env_kwargs: {step_ms: 128, step_cap: 400}
  # PPO trained end to end on navigation (random start and goal in the three rooms): drives alone
  ppo_nav_200k: {name: rl, algorithm: ppo, train_env: hybridnav/ThreeRoomsRandom-v1, steps: 200000}

rl:                       # the RL library's settings (stable-baselines3); null keeps its default
  n_envs: 1
  ppo: {}
  sac: {}
