# hnav eval: the §3.1 test of a trained model (and of the oracles); writes metrics.json.
defaults:
  - base
  - protocol: paper
  - override reacher: ekm
  - override avoider: none
  - _self_

task_name: eval
world: open_field
fusion:
  beta: 1.0                 # no avoider in the §3.1 test: c = c_p
model: ???                  # the ekm.h5 to evaluate
