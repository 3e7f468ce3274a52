"""Line of sight: the one rule by which every exact segment test meets the walls.

The walls are the union of the wall squares, the outside of the grid included (DESIGN.md
§6b; cell ``(r, c)`` is the square ``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``): one closed
region, not squares tested one at a time.  A segment of a point robot (radius 0) is
*blocked* when it meets the region's inside or a point where the region pinches:

- a wall square's interior;
- a *seam*, the open face shared by two wall squares (running along it crosses a wall one
  cell thick);
- a *closed corner*, a grid vertex with three or four wall squares around it, or a *pinch*,
  one with two diagonal wall squares and two free ones (the grid walk's no-corner-cutting
  rule, in the continuum).

It may graze the boundary: a lone corner, or a face with free space on its other side.
Each of these sets is tested as an axis-aligned box, exactly (Liang-Barsky clipping of the
segment), with a margin of ``EPS`` cells: the open squares and seams shrunk by it along the
faces a robot may graze, the seams and closed corners widened by it across themselves, so
that a chord that grazes a corner within rounding passes and one that slips through a
pinch within rounding does not.

A robot with a body (``radius > 0``) is blocked by a segment that comes closer than
``radius`` to the region; the distance to a union is the least distance to its squares.

:func:`blocked` runs the rule on the host's segments, in the same kernel code that the
curves (:mod:`.streamline`) and the shortening (:mod:`.taut`) use.
"""

import numpy as np
import taichi as ti

from .. import backend
from ..scene import WALL

#: The margin of the radius-0 tests, in cells.
EPS = 1e-9

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


@ti.func
def _box_hit(y0, x0, y1, x1, ylo, yhi, xlo, xhi):
    """Whether the segment meets the closed box ``[ylo, yhi] x [xlo, xhi]`` (Liang-Barsky)."""
    t0, t1 = 0.0, 1.0
    dy, dx = y1 - y0, x1 - x0
    for k in ti.static(range(4)):
        p = ti.static((-1.0, 1.0, -1.0, 1.0)[k])
        dd = dy if k < 2 else dx
        o = y0 if k < 2 else x0
        # inside: p (o + t dd) <= q
        q = (-ylo if k == 0 else yhi) if k < 2 else (-xlo if k == 2 else xhi)
        q = q - p * o
        pd = p * dd
        if pd == 0.0:
            if q < 0.0:
                t0 = 2.0                                 # parallel and outside: no hit
        else:
            t = q / pd
            if pd > 0.0:
                t1 = ti.min(t1, t)
            else:
                t0 = ti.max(t0, t)
    return t0 <= t1


@ti.func
def _point_square(py, px, r, c):
    dy = ti.max(ti.abs(py - r) - 0.5, 0.0)
    dx = ti.max(ti.abs(px - c) - 0.5, 0.0)
    return ti.sqrt(dy * dy + dx * dx)


@ti.func
def _point_segment(py, px, y0, x0, y1, x1):
    dy, dx = y1 - y0, x1 - x0
    t = ti.min(ti.max(((py - y0) * dy + (px - x0) * dx) / ti.max(dy * dy + dx * dx, 1e-300),
                      0.0), 1.0)
    ey, ex = py - (y0 + t * dy), px - (x0 + t * dx)
    return ti.sqrt(ey * ey + ex * ex)


@ti.func
def _near_square(y0, x0, y1, x1, fr, fc, radius):
    """Whether the segment comes closer than ``radius`` (> 0) to the square of centre
    ``(fr, fc)``: it meets the square, or its ends are that near the square, or the square's
    corners that near the segment."""
    hit = _box_hit(y0, x0, y1, x1, fr - 0.5, fr + 0.5, fc - 0.5, fc + 0.5)
    if not hit:
        d = ti.min(_point_square(y0, x0, fr, fc), _point_square(y1, x1, fr, fc))
        for k in ti.static(range(4)):
            sy, sx = ti.static((-0.5, -0.5, 0.5, 0.5)[k], (-0.5, 0.5, -0.5, 0.5)[k])
            d = ti.min(d, _point_segment(fr + sy, fc + sx, y0, x0, y1, x1))
        hit = d < radius - 1e-12
    return hit


@ti.func
def _is_wall(walls: ti.template(), r, c):
    wall = True
    if 0 <= r < walls.shape[0] and 0 <= c < walls.shape[1]:
        wall = walls[r, c] != 0
    return wall


@ti.func
def _wall_blocks(walls: ti.template(), y0, x0, y1, x1, r, c):
    """The radius-0 rule on the pieces of the region that wall cell ``(r, c)`` owns: its
    square's interior, the seams on its right and lower faces (a wall beyond; one box with
    the square), and its lower corners where a wall lies diagonally below (a pinch, or three
    or four walls around it: each such vertex has a diagonal pair of walls, so one of its
    upper two cells owns it)."""
    fr, fc = ti.cast(r, ti.f64), ti.cast(c, ti.f64)
    right, down = _is_wall(walls, r, c + 1), _is_wall(walls, r + 1, c)
    hit = _box_hit(y0, x0, y1, x1, fr - 0.5 + EPS, fr + 0.5 + ti.select(down, EPS, -EPS),
                   fc - 0.5 + EPS, fc + 0.5 + ti.select(right, EPS, -EPS))
    vr = fr + 0.5                                        # the lower face's row
    for k in ti.static(range(2)):
        side = ti.static((1, -1)[k])
        if not hit and _is_wall(walls, r + 1, c + side):
            vc = fc + 0.5 * side
            hit = _box_hit(y0, x0, y1, x1, vr - EPS, vr + EPS, vc - EPS, vc + EPS)
    return hit


