# The paper: a stall is left to the reactive layer and the no-progress replan (hybridnav.control.recovery.NoRecovery).
name: none
