# open_field_large: see docs/worlds.md for the format.
schema: hybridnav.world
schema_version: 1
name: open_field_large
description: >-
  Obstacle-free 100 m x 100 m arena: where to train the EKM from scratch on a physics backend
  (hnav train sim=pybullet world=open_field_large). An untrained map wanders up to about 13 m
  from the origin. A physical robot pressed against a wall with both tyres slipping cannot
  turn away, so in the 4 m open_field it can stay pinned and the map learns nothing.

bounds_m: {x_min: -50.0, y_min: -50.0, x_max: 50.0, y_max: 50.0}
ir_reflectance: 1.0
start: {xy_m: [0.0, 0.0], heading_rad: 0.0}
goal_m: [0.5, 0.0]
