"""Planners: the deliberative module, producing checkpoints rather than a full path (§2.1)."""
