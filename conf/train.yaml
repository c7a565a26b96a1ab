# hnav train: the §3.1 training trials; writes ekm.h5 and metrics.json in the run folder.
defaults:
  - trials
  - reacher: ekm
  - _self_

task_name: train
init_model: null            # continue training this ekm.h5 or named model (its settings apply)
model_trial: null           # which trial of init_model; null: the one with the lowest final E
name: null                  # also keep the model as paths.models_dir/NAME, then use model=NAME
resume: null                # a train run folder: continue its killed trials from their checkpoints

# the §3.1 protocol drives the map in open space, where reversing toward a target behind is
# fastest however far it is; a navigation run (conf/reacher/ekm.yaml) reverses only near ones
reacher:
  mirror_max_distance_m: null
