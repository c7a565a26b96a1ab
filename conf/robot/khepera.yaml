# The paper's Khepera (radius 25 mm) with the Webots Khepera sensor layout (hybridnav.robot.RobotSpec).
radius_m: 0.025
wheel_base_m: 0.052
wheel_radius_m: 0.0075
max_wheel_speed_mps: 0.16          # c*: about 0.16 m per 1.024 s step, as in §3.1
motor_model: lag                   # lag: first order, motor_time_constant_s; accel: ramp at max_accel_mps2
motor_time_constant_s: 0.2
max_accel_mps2: 0.8
command_resolution_mps: 0.0        # the real Khepera's unit is 0.008; 0 leaves commands continuous
noise: true                        # master switch for every noise source below
motor_noise_rel: 0.02              # relative Gaussian noise per wheel, drawn per command held
ir_positions_m:                    # ds0..ds7, body frame (x forward, y left)
  - [0.012, 0.0245]
  - [0.021, 0.0185]
  - [0.027, 0.0075]
  - [0.027, -0.0075]
  - [0.021, -0.0185]
  - [0.012, -0.0245]
  - [-0.026, -0.009]
  - [-0.026, 0.009]
ir_headings_deg: [85.0, 45.0, 0.0, 0.0, -45.0, -85.0, 180.0, 180.0]
ir_range_m: 0.05                   # reading falls linearly from ir_max_reading at contact to 0 here
ir_max_reading: 1023.0
ir_noise_rel: 0.01                 # uniform relative noise of up to 1 %
checkpoint_direction_noise_rad: 0.01
checkpoint_distance_noise_rel: 0.01
