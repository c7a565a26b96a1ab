# Example plugin: a P-controller from (alpha, d) to wheel speeds (hnav_example_plugin.reacher.ProportionalReacher).
name: proportional
max_wheel_speed_mps: ${robot.max_wheel_speed_mps}
wheel_base_m: ${robot.wheel_base_m}
heading_gain: 2.0       # turn rate per radian of heading error [1/s]
distance_gain: 2.0      # forward speed per metre of distance [1/s]
