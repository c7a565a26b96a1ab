# hnav run: one navigation run through a world; writes trajectory.h5 in the run folder.
defaults:
  - base
  - _self_
  - debug: null             # debug=smoke: CI-sized

task_name: run
horizon_ms: 120000        # the run times out after this much simulated time
