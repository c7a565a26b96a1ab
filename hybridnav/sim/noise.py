"""Pre-drawn noise for the simulator loops, from the caller's seeded Generator."""

from __future__ import annotations

from typing import Any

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

    def take_many(self, n: int) -> tuple[FloatArray, FloatArray]:
        """The next ``n`` rows at once, exactly as ``n`` calls of :meth:`take` would give."""
        normals, uniforms = [], []
        while n > 0:
            if self._row == self._block:
                self._refill()
            k = min(n, self._block - self._row)
            normals.append(self._normal[self._row : self._row + k])
            uniforms.append(self._uniform[self._row : self._row + k])
            self._row += k
            n -= k
        if not normals:
            return np.empty((0, self._shape[0])), np.empty((0, self._shape[1]))
        return np.concatenate(normals), np.concatenate(uniforms)

    def state(self) -> tuple[dict[str, Any], FloatArray, FloatArray]:
        """Everything needed to continue the stream: generator state and the current block."""
        meta = {"bit_generator": self._rng.bit_generator.state, "row": self._row}
        return meta, self._normal.copy(), self._uniform.copy()

    def restore(self, meta: dict[str, Any], normal: FloatArray, uniform: FloatArray) -> None:
        """Continue from a :meth:`state` snapshot (the generator must be of the same kind)."""
        self._rng.bit_generator.state = meta["bit_generator"]
        self._row = int(meta["row"])
        self._normal = np.asarray(normal, dtype=np.float64)
        self._uniform = np.asarray(uniform, dtype=np.float64)

    def _refill(self) -> None:
        self._normal = self._rng.standard_normal((self._block, self._shape[0]))
        self._uniform = self._rng.uniform(-1.0, 1.0, (self._block, self._shape[1]))
        self._row = 0

    def take(self) -> tuple[FloatArray, FloatArray]:
        """The next row: ``(normals (n_normal,), uniforms (n_uniform,))``."""
        if self._row == self._block:
            self._refill()
        row = self._row
        self._row += 1
        return self._normal[row], self._uniform[row]
