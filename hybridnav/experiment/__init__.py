"""Experiments: configs to objects, tasks behind the CLI verbs, metrics."""
