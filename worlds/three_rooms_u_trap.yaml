# three_rooms_u_trap: see docs/worlds.md for the format.
schema: hybridnav.world
schema_version: 1
name: three_rooms_u_trap
description: >-
  The three rooms plus an unforeseen U-shaped trap in the middle room, open toward the west
  doorway and across the line to the lower doorway: a concave obstacle, the limit the paper
  names for a single Braitenberg avoider.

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

# Unknown to the planner: a U open to the west, 0.1 m deep and 0.18 m across, 0.01 m walls,
# straddling the line from checkpoint (0.5, 0.35) to (1.0, 0.13) (y(0.75) = 0.24).
obstacles:
  - name: trap
    shape: polygon
    known: false
    points_m: [[0.70, 0.15], [0.80, 0.15], [0.80, 0.33], [0.70, 0.33],
               [0.70, 0.32], [0.79, 0.32], [0.79, 0.16], [0.70, 0.16]]
