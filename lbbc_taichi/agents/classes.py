"""The classes a curve is made taut in: cheapest paths on a graph of near-Euclidean steps.

A taut curve keeps the side it passes each obstacle on.  The streamline's side and the
8-connected grid path's are not always the shortest path's: a path between cell centres
cannot cross a 1-wide aisle at a slant, so through a shelf array the staircase the shortest
path takes (a shallow slant along each aisle, a steep one through each gap) costs on the
grid what the L along one aisle and across costs, and the tie goes to the L.

The *corner graph* is a grid of the points a shortest path turns at: the grid's vertices
(vertex ``(i, j)`` is the point ``(i - 1/2, j - 1/2)``), each joined to every vertex within
``REACH`` rows and columns along a segment that keeps out of the walls by the rule of
:mod:`.sight` (no wall square's inside, no seam, no closed vertex or pinch; grazing allowed),
at its Euclidean length; each free cell's centre is joined to its four corners.  Its
cheapest path is within about 1 % of the any-angle one in any direction (``REACH`` 3), so
it goes round each obstacle on the shortest path's side where the classes differ by more.

A body cannot turn at a corner: its shortest path wraps a quarter circle about it.  Its
class comes from the *centre graph* (:func:`centre_graph`): the free cells' centres of the
body's scene, joined within ``REACH`` along segments that keep the radius from the walls
(:func:`.sight.blocked`), so it too crosses an aisle at a slant, and keeps to a corridor
exactly as wide as the body.
"""

from fractions import Fraction
from functools import lru_cache
from math import gcd, hypot

import numpy as np

from ..scene import WALL
from .corners import corner_arcs, vertex_squares
from .sight import blocked, wall_mask

#: How far (rows and columns) a step of the corner graph reaches.
REACH = 3


@lru_cache(maxsize=None)
def crossed(dr, dc):
    """The cells ``(a, b)`` whose open square the open segment from vertex ``(0, 0)`` to
    vertex ``(dr, dc)`` meets (in exact rationals; cell ``(a, b)`` is the square
    ``[a - 1/2, a + 1/2] x [b - 1/2, b + 1/2]``, vertex ``(0, 0)`` its point ``(-1/2, -1/2)``
    for ``a = b = 0``)."""
    out = []
    for a in range(min(0, dr) - 1, max(0, dr) + 1):
        for b in range(min(0, dc) - 1, max(0, dc) + 1):
            lo, hi = Fraction(0), Fraction(1)
            for d, o in ((dr, a), (dc, b)):         # point -1/2 + t d inside (o - 1/2, o + 1/2)
                if d == 0:                          # on a grid line: inside no square
                    lo = Fraction(2)
                else:
                    t0, t1 = sorted((Fraction(o, d), Fraction(o + 1, d)))
                    lo, hi = max(lo, t0), min(hi, t1)
            if lo < hi:
                out.append((a, b))
    return tuple(out)


def steps(reach=REACH):
    """The corner graph's steps, one of each opposite pair: ``(dr, dc)`` with
    ``max(|dr|, |dc|) <= reach`` and no shorter step in the same direction."""
    return [(dr, dc) for dr in range(0, reach + 1) for dc in range(-reach, reach + 1)
            if (dr > 0 or dc > 0) and gcd(dr, abs(dc)) == 1]


