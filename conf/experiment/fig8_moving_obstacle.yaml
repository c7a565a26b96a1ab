# @package _global_
# Fig. 8: another robot circling anticlockwise in the middle room, unknown to the planner.
# hnav run experiment=fig8_moving_obstacle model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
defaults:
  - override /planner: cells
  - override /reacher: ekm
  - override /avoider: braitenberg
  - override /fusion: weighted

world: three_rooms_moving_obstacle
fusion:
  beta: 0.7
horizon_ms: 120000
