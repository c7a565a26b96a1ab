# The world file's fixed checkpoints, then the goal (hybridnav.plan.waypoints.WaypointsPlanner).
name: waypoints
