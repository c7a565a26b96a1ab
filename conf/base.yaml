# What every Hydra verb shares: where results go, how sweeps launch, the world. Each slot a
# verb composes is a folder of conf/: a slot's file holds `name:` (the plugin) and then
# exactly that plugin's parameters.
defaults:
  - _self_
  # -m sweeps run their jobs in parallel processes (hydra.launcher.n_jobs at once; default -1:
  # one per core); hydra/launcher=basic runs them one by one, submitit_slurm on a Slurm cluster
  - override hydra/launcher: joblib

world: three_rooms        # a name from worlds/ (see `hnav worlds list`) or a path to a world file
task_name: ???

paths:
  output_dir: ${hydra:runtime.output_dir}
  models_dir: ${oc.env:HNAV_MODELS_DIR,models}   # named models: hnav train name=NAME, then model=NAME

hydra:
  job:
    chdir: false
    name: ${task_name}
  # hnav claims the folder before Hydra starts (hybridnav.app.config.claim_output_folder),
  # adding -2, -3... to a name another run holds: two runs started in the same second get
  # a folder each
  run:
    dir: results/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: results/${task_name}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
