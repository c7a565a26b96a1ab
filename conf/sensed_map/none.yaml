# The paper's planner: it knows the world file's known part and the announced changes, nothing sensed (hybridnav.plan.sensed.NoSensedMap).
name: none
