"""Indices into the packed parameter vector of the compiled kernel (one float64 array).

Kept in a module of their own: the kernel compiles them in as constants, so its numba cache
is invalidated when this file changes (see :func:`hybridnav._numba_cache.drop_stale_cache`).
"""

P_MOTOR_MODEL, P_TAU, P_ACCEL, P_WHEEL_BASE, P_RADIUS, P_SLIDE = 0, 1, 2, 3, 4, 5
P_MAX_SPEED, P_RESOLUTION, P_IR_RANGE, P_IR_MAX, P_MOTOR_NOISE, P_IR_NOISE = 6, 7, 8, 9, 10, 11
