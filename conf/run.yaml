# hnav run: one navigation run through a world; writes trajectory.h5 and metrics.json in the run folder.
defaults:
  - base
  - sim: kinematic
  - robot: khepera
  - runtime: paper
  - planner: cells
  - reacher: classic
  - avoider: braitenberg
  - fusion: weighted
  - sensed_map: grid
  - recovery: escalating
  - _self_
  - experiment: null        # a scenario of §3.2, e.g. experiment=fig7_static_obstacle
  - navigation: null        # navigation=paper: no sensed map, no recovery, the paper's checkpoints
  - debug: null             # debug=smoke: CI-sized

task_name: run
seed: 0
horizon_ms: 120000        # the run times out after this much simulated time
start: null               # [x, y] or [x, y, heading_rad] to start from; null: the world's start
goal_m: null              # [x, y] to drive to; null: the world's goal
model: null               # a trained map (an ekm.h5, its run folder or a kept model's name) for reacher=ekm
model_trial: null         # which trial of the model file; null: the one with the lowest final E
