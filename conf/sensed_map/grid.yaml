# What the IR sensors show enters the planner's world: an occupancy grid of the hits it did not know of (hybridnav.plan.sensed.SensedGrid).
name: grid
resolution_m: 0.01         # cell size; a marked cell is a square obstacle to the planner [m]
detect_fraction: 0.1       # a reading above this fraction of full scale is a hit
known_tolerance_m: 0.012   # a hit this close to a solid the planner knows is no news [m]
forget_after_ms: 10240     # a mark not seen again for this long is forgotten (moving things)
stall_hold_ms: 30720       # a marked stalled spot is held this long
