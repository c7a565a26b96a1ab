"""The leaderboard (``hnav compare``): every controller on the same tasks, in one table.

Each controller is a policy on the envs' shared observation (:mod:`hybridnav.envs.spaces`), so
the EKM, the classic and oracle reachers, a dynamic-window planner and RL policies see the
same signals and drive the same robot through the same worlds.  Tasks: the §3.1 reaching test
(:class:`~hybridnav.envs.reaching.ReachingEnv` on the protocol's own test targets), the
paper's navigation scenarios and the generated floor-plan suite
(:class:`~hybridnav.envs.navigation.NavigationEnv`).
"""
