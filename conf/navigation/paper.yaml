# @package _global_
# The paper's navigation (§2): the planner knows only what it is told (no sensed map), nothing
# steps in when the robot stalls (no recovery), and checkpoints sit where the cell decomposition
# puts them (no clearance margin, no doorway approach, portal midpoints) and count as reached
# within 2 cm. hnav run navigation=paper ...
defaults:
  - override /sensed_map: none
  - override /recovery: none

planner:
  checkpoint_margin_m: 0.0
  doorway_approach_m: 0.0
  portal_points: midpoint
runtime:
  checkpoint_tolerance_m: 0.02
