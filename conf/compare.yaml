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
  ppo_100k: {name: rl, algorithm: ppo, train_env: hybridnav/Reaching-v1, steps: 100000}
  ppo_10k: {name: rl, algorithm: ppo, train_env: hybridnav/Reaching-v1, steps: 10000}
  sac_100k: {name: rl, algorithm: sac, train_env: hybridnav/Reaching-v1, steps: 100000}
  sac_10k: {name: rl, algorithm: sac, train_env: hybridnav/Reaching-v1, steps: 10000}
  ppo_nav: {name: rl, algorithm: ppo, train_env: hybridnav/ThreeRoomsRandom-v1, steps: 200000}

rl:                       # the RL library's settings (stable-baselines3); null keeps its default
  n_envs: 1
  ppo: {}
  sac: {}
