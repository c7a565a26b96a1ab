# The paper's planner: a cell decomposition of the known free space (hybridnav.plan.cells.CellsPlanner, §2.1).
name: cells
robot_radius_m: ${robot.radius_m}   # the solids grow by this [m]
margin_m: 0.01                      # extra clearance the route keeps beyond the radius [m]
merge_distance_m: 0.1               # closer checkpoints (a doorway's two ends) merge into one [m]; 0: never
checkpoint_margin_m: 0.02           # checkpoints keep this beyond the route's clearance from jambs and corners [m]; 0: the paper's
doorway_approach_m: 0.06            # the plan goes straight through each doorway: checkpoints this far before and after its centre [m]; 0: none
portal_points: sample                # where the route crosses a tall portal: sample (where the A* route does) or midpoint
