"""Scene scripting: build a :class:`Scene` from Python with chained calls.

Geometry is given in the builder's own grid size and drawn at build time, so
one description serves every size::

    scene = (SceneBuilder(128, name="corridor")
             .outer_wall()
             .segment((64, 0), (64, 90), thickness=2, role="wall")
             .goal((20, 100))
             .starts([(110, 10), (110, 64)])
             .build(size=256))

Scene files (``scenes/*.toml``) are read into the same builder.
"""

import math

import numpy as np

from ..errors import LbbcError
from . import shapes
from .model import FREE, GOAL, WALL, Scene, check_fits
from .tables import SHAPE_KEYS, Reader, read_shape

ROLES = ("wall", "obstacle")


class SceneBuilder:
    """Collects walls, obstacles, a goal and starts; :meth:`build` draws them.

    Parameters
    ----------
    size : int or (rows, cols)
        The grid the coordinates refer to.
    name : str
    wall, obstacle, goal_value : float
        Temperatures of walls (the outer wall included), obstacles and the goal.
    outside : float, optional
        Temperature beyond the grid; defaults to ``wall``.
    """

    def __init__(self, size, *, name="scene", wall=1.0, obstacle=1.0, goal_value=0.0,
                 outside=None, source=None):
        rows, cols = (size, size) if isinstance(size, (int, np.integer)) else size
        self.size = (int(rows), int(cols))
        self.name = name
        self.temps = {"wall": float(wall), "obstacle": float(obstacle)}
        self.goal_value = float(goal_value)
        self.outside = float(wall if outside is None else outside)
        self.source = source
        self._outer = 0
        self._shapes = []
        self._goal = None
        self._goal_size = 1
        self._starts = []
        self._events = []

    def _role(self, role):
        if role not in ROLES:
            raise LbbcError(f"{self.source or self.name}: role: {role!r}; expected 'wall' or 'obstacle'")
        return role

    def outer_wall(self, thickness=1):
        """Walls along the grid's border, ``thickness`` cells at every size."""
        self._outer = int(thickness)
        return self

    def rectangle(self, top_left, bottom_right, role="obstacle"):
        """Cells from ``top_left`` to ``bottom_right``, both included."""
        self._shapes.append((self._role(role), shapes.rectangle, (top_left, bottom_right)))
        return self

    def segment(self, start, end, thickness=1.0, role="wall"):
        """A straight wall between two cells, ``thickness`` cells wide."""
        self._shapes.append((self._role(role), shapes.segment, (start, end, float(thickness))))
        return self

    def circle(self, centre, radius, role="obstacle"):
        self._shapes.append((self._role(role), shapes.circle, (centre, float(radius))))
        return self

    def polygon(self, points, role="obstacle"):
        self._shapes.append((self._role(role), shapes.polygon, (list(points),)))
        return self

    def event(self, step, action, cells=(), shape=None):
        """A change of the map after ``step`` steps: ``action`` ``"block"`` or ``"free"`` of
        ``cells`` and of a shape, given as a scene file's ``[[events]]`` give it
        (``{"type": "rectangle", "from": [15, 21], "to": [16, 23]}``) or as ``(kind, args)``
        (``("rectangle", ((15, 21), (16, 23)))``, as the methods of the same names take
        them); in the built scene's ``meta["events"]``."""
        where = self.source or self.name
        if action not in ("block", "free"):
            raise LbbcError(f"{where}: action: {action!r}; expected 'block' or 'free'")
        if isinstance(shape, dict):                       # the scene file's form

            def listed(v):
                return [listed(x) for x in v] if isinstance(v, (list, tuple)) else v

            shape = read_shape(Reader(where), {k: listed(v) for k, v in shape.items()}, "shape",
                           self.size, roles=False)[:2]
        elif shape is not None and not (isinstance(shape, (list, tuple)) and len(shape) == 2
                                        and shape[0] in SHAPE_KEYS
                                        and isinstance(shape[1], (list, tuple))):
            raise LbbcError(f"{where}: shape: expected {{'type': 'rectangle', 'from': [r, c], "
                            f"'to': [r, c]}} or ('rectangle', ((r, c), (r, c))), got {shape!r}")
        self._events.append((int(step), action, [tuple(c) for c in cells], shape))
        return self

    def goal(self, cell, size=1):
        """The goal cell; ``size`` (odd) makes it a ``size x size`` square at every grid size."""
        self._goal = tuple(cell)
        self._goal_size = size
        return self

    def starts(self, cells):
        self._starts = [tuple(c) for c in cells]
        return self

    def shape_at(self, size=None):
        """Grid shape and scale factor for ``size`` (the longer side), or the builder's own."""
        rows, cols = self.size
        if size is None:
            return (rows, cols), 1.0
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 4:
            raise LbbcError(f"{self.source or self.name}: size: expected an integer >= 4, got {size!r}")
        scale = size / max(rows, cols)
        return (max(1, round(rows * scale)), max(1, round(cols * scale))), scale

    def build(self, size=None):
        """Draw the scene at ``size`` (cells along the longer side; default: its own)."""
        src = self.source or self.name
        (h, w), scale = self.shape_at(size)
        check_fits(h, w, src)
        kind = np.zeros((h, w), dtype=np.uint8)
        values = np.zeros((h, w), dtype=np.float64)
        for role in ROLES:
            mask = np.zeros((h, w), dtype=bool)
            if role == "wall" and self._outer > 0:
                t = self._outer
                mask[:t, :] = mask[-t:, :] = mask[:, :t] = mask[:, -t:] = True
            for r, draw, args in self._shapes:
                if r == role:
                    draw(mask, *args, scale)
            kind[mask] = WALL
            values[mask] = self.temps[role]
        place = (lambda cell: _scale_cell(cell, scale, (h, w)))
        events = []
        for step, action, cells, shape in sorted(self._events, key=lambda e: e[0]):
            mask = np.zeros((h, w), dtype=bool)
            for cell in cells:
                mask[place(cell)] = True
            if shape is not None:
                getattr(shapes, shape[0])(mask, *shape[1], scale)
            events.append({"step": step, "action": action, "cells": np.argwhere(mask)})
        meta = {"source": str(self.source) if self.source else "", "scale": scale}
        if events:
            meta["events"] = tuple(events)
        scene = Scene(kind, values, name=self.name, outside=self.outside,
                      goal_value=self.goal_value, meta=meta)
        try:
            if self._goal is not None:
                scene = scene.with_goal(place(self._goal), size=self._goal_size)
            scene = scene.with_starts([place(s) for s in self._starts])
        except LbbcError as e:
            raise LbbcError(f"{src}: {str(e).split(': ', 1)[-1]}") from None
        return scene


def _scale_cell(cell, scale, shape):
    """The cell holding the scaled centre of ``cell`` (the cell itself at scale 1)."""
    if scale == 1.0:
        return tuple(int(v) for v in cell)
    r, c = (math.floor((float(v) + 0.5) * scale) for v in cell)
    return (min(r, shape[0] - 1), min(c, shape[1] - 1))


__all__ = ["SceneBuilder", "FREE", "WALL", "GOAL"]
