# @package _global_
# A CI-sized leaderboard: tiny budgets and few episodes; checks the pipeline, not the numbers.
protocol: smoke
out_dir: results/compare_smoke
task_settings:
  reaching: {episodes: 1, targets: 5}
  scenarios: {episodes: 1, worlds: [three_rooms, three_rooms_changing]}
  suite: {episodes: 1, worlds: [floorplans_ci], first: 0, count: 2}
controllers:
  ppo_1s_100k: {steps: 256}
  ppo_1s_10k: {steps: 128}
  ppo_128ms_800k: {steps: 256}
  ppo_128ms_80k: {steps: 128}
  sac_1s_100k: {steps: 256}
  sac_128ms_80k: {steps: 128}
  ppo_nav_200k: {steps: 256}
rl:
  ppo: {n_steps: 128, batch_size: 64}