def corner_graph(scene, reach=REACH):
    """``(graph, index, points)`` for :func:`.conflicts.shortest_grid_paths`: the corner
    graph (scipy, the vertices first, then the free cells' centres), each free cell's node
    (its centre's) and every node's point ``(row, col)``."""
    from scipy.sparse import coo_matrix

    h, w = scene.shape
    walls = np.pad(scene.kind == WALL, reach + 1, constant_values=True)
    p = reach + 1

    def wall(a, b):                                # cell (a, b) of the padded map
        return walls[a + p, b + p]

    vi, vj = np.meshgrid(np.arange(h + 1), np.arange(w + 1), indexing="ij")
    vi, vj = vi.ravel(), vj.ravel()
    ul, ur, dl, dr_ = (q.ravel() for q in vertex_squares(scene.kind == WALL))
    count = ul.astype(int) + ur + dl + dr_
    open_ = (count <= 1) | ((count == 2) & (ul != dr_))     # not closed, not a pinch
    vnode = np.arange(len(vi))
    rows, cols, cost = [], [], []
    for dr, dc in steps(reach):
        ti, tj = vi + dr, vj + dc
        ok = open_ & (ti >= 0) & (ti <= h) & (tj >= 0) & (tj <= w)
        ok[ok] &= open_[(ti * (w + 1) + tj)[ok]]
        for a, b in crossed(dr, dc):
            ok &= ~wall(vi + a, vj + b)
        if dr == 0:                                # along a row's grid line: not a seam
            ok &= ~(wall(vi - 1, vj) & wall(vi, vj))
        elif dc == 0:
            ok &= ~(wall(vi, vj - 1) & wall(vi, vj))
        rows.append(vnode[ok])
        cols.append((ti * (w + 1) + tj)[ok])
        cost.append(np.full(int(ok.sum()), hypot(dr, dc)))
    free = np.argwhere(scene.kind != WALL)
    index = np.full(scene.shape, -1, dtype=np.int64)
    index[free[:, 0], free[:, 1]] = len(vi) + np.arange(len(free))
    for a, b in ((0, 0), (0, 1), (1, 0), (1, 1)):  # a centre to its four corners
        corner = (free[:, 0] + a) * (w + 1) + free[:, 1] + b
        ok = open_[corner]
        rows.append(index[free[ok, 0], free[ok, 1]])
        cols.append(corner[ok])
        cost.append(np.full(int(ok.sum()), hypot(0.5, 0.5)))
    n = len(vi) + len(free)
    graph = coo_matrix((np.concatenate(cost), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsr()
    points = np.vstack([np.stack([vi - 0.5, vj - 0.5], axis=1), free.astype(np.float64)])
    return graph, index, points


def centre_graph(scene, reach=REACH):
    """``(graph, index, points)`` for :func:`.conflicts.shortest_grid_paths` on a body's
    scene (:meth:`.Scene.with_radius`): each free cell's centre joined to every other within
    ``reach`` rows and columns whose segment keeps the scene's radius from the walls it was
    made from (:func:`.sight.blocked`), at its Euclidean length; and round each convex
    corner, the corner pass's points on its quarter circle (:data:`.corners.ARC_POINTS`)
    chained in order, the ends joined to the centres of the two free cells beside the
    corner's square, where every link keeps the radius -- the way a body turns there, which
    in a corridor exactly its width is shorter than through the corner cell's centre, so the
    cheapest path takes the turns a body's shortest path takes."""
    from scipy.sparse import coo_matrix


    free = scene.kind != WALL
    cells = np.argwhere(free)
    index = np.full(scene.shape, -1, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    h, w = scene.shape
    seg_a, seg_b, rows, cols = [], [], [], []
    for dr, dc in steps(reach):
        to = cells + (dr, dc)
        ok = (to[:, 0] < h) & (to[:, 1] >= 0) & (to[:, 1] < w)
        ok[ok] &= free[to[ok, 0], to[ok, 1]]
        seg_a.append(cells[ok].astype(np.float64))
        seg_b.append(to[ok].astype(np.float64))
        rows.append(index[cells[ok, 0], cells[ok, 1]])
        cols.append(index[to[ok, 0], to[ok, 1]])
    # round each convex corner: (y, x) of its arc's points, and the cells beside its square
    vi, vj, qy, qx, arc = corner_arcs(wall_mask(scene), float(scene.meta.get("radius", 0.0)))
    side = [(vi + (qy - 1) // 2, vj - (qx + 1) // 2),        # beside the square along its row
            (vi - (qy + 1) // 2, vj + (qx - 1) // 2)]        # and along its column
    inside = np.ones(len(vi), dtype=bool)
    for r, c in side:
        inside &= (r >= 0) & (r < h) & (c >= 0) & (c < w)
        inside[inside] &= free[r[inside], c[inside]]
    k, n = arc.shape[1], len(cells)
    node = n + np.arange(len(vi) * k).reshape(len(vi), k)
    chosen = np.nonzero(inside)[0]
    for t in range(k - 1):                                   # along the arc
        seg_a.append(arc[chosen, t])
        seg_b.append(arc[chosen, t + 1])
        rows.append(node[chosen, t])
        cols.append(node[chosen, t + 1])
    for (r, c), t in zip(side, (0, k - 1)):                  # its ends to the cells beside
        seg_a.append(np.stack([r[chosen], c[chosen]], axis=1).astype(np.float64))
        seg_b.append(arc[chosen, t])
        rows.append(index[r[chosen], c[chosen]])
        cols.append(node[chosen, t])
    a, b = np.concatenate(seg_a), np.concatenate(seg_b)
    clear = ~blocked(scene, a, b)
    graph = coo_matrix((np.hypot(*(b - a).T)[clear],
                        (np.concatenate(rows)[clear], np.concatenate(cols)[clear])),
                       shape=(n + node.size,) * 2).tocsr()
    return graph, index, np.vstack([cells.astype(np.float64), arc.reshape(-1, 2)])
