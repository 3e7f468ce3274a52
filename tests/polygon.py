"""An independent test of a segment against the walls as one polygonal region, the union of
the closed wall squares and the outside of the grid (DESIGN.md §6b), for the tests to hold
the library's line-of-sight kernel (:mod:`lbbc_taichi.agents.sight`) against.

It shares no code nor method with the kernel: the segment is cut where it crosses the grid
lines ``k + 1/2``, and each cut point and each piece's midpoint is classified by the cells
whose squares hold it (a point is inside the union when every such square is a wall; a
vertex with three or four wall squares around it, or two diagonal ones, closes the way).
With ``fractions.Fraction`` coordinates and ``tol=0`` it is exact; with floats, ``tol``
lets a segment graze within ``tol`` and blocks one within ``tol`` of a closed vertex.
"""

import math
from fractions import Fraction


def _wall(walls, r, c):
    h, w = walls.shape
    return not (0 <= r < h and 0 <= c < w) or bool(walls[r, c])


def _near(v, tol):
    """The cells (along one axis) whose squares, grown by ``tol``, hold coordinate ``v``."""
    half = Fraction(1, 2) if isinstance(v, Fraction) else 0.5
    return range(math.ceil(v - half - tol), math.floor(v + half + tol) + 1)


def _point_blocked(walls, y, x, tol):
    rows, cols = _near(y, tol), _near(x, tol)
    cells = [(r, c) for r in rows for c in cols]
    if all(_wall(walls, r, c) for r, c in cells):
        return True                                    # inside the union
    if len(rows) == 2 and len(cols) == 2:              # at a vertex
        (a, b), (c, d) = [[_wall(walls, r, col) for col in cols] for r in rows]
        n = a + b + c + d
        return n >= 3 or (n == 2 and a == d)
    return False


def blocked(walls, a, b, tol=0):
    """Whether the segment ``a -> b`` (``(row, col)`` pairs) meets the inside of the walls'
    union or one of its closed vertices."""
    (y0, x0), (y1, x1) = a, b
    exact = isinstance(y0, Fraction)
    half = Fraction(1, 2) if exact else 0.5
    ts = {0, 1}
    for p0, p1 in ((y0, y1), (x0, x1)):
        d = p1 - p0
        if d == 0:
            continue
        for k in range(math.floor(min(p0, p1)) - 2, math.ceil(max(p0, p1)) + 3):
            for line in {k + half - tol, k + half + tol}:
                t = (line - p0) / d
                if 0 < t < 1:
                    ts.add(t)
    ts = sorted(ts)
    probes = ts + [(s + t) / 2 for s, t in zip(ts[:-1], ts[1:])]
    return any(_point_blocked(walls, y0 + t * (y1 - y0), x0 + t * (x1 - x0), tol)
               for t in probes)


def exact(point):
    """``point`` as exact fractions (a float's own value, no rounding)."""
    return tuple(Fraction(float(v)) for v in point)
