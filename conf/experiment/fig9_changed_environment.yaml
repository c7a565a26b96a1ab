# @package _global_
# Fig. 9: the lower doorway closes while the robot is on its way; the planner replans through the upper one.
# hnav run experiment=fig9_changed_environment model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
defaults:
  - override /planner: cells
  - override /reacher: ekm
  - override /avoider: braitenberg
  - override /fusion: weighted

world: three_rooms_changing
fusion:
  beta: 0.7
horizon_ms: 120000
