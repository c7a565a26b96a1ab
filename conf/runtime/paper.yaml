# Module periods of §3.2 and the trial rules (hybridnav.runtime.RuntimeSettings).
reach_period_ms: 1024              # target reaching servo tick
avoid_period_ms: 128               # obstacle avoidance tick
checkpoint_tolerance_m: 0.03       # an intermediate checkpoint counts as reached within this (navigation=paper: 0.02)
goal_tolerance_m: 0.005            # the goal counts as reached within this (the paper's 5 mm)
stop_speed_mps: 0.001              # after the goal the run ends once both wheels are slower than this
learn: false                       # self-organise a learning reacher after every move (§2.3)
checkpoint_step_cap: 0             # give up an intermediate checkpoint after this many reach ticks (0: never)
no_progress_ms: 15360              # replan from the current pose after this long without progress (0: never)
progress_m: 0.01                   # coming this much closer to the checkpoint counts as progress
stop_on_contact: false             # true: the first contact ends the run as `collided`
change_clearance_m: 0.005         # a timed change that adds a solid waits until the robot's body is this far clear of it
stall_ms: 3072                     # stalled: within stall_distance_m of one spot this long (0: never); see the recovery slot
stall_distance_m: 0.02
