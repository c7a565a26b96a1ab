# @package _global_
# Fig. 7: an unforeseen static obstacle in the middle room, between the two doorway checkpoints.
# hnav run experiment=fig7_static_obstacle model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
defaults:
  - override /planner: cells
  - override /reacher: ekm
  - override /avoider: braitenberg
  - override /fusion: weighted

world: three_rooms_static_obstacle
fusion:
  beta: 0.7
horizon_ms: 120000
