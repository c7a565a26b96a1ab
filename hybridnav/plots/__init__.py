"""Matplotlib figures of worlds and runs (imported lazily: matplotlib is slow to load)."""
