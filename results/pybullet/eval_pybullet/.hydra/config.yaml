world: open_field
task_name: eval
paths:
  output_dir: ${hydra:runtime.output_dir}
  models_dir: ${oc.env:HNAV_MODELS_DIR,models}
sim:
  name: pybullet
  substep_ms: 4
  solver_iterations: 50
  cone_friction: true
  gui: false
  wall_height_m: 0.05
  obstacle_height_m: 0.05
  sensor_height_m: 0.015
  max_wheel_torque_nm: 0.01
  body_height_m: 0.03
  ground_clearance_m: 0.002
  body_mass_kg: 0.07
  wheel_mass_kg: 0.005
  caster_radius_m: 0.003
  com_offset_m: 0.005
  wheel_friction: 1.0
  caster_friction: 0.0
  body_friction: 0.2
  ground_friction: 1.0
  wall_friction: 1.0
robot:
  radius_m: 0.025
  wheel_base_m: 0.052
  wheel_radius_m: 0.0075
  max_wheel_speed_mps: 0.16
  motor_model: lag
  motor_time_constant_s: 0.2
  max_accel_mps2: 0.8
  command_resolution_mps: 0.0
  noise: true
  motor_noise_rel: 0.02
  ir_positions_m:
  - - 0.012
    - 0.0245
  - - 0.021
    - 0.0185
  - - 0.027
    - 0.0075
  - - 0.027
    - -0.0075
  - - 0.021
    - -0.0185
  - - 0.012
    - -0.0245
  - - -0.026
    - -0.009
  - - -0.026
    - 0.009
  ir_headings_deg:
  - 85.0
  - 45.0
  - 0.0
  - 0.0
  - -45.0
  - -85.0
  - 180.0
  - 180.0
  ir_range_m: 0.05
  ir_max_reading: 1023.0
  ir_noise_rel: 0.01
  checkpoint_direction_noise_rad: 0.01
  checkpoint_distance_noise_rel: 0.01
protocol:
  n_trials: 5
  train_steps: 100000
  test_interval_steps: 10000
  train_disc_radius_m: 0.4
  train_tolerance_m: 0.002
  train_step_cap: 30
  test_targets: 50
  test_disc_radius_m: 0.5
  test_step_cap: 50
  stop_rule: coast
  stop_radius_m: 0.002
  stop_speed_mps: 0.001
  epsilons_m:
  - 0.001
  - 0.002
  - 0.003
  - 0.004
  - 0.005
  - 0.006
  - 0.007
  - 0.008
  - 0.009
  - 0.01
  - 0.011
  - 0.012
  - 0.013
  - 0.014
  - 0.015
  - 0.016
  - 0.017
  - 0.018
  - 0.019
  - 0.02
  - 0.021
  - 0.022
  - 0.023
  - 0.024
  - 0.025
  workers: 0
  oracle_grid: 15
  chunk_steps: 4096
seed: 0
runtime:
  reach_period_ms: 1024
  avoid_period_ms: 128
model: results/pybullet/model/ekm.h5
