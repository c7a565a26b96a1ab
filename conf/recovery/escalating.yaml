# On a stall: turn in place toward the checkpoint, or back off and replan with the stalled spot marked; alternate while it lasts (hybridnav.control.recovery.EscalatingRecovery).
name: escalating
wheel_base_m: ${robot.wheel_base_m}   # to time a turn [m]
speed_mps: 0.08                       # wheel speed of both behaviours [m/s]
turn_min_rad: 0.8                     # a checkpoint farther off the heading is turned toward first [rad]
back_off_m: 0.04                      # how far to back off [m]
