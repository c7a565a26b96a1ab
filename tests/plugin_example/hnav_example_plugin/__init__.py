"""An example hybridnav plugin: ``planner=doorways`` and ``reacher=proportional``."""
