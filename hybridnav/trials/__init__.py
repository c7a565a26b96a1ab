"""The paper's §3.1 training and testing trials, as an engine that knows no Hydra.

One :class:`~hybridnav.trials.engine.Engine` interface (train until a step, run a test) with two
implementations: the compiled kinematic loop (:mod:`hybridnav.trials.compiled`) and any simulator
backend (:mod:`hybridnav.trials.backend`).
"""
