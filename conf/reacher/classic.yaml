# A proportional target reacher, the hand-tuned baseline (hybridnav.control.classic.ClassicReacher).
name: classic
max_wheel_speed_mps: ${robot.max_wheel_speed_mps}
wheel_base_m: ${robot.wheel_base_m}
reach_period_ms: ${runtime.reach_period_ms}
heading_gain: 1.0                  # fraction of the heading error turned away per tick
distance_gain: 1.0                 # fraction of the distance covered per tick
turn_in_place_rad: 0.6             # beyond this heading error it only turns
