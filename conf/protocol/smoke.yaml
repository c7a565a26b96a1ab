# A CI-sized protocol: 2 short trials (see paper.yaml for every key).
defaults:
  - paper
  - _self_

n_trials: 2
train_steps: 3000
test_interval_steps: 1000
test_targets: 20
