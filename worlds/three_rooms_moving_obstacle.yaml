# three_rooms_moving_obstacle: see docs/worlds.md for the format.
schema: hybridnav.world
schema_version: 1
name: three_rooms_moving_obstacle
description: >-
  The three rooms plus another robot circling anticlockwise in the middle room (Fig. 8 of Low,
  Leow & Ang, 2002).

bounds_m: {x_min: 0.0, y_min: 0.0, x_max: 1.5, y_max: 0.5}
ir_reflectance: 1.0

# Internal walls 0.01 m thick at x = 0.5 and x = 1.0, split around the doorway gaps so the
# gaps are real openings; each doorway exactly fills its gap.
walls:
  - {from_m: [0.5, 0.0], to_m: [0.5, 0.29], thickness_m: 0.01}
  - {from_m: [0.5, 0.41], to_m: [0.5, 0.5], thickness_m: 0.01}
  - {from_m: [1.0, 0.0], to_m: [1.0, 0.07], thickness_m: 0.01}
  - {from_m: [1.0, 0.19], to_m: [1.0, 0.33], thickness_m: 0.01}
  - {from_m: [1.0, 0.45], to_m: [1.0, 0.5], thickness_m: 0.01}

doorways:
  - {name: west, from_m: [0.5, 0.29], to_m: [0.5, 0.41], thickness_m: 0.01, open: true}
  - {name: lower, from_m: [1.0, 0.07], to_m: [1.0, 0.19], thickness_m: 0.01, open: true}
  # the alternative route into the east room
  - {name: upper, from_m: [1.0, 0.33], to_m: [1.0, 0.45], thickness_m: 0.01, open: true}

start: {xy_m: [0.12, 0.12], heading_rad: 0.0}
goal_m: [1.35, 0.15]
# the centres of the two doorways the paper's plan goes through; the goal follows them
checkpoints_m: [[0.5, 0.35], [1.0, 0.13]]

# Another Khepera (radius 0.025 m), unknown to the planner. It starts at (0.70, 0.16) so that
# it crosses the robot's way in the middle room about 7 s into the run, as in Fig. 8.
moving_obstacles:
  - name: rover
    radius_m: 0.025
    known: false
    path:
      shape: circle
      center_m: [0.75, 0.25]
      radius_m: 0.1
      angular_speed_rad_s: 0.5
      direction: anticlockwise
      phase_rad: 4.2
