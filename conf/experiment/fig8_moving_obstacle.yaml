# @package _global_
# Fig. 8: another robot circling anticlockwise in the middle room, unknown to the planner.
# hnav run experiment=fig8_moving_obstacle model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
# Only what differs from conf/run.yaml: the world, and the trained map as the reacher.
defaults:
  - override /reacher: ekm

world: three_rooms_moving_obstacle
