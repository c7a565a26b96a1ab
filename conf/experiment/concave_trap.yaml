# @package _global_
# Beyond the paper: a U-shaped trap, open toward the robot, in the middle room. §4 names concave obstacles as a limit of one Braitenberg avoider.
# hnav run experiment=concave_trap model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
defaults:
  - override /planner: cells
  - override /reacher: ekm
  - override /avoider: braitenberg
  - override /fusion: weighted

world: three_rooms_u_trap
fusion:
  beta: 0.7
horizon_ms: 120000
