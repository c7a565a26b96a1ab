# hnav run: one navigation run through a world; writes trajectory.h5 and metrics.json in the run folder.
defaults:
  - base
  - _self_
  - experiment: null        # a scenario of §3.2, e.g. experiment=fig7_static_obstacle
  - debug: null             # debug=smoke: CI-sized

task_name: run
horizon_ms: 120000        # the run times out after this much simulated time
model: null               # a trained ekm.h5 (hnav train) for reacher=ekm
