# The fast 2-D kinematic backend (hybridnav.sim.kinematic.KinematicBackend).
name: kinematic
substep_ms: 8             # integration step; must divide runtime.avoid_period_ms and reach_period_ms
contact: slide            # slide: keep the move along a surface it touches; stop: halt there
engine: numba             # numba: compiled loop; numpy: the vectorised reference (about 100x slower)
