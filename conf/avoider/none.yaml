# No obstacle avoidance: c_o = 0 (hybridnav.control.avoid.NoAvoider).
name: none
