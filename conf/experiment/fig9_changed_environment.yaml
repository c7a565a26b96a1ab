# @package _global_
# Fig. 9: the lower doorway closes while the robot is on its way; the planner replans through the upper one.
# hnav run experiment=fig9_changed_environment model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
# Only what differs from conf/run.yaml: the world, and the trained map as the reacher.
defaults:
  - override /reacher: ekm

world: three_rooms_changing
