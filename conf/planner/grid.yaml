# A* on an occupancy grid of the known free space, then line of sight (hybridnav.plan.grid.GridPlanner).
name: grid
robot_radius_m: ${robot.radius_m}   # the solids grow by this [m]
margin_m: 0.01                      # extra clearance a free cell's centre keeps beyond the radius [m]
resolution_m: 0.01                  # the grid's cell side [m]
