"""Padding a scene so that ``bh x bw`` units tile it (NumPy only)."""

from dataclasses import dataclass

import numpy as np

from ..scene import FREE


@dataclass(frozen=True)
class PaddedGrid:
    """The scene's values inside a ring of fixed cells, tiled by units.

    ``u[1 + r, 1 + c]`` is the scene's cell ``(r, c)``; cells beyond the scene
    hold ``scene.outside``; ``free`` marks the free cells.  ``pattern[I, J]`` has bit ``a * bw + b`` set when cell
    ``(a, b)`` of unit ``(I, J)`` is free.
    """

    u: np.ndarray
    free: np.ndarray
    pattern: np.ndarray
    shape: tuple
    unit: tuple

    def crop(self, padded):
        """The scene's part of a padded array."""
        h, w = self.shape
        return padded[1:1 + h, 1:1 + w]


def pad(scene, bh, bw):
    """Pad ``scene`` for units of ``bh x bw``; free cells start at the scene's values (0)."""
    h, w = scene.shape
    nbi, nbj = -(-h // bh), -(-w // bw)
    u = np.full((nbi * bh + 2, nbj * bw + 2), scene.outside, dtype=np.float64)
    inner = u[1:1 + h, 1:1 + w]
    inner[...] = scene.values
    free = np.zeros(u.shape, dtype=bool)
    free[1:1 + h, 1:1 + w] = scene.kind == FREE
    cells = free[1:1 + nbi * bh, 1:1 + nbj * bw].reshape(nbi, bh, nbj, bw).transpose(0, 2, 1, 3)
    weights = (1 << np.arange(bh * bw)).reshape(bh, bw)
    pattern = (cells * weights).sum(axis=(2, 3)).astype(np.uint8)
    return PaddedGrid(u=u, free=free, pattern=pattern, shape=(h, w), unit=(bh, bw))
