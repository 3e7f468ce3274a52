"""The convex corners of the walls, where a shortest path turns, and the points a body
of radius ``r`` turns at round each: the geometry that the corner pass (:mod:`.taut`) and
the corner and centre graphs (:mod:`.classes`) share."""

import math

import numpy as np
import taichi as ti

#: For a body of radius ``r``, a corner's candidates: ``ARC_POINTS`` points round the
#: quarter circle of radius ``r`` about it (away from its square) that a shortest path of the
#: body follows there: the circle's two ends (where it meets the lines along the square's
#: faces moved out by ``r``, so a corridor exactly as wide as the body keeps them) and
#: between them the corners of the polygon whose sides touch the circle at equal angles,
#: so the polyline through them keeps ``r`` and is longer than the arc by
#: ``tan(d / 2) / (d / 2)`` (d = 90 degrees / (ARC_POINTS - 2): 1.3 % for 6).
ARC_POINTS = 6


def vertex_squares(walls):
    """The four squares around each grid vertex, ``(H + 1, W + 1)`` bool each: up-left,
    up-right, down-left, down-right of vertex ``(i, j)`` (the point ``(i - 1/2, j - 1/2)``),
    wall or not; the outside of the grid is wall."""
    pad = np.pad(np.asarray(walls, dtype=bool), 1, constant_values=True)
    return pad[:-1, :-1], pad[:-1, 1:], pad[1:, :-1], pad[1:, 1:]


def convex_corners(walls):
    """``(H + 1, W + 1)`` uint8: for each grid vertex (vertex ``(i, j)`` is the point
    ``(i - 1/2, j - 1/2)``), 0 unless it is a *convex corner*, with exactly one wall square
    of the four around it (the outside of the grid is wall); then ``1 + 2 a + b`` where
    the wall square lies ``(-1)^(a+1)`` rows and ``(-1)^(b+1)`` columns away (``a``, ``b`` in
    0, 1: 1 is up-left, 4 down-right)."""
    ul, ur, dl, dr = vertex_squares(walls)
    one = (ul.astype(np.int8) + ur + dl + dr) == 1
    code = np.select([ul, ur, dl, dr], [1, 2, 3, 4], 0)
    return np.where(one, code, 0).astype(np.uint8)


@ti.func
def into_square(code):
    """The direction ``(qy, qx)`` from a convex corner of ``code`` (1..4) into its square."""
    return ti.select(code <= 2, -1.0, 1.0), ti.select(code % 2 == 1, -1.0, 1.0)


def _arc_offsets(points=ARC_POINTS):
    """``(sin s, cos s, rho / r)`` of each of a body's corner candidates
    (:data:`ARC_POINTS`): the circle's ends, then the corners of the polygon whose sides touch
    it every ``d`` = 90 degrees / (points - 2) (on the host: Vulkan has no 64-bit sine)."""
    d = 0.5 * math.pi / (points - 2)
    out = []
    for k in range(points):
        s = min(max((k - 0.5) * d, 0.0), 0.5 * math.pi)
        out.append((math.sin(s), math.cos(s), 1.0 / math.cos(0.5 * d) if 0 < k < points - 1
                    else 1.0))
    return tuple(out)


ARC_OFFSETS = _arc_offsets()


def corner_arcs(walls, radius):
    """On the host, each convex corner's candidates as :func:`corner_point` makes them on
    the device: ``(vi, vj, qy, qx, points)`` -- the corners' vertices (:func:`convex_corners`),
    the directions into their squares and ``(corners, ARC_POINTS, 2)`` points ``(y, x)`` round
    their quarter circles of ``radius``."""
    code = convex_corners(walls)
    vi, vj = np.nonzero(code)
    qy = np.where(code[vi, vj] <= 2, -1, 1)
    qx = np.where(code[vi, vj] % 2 == 1, -1, 1)
    points = np.stack([np.stack([vi - 0.5 - radius * scale * qy * sin,
                                 vj - 0.5 - radius * scale * qx * cos], axis=1)
                       for sin, cos, scale in ARC_OFFSETS], axis=1)
    return vi, vj, qy, qx, points


@ti.func
def corner_point(code, i, j, radius, k: ti.template()):
    """The ``k``-th point a path turns at around convex corner ``(i, j)`` of ``code``
    (1..4): the corner itself, or for a body the ``k``-th of the ``ARC_POINTS`` round its
    quarter circle, from the end beside its square's row to the one beside its column."""
    qy, qx = into_square(code)
    sin, cos, scale = ti.static(ARC_OFFSETS[k])
    rho = radius * scale
    return ti.cast(i, ti.f64) - 0.5 - rho * qy * sin, ti.cast(j, ti.f64) - 0.5 - rho * qx * cos
