"""The sweeps' storage: a scene tiled by ``bh x bw`` units, kept by colour (NumPy only).

Unit ``(I, J)`` holds the scene's cells ``(bh * (I - 1) + a, bw * (J - 1) + b)``
for ``0 <= a < bh, 0 <= b < bw`` as component ``k = a * bw + b`` of one vector;
a ring of ghost units (fixed, at ``scene.outside``) surrounds the scene.  Unit
``(I, J)`` has colour ``c = (I + J) % 2`` and lives at ``[c, I, t]`` with
``J = 2 t + s``, ``s = (I + c) % 2``.  So a colour's units of one row are
contiguous, and the four neighbours of ``[c, I, t]`` -- all of the other colour --
sit at ``[1 - c, I - 1, t]``, ``[1 - c, I + 1, t]``, ``[1 - c, I, t - 1 + s]``
and ``[1 - c, I, t + s]``: a sweep over one colour reads and writes whole
vectors at unit stride.
"""

from dataclasses import dataclass

import numpy as np

from ..scene import FREE


@dataclass(frozen=True)
class UnitGrid:
    """A scene in the sweeps' layout (see the module docstring).

    ``values`` is ``(2, H, T, bh * bw)`` float64, the scene's values (fixed cells at
    their temperatures, free cells 0); ``free`` marks the free cells alike;
    ``pattern[c, I, t]`` has bit ``k`` set when cell ``k`` of that unit is free.
    """

    values: np.ndarray
    free: np.ndarray
    pattern: np.ndarray
    shape: tuple
    unit: tuple

    def unpack(self, split):
        """The scene-shaped ``(H, W)`` part of a ``(2, H, T, n)`` array in this layout."""
        bh, bw = self.unit
        h, w = self.shape
        return _merge(split, bh, bw)[bh:bh + h, bw:bw + w]

    def pack(self, field, split):
        """A copy of ``split`` (in this layout) whose scene cells hold the scene-shaped ``field``."""
        bh, bw = self.unit
        h, w = self.shape
        cells = _merge(split, bh, bw)
        cells[bh:bh + h, bw:bw + w] = field
        return _split(cells, bh, bw)


def _split(cells, bh, bw):
    """``(Hu * bh, 2 T * bw)`` padded cells -> ``(2, Hu, T, bh * bw)`` by colour."""
    hu, w2 = cells.shape[0] // bh, cells.shape[1] // bw
    units = cells.reshape(hu, bh, w2, bw).transpose(0, 2, 1, 3).reshape(hu, w2 // 2, 2, bh * bw)
    rows, cols = np.arange(hu)[:, None], np.arange(w2 // 2)[None, :]
    return np.ascontiguousarray(np.stack([units[rows, cols, (rows + c) % 2] for c in (0, 1)]))


def _merge(split, bh, bw):
    """The inverse of :func:`_split`."""
    two, hu, t, n = split.shape
    units = np.empty((hu, t, 2, n), dtype=split.dtype)
    rows, cols = np.arange(hu)[:, None], np.arange(t)[None, :]
    for c in (0, 1):
        units[rows, cols, (rows + c) % 2] = split[c]
    return units.reshape(hu, 2 * t, bh, bw).transpose(0, 2, 1, 3).reshape(hu * bh, 2 * t * bw)


def tile(scene, bh, bw):
    """``scene`` in the sweeps' layout for units of ``bh x bw``."""
    h, w = scene.shape
    hu = -(-h // bh) + 2
    t = (-(-w // bw) + 3) // 2                  # ceil((units per row + 2 ghosts) / 2)
    cells = np.full((hu * bh, 2 * t * bw), scene.outside, dtype=np.float64)
    cells[bh:bh + h, bw:bw + w] = scene.values
    free = np.zeros(cells.shape, dtype=bool)
    free[bh:bh + h, bw:bw + w] = scene.kind == FREE
    free_units = _split(free, bh, bw)
    pattern = (free_units * (1 << np.arange(bh * bw))).sum(axis=-1).astype(np.uint8)
    return UnitGrid(values=_split(cells, bh, bw), free=free_units, pattern=pattern,
                    shape=(h, w), unit=(bh, bw))
