"""The application layer: everything that reads a Hydra config (composition, overrides,
launchers) and the verbs built on it.
"""
