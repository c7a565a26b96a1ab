# Braitenberg Type-3C obstacle avoidance, c_o = Z u_o (Eq. 9; hybridnav.control.braitenberg.BraitenbergAvoider).
# Z is built from the robot's sensor layout as §2.4 describes, unless `matrix` is given.
name: braitenberg
sensor_headings_deg: ${robot.ir_headings_deg}
sensor_positions_m: ${robot.ir_positions_m}
max_reading: ${robot.ir_max_reading}
inhibition_mps: 1.5        # front sensor -> opposite motor: large negative weight (x frontness)
excitation_mps: 0.15       # front sensor -> own side's motor: small positive weight
rear_mps: 0.05             # rear sensors -> both motors: small positive weight
threshold: 0.4             # readings below 40 % of full scale are ignored: a 3 cm effective range
forward_bias_mps: 0.0      # Webots' example adds one; it would keep the robot from stopping at the goal
when_reversing: rear_vehicle   # while c_p drives backwards: the same vehicle facing back; paper: same
matrix: null               # a full Z [[left x n_ir], [right x n_ir]] in m/s per unit reading
