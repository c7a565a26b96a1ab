"""Indices into the EKM's packed parameter vector, shared by the plugin and compiled loops.

In a module of their own so the compiled code's numba caches are invalidated when they
change (see :func:`hybridnav._numba_cache.drop_stale_cache`).
"""

INDIRECT, DIRECT = 0, 1
MAPPINGS = {"indirect": INDIRECT, "direct": DIRECT}
REVERSAL_NONE, REVERSAL_MIRROR = 0, 1
REVERSALS = {"none": REVERSAL_NONE, "mirror": REVERSAL_MIRROR}

(
    E_MAPPING,
    E_GAMMA_ALPHA,
    E_GAMMA_D,
    E_BAND,
    E_FALLBACK,
    E_C_STAR,
    E_ETA_INITIAL,
    E_ETA_FINAL,
    E_SIGMA_INITIAL,
    E_SIGMA_FINAL,
    E_ANNEAL_STEPS,
    E_SCHEDULE,
    E_MATRIX_STEP,
    E_EPSILON,
    E_BRANCH,
    E_EXPLORE_INITIAL,
    E_EXPLORE_FINAL,
    E_REVERSAL,
    E_MIRROR_MIN_D,
    E_MIRROR_AFTER,
    E_MIRROR_MAX_D,
) = range(21)
N_PARAMS = 21

COMMAND_SETTINGS = ("mirror_max_distance_m",)
"""EKM settings that shape only how a trained map is driven, not what it learns: a navigation
run's ``reacher`` config sets them for the map it runs, over the values it was trained with."""
