"""The asynchronous runtime: modules at their own rates, fusion on every emission (§2.5)."""
