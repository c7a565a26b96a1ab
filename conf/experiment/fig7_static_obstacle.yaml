# @package _global_
# Fig. 7: an unforeseen static obstacle in the middle room, between the two doorway checkpoints.
# hnav run experiment=fig7_static_obstacle model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
# Only what differs from conf/run.yaml: the world, and the trained map as the reacher.
defaults:
  - override /reacher: ekm

world: three_rooms_static_obstacle
