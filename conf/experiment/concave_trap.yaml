# @package _global_
# Beyond the paper: a U-shaped trap, open toward the robot, in the middle room. §4 names concave obstacles as a limit of one Braitenberg avoider.
# hnav run experiment=concave_trap model=PATH (an ekm.h5 from hnav train); add reacher=classic to run
# it without a trained map.
# Only what differs from conf/run.yaml: the world, and the trained map as the reacher.
defaults:
  - override /reacher: ekm

world: three_rooms_u_trap
