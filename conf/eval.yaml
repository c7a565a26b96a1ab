# hnav eval: the §3.1 test of a trained model (and of the oracles); writes metrics.json.
defaults:
  - base
  - protocol: paper
  - override reacher: ekm
  - _self_

task_name: eval
world: open_field
model: ???                  # the ekm.h5 to evaluate
