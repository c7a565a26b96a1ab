# @package _global_
# The three rooms with nothing unforeseen: the plan's three checkpoints (two doorways, the goal).
# hnav run experiment=plain_three_rooms model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
defaults:
  - override /planner: cells
  - override /reacher: ekm
  - override /avoider: braitenberg
  - override /fusion: weighted

world: three_rooms
fusion:
  beta: 0.7
horizon_ms: 120000
