# @package _global_
# The three rooms with nothing unforeseen: the plan's three checkpoints (two doorways, the goal).
# hnav run experiment=plain_three_rooms model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
# Only what differs from conf/run.yaml: the world, and the trained map as the reacher.
defaults:
  - override /reacher: ekm

world: three_rooms