@ti.func
def _blocked(walls: ti.template(), y0, x0, y1, x1, radius):
    """Whether the segment is blocked by the walls ``walls`` (nonzero; the outside is wall):
    with ``radius`` 0 by the union rule (:func:`_wall_blocks`), else by coming closer than
    ``radius`` to a wall square.  A point robot's segment whose ends lie inside one free
    square, or two sharing a face, is clear without a cell tested
    (:func:`_within_two_open_squares`); any other is tested on a band of cells along it
    (:func:`_band_blocked`)."""
    hit = False
    if not (radius == 0.0 and _within_two_open_squares(walls, y0, x0, y1, x1)):
        hit = _band_blocked(walls, y0, x0, y1, x1, radius)
    return hit


@ti.func
def _inside_open(walls: ti.template(), y, x, r, c):
    """Whether ``(y, x)`` lies inside free cell ``(r, c)``'s square, ``2 EPS`` from its faces."""
    return (not _is_wall(walls, r, c)) and ti.abs(y - r) < 0.5 - 2 * EPS and \
        ti.abs(x - c) < 0.5 - 2 * EPS


@ti.func
def _within_two_open_squares(walls: ti.template(), y0, x0, y1, x1):
    """Whether both ends lie inside free squares that are one or two sharing a face, ``2
    EPS`` from their outer faces: the two squares make a rectangle, convex and free, so the
    segment keeps ``2 EPS`` inside it and no part of the region (nor a margin of ``EPS``
    round its seams and corners) can meet it -- the rule's answer, unblocked, without
    testing a cell."""
    r0, c0 = ti.cast(ti.floor(y0 + 0.5), ti.i32), ti.cast(ti.floor(x0 + 0.5), ti.i32)
    r1, c1 = ti.cast(ti.floor(y1 + 0.5), ti.i32), ti.cast(ti.floor(x1 + 0.5), ti.i32)
    return ti.abs(r1 - r0) + ti.abs(c1 - c0) <= 1 and _inside_open(walls, y0, x0, r0, c0) and \
        _inside_open(walls, y1, x1, r1, c1)


@ti.func
def _band_blocked(walls: ti.template(), y0, x0, y1, x1, radius):
    """:func:`_blocked`'s test of the cells of a band along the segment: for each row (or
    column, along the longer axis) whose slab, widened by ``radius``, the segment crosses,
    the columns within ``radius + 0.5`` of the stretch inside that slab (both widened by a
    margin well above ``EPS``) -- every cell that can be that near, at a cost that grows
    with the segment's length, not its bounding box's area."""
    hit = False
    steep = ti.abs(y1 - y0) >= ti.abs(x1 - x0)
    a0, b0, a1, b1 = y0, x0, y1, x1                       # a: the long axis
    if not steep:
        a0, b0, a1, b1 = x0, y0, x1, y1
    if a1 < a0:
        a0, b0, a1, b1 = a1, b1, a0, b0
    reach = radius + 0.5 + 1e-6
    lo = ti.cast(ti.floor(a0 - reach + 0.5), ti.i32)
    hi = ti.cast(ti.floor(a1 + reach + 0.5), ti.i32)
    for i in range(lo, hi + 1):
        if not hit:
            # the segment's stretch within the slab |a - i| <= reach, as b's range
            s0, s1 = 0.0, 1.0
            da = a1 - a0
            if da > 0.0:
                s0 = ti.max(0.0, (i - reach - a0) / da)
                s1 = ti.min(1.0, (i + reach - a0) / da)
            bs0, bs1 = b0 + s0 * (b1 - b0), b0 + s1 * (b1 - b0)
            jlo = ti.cast(ti.floor(ti.min(bs0, bs1) - reach + 0.5), ti.i32)
            jhi = ti.cast(ti.floor(ti.max(bs0, bs1) + reach + 0.5), ti.i32)
            for j in range(jlo, jhi + 1):
                r, c = i, j
                if not steep:
                    r, c = j, i
                if not hit and _is_wall(walls, r, c):
                    if radius > 0.0:
                        hit = _near_square(y0, x0, y1, x1, ti.cast(r, ti.f64),
                                           ti.cast(c, ti.f64), radius)
                    else:
                        hit = _wall_blocks(walls, y0, x0, y1, x1, r, c)
    return hit


@ti.kernel
def _blocked_all(walls: nd2, seg: nd2, radius: ti.f64, out: nd1):
    for k in range(seg.shape[0]):
        out[k] = ti.cast(_blocked(walls, seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3], radius),
                         ti.u8)


def wall_mask(scene):
    """The walls a segment of ``scene`` is tested against: those a body's scene was made from
    (``meta["walls"]``, :meth:`.Scene.with_radius`), else the scene's own."""
    return np.ascontiguousarray(scene.meta.get("walls", scene.kind == WALL)).astype(np.uint8)


def blocked(scene, a, b, radius=None):
    """Whether each segment ``a[k] -> b[k]`` (``(n, 2)`` points in cell units) is blocked by
    the walls of ``scene`` (:func:`wall_mask`), keeping ``radius`` from them (default: the
    scene's ``meta["radius"]``, 0 for a point robot): a boolean array."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    if not len(a):
        return np.zeros(0, dtype=bool)
    radius = float(scene.meta.get("radius", 0.0) if radius is None else radius)
    out = ti.ndarray(ti.u8, shape=len(a))
    _blocked_all(backend.to_device(wall_mask(scene), ti.u8),
                 backend.to_device(np.ascontiguousarray(np.hstack([a, b])), ti.f64), radius, out)
    return out.to_numpy().astype(bool)
