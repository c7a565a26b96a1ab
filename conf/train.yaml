# hnav train: the §3.1 training trials; writes ekm.h5 and metrics.json in the run folder.
defaults:
  - base
  - protocol: paper
  - override reacher: ekm
  - override avoider: none
  - _self_

task_name: train
world: open_field           # obstacle-free: the paper trains there
fusion:
  beta: 1.0                 # no avoider while training: c = c_p
init_model: null            # continue training this ekm.h5 or named model (its settings apply)
name: null                  # also keep the model as paths.models_dir/NAME, then use model=NAME
resume: null                # a train run folder: continue its killed trials from their checkpoints
