# hnav eval: the §3.1 test of a trained model's every trial (and of the oracles); writes metrics.json.
defaults:
  - trials
  - _self_

task_name: eval
model: ???                  # the ekm.h5 to evaluate, its run folder or a kept model's name
