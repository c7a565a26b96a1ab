# open_field: see docs/worlds.md for the format.
schema: hybridnav.world
schema_version: 1
name: open_field
description: >-
  Obstacle-free 4 m x 4 m arena for training the EKM target reacher (§3.1 of Low, Leow & Ang,
  2002).

bounds_m: {x_min: -2.0, y_min: -2.0, x_max: 2.0, y_max: 2.0}
ir_reflectance: 1.0
start: {xy_m: [0.0, 0.0], heading_rad: 0.0}
goal_m: [0.5, 0.0]
