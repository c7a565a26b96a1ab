"""Pre-drawn noise for the simulator loops, from the caller's seeded Generator."""

from __future__ import annotations

import numpy as np

from hybridnav.signals import FloatArray


class NoiseRows:
    """Rows of ``n_normal`` standard normals and ``n_uniform`` uniforms on [-1, 1).

    Drawing a block of rows at a time instead of a handful of numbers per event keeps the
    fast backend's per-event overhead low; the rows depend only on the generator's seed and
    how many were taken, so equal seeds still give equal arrays.
    """

    def __init__(
        self, rng: np.random.Generator, n_normal: int, n_uniform: int, block: int = 1024
    ) -> None:
        self._rng = rng
        self._shape = (n_normal, n_uniform)
        self._block = block
        self._row = block
        self._normal = np.empty((0, n_normal))
        self._uniform = np.empty((0, n_uniform))

    def take(self) -> tuple[FloatArray, FloatArray]:
        """The next row: ``(normals (n_normal,), uniforms (n_uniform,))``."""
        if self._row == self._block:
            self._normal = self._rng.standard_normal((self._block, self._shape[0]))
            self._uniform = self._rng.uniform(-1.0, 1.0, (self._block, self._shape[1]))
            self._row = 0
        row = self._row
        self._row += 1
        return self._normal[row], self._uniform[row]
