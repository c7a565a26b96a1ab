# Example plugin: a checkpoint at each doorway on the way, then the goal (hnav_example_plugin.planner.DoorwaysPlanner).
name: doorways
alternative_m: 0.05     # doorways closer than this along the start-goal line are alternatives [m]
