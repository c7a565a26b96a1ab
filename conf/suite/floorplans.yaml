# The 200-world floor-plan suite (hybridnav.world.floorplans.FloorPlanSpec; every value here is its
# default). World i is drawn from numpy's default_rng([seed, i]) alone, so it does not depend on
# count. Ranges are [low, high], inclusive. Write the worlds: hnav worlds generate --suite floorplans
name: floorplans                        # world 17 is named floorplans-017
seed: 0                                 # world i draws from default_rng([seed, i])
count: 200                              # the suite's worlds are 0 .. count - 1
rows: [2, 3]                            # rooms down, drawn per world
cols: [2, 3]                            # rooms across, drawn per world
room_size_m: [0.35, 0.6]                # a column's width, a row's height, each drawn
wall_thickness_m: 0.01                  # internal walls; the bounds are solid too
door_width_m: [0.09, 0.15]              # low >= 2 * (robot_radius_m + clearance_margin_m) + 0.01
door_corner_clearance_m: 0.05           # a doorway gap's end from the room's corner
extra_door_probability: 0.5             # each wall beyond a spanning tree gets a door: loops
furniture_per_room: [0, 2]              # known boxes and discs
furniture_size_m: [0.04, 0.1]           # box side or disc diameter
furniture_door_clearance_m: 0.1         # furniture from every doorway gap
unforeseen: [1, 2]                      # unknown static obstacles on or near the route
unforeseen_size_m: [0.03, 0.06]         # box side or disc diameter
unforeseen_route_offset_m: 0.03         # centre within this of the room-graph route
unforeseen_endpoint_clearance_m: 0.12   # centre from the start and the goal
unforeseen_door_clearance_m: 0.1        # centre from every doorway centre
moving: [0, 1]                          # discs circling inside a room (the route's first)
moving_radius_m: [0.02, 0.03]           # the disc
moving_path_radius_m: [0.05, 0.12]      # its circle
moving_speed_mps: [0.02, 0.06]          # along the circle
moving_endpoint_clearance_m: 0.1        # the swept annulus from the start and the goal
closing_probability: 0.5                # close a route doorway, if another route remains
closing_time_s: [4.0, 20.0]             # at a multiple of 1024 ms in this window
announced_probability: 0.5              # the closing's announced flag (false: only sensed)
start_goal_clearance_m: 0.06            # start and goal from every solid (opposite corner rooms)
robot_radius_m: 0.025                   # the Khepera's; passability is judged for this disc
clearance_margin_m: 0.01                # plus the cells planner's margin
max_attempts: 50                        # draws of a world before the spec is called too tight
