# hnav plan: the planner's checkpoints from the world's start to its goal, printed (and drawn).
defaults:
  - base
  - robot: khepera          # the planners grow the solids by its radius
  - planner: cells
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

task_name: plan
start: null               # [x, y] or [x, y, heading_rad] to plan from; null: the world's start
goal_m: null              # [x, y] to plan to; null: the world's goal
draw: null                # an image (.png, .pdf, .svg) of the checkpoints over the world

hydra:
  output_subdir: null     # plan writes nothing but the image asked for
  run:
    dir: .
