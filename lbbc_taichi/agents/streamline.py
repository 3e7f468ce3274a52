"""Continuous paths down a harmonic field: streamlines of its gradient, every robot at once.

A robot at ``(y, x)`` (row, col in cell units; cell ``(r, c)`` is the square
``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``) moves down the field on its *half-cell grid*
(:func:`node_values`): nodes at every cell's centre, face midpoint and lattice point, a node
on a wall square's boundary holding the walls' value and any other the mean of the cells it
lies between.  ``V``, the value that must rise along every step, is that grid interpolated
bilinearly -- the cell centres' bilinear interpolation away from walls, and the walls' value
on the whole of every wall square, so that ``w = 0`` lies on the walls' faces, not their
centres (a thin wall holds it on both sides; a seam or pinch is wall too).  ``V`` is ``w``
for the complement, ``-u`` for the temperature and, for the log field, ``w`` itself in
scaled arithmetic without exp or log (each value ``m 2^e``, made on the host by
:func:`.scaled.from_log`; the four corners rescaled by the square's largest ``e``, two values
compared by their binary exponents, then their mantissas), so that the same kernel runs
where the device has no 64-bit exp or log (Vulkan).  The direction is the nodes' unit
central differences interpolated bilinearly: next to a wall it points away from it.

Steps are Heun's (the average of the directions at both ends) with an error estimate
``h |d1 - d2| / 2``: a step is taken when that is at most ``STEP_TOL`` cells, the two
directions lie within 120 degrees, ``V`` grows along it and the segment keeps off the walls
(the exact line-of-sight rule of :mod:`.sight`; ``meta["radius"]`` away from them for a
body's scene); otherwise it is cut (by a half, a quarter or an eighth for too large an
error, as the error asks, else by half), and after each success it grows by 2, 1.5 or 1.25
where its error leaves room (:func:`_grown`), between ``MIN_STEP`` and ``MAX_STEP``.  Where no step down to ``MIN_STEP`` works
-- the gradient vanishes (a saddle, or a flat of the temperature field) or a corner leaves
no room -- the robot goes to its cell's centre and takes one step of the grid's descent walk
(a legal 8-connected move to a lower key), a *fall-back* that the result counts; from there
the streamline goes on.  Since ``V`` rises along every streamline stretch and every
fall-back enters a cell of lower key than the last one's, a robot never loops.  It ends on
the centre of the first goal cell it enters.

One launch traces every curve and records each into the room it was given (:func:`trace`);
a curve that needs more is traced again into exactly its size.
"""

import numpy as np
import taichi as ti

from .. import backend
from ..backend import THREAD_STRIDE
from ..errors import LbbcError
from ..representation import descent_key, field_values, finite_cost
from ..scene import GOAL, WALL
from ..solvers.scaled import from_log, normalised, power_of_two
from .behaviours import Params, coldest, d_col, d_row, legal_moves
from .sight import _blocked, wall_mask

#: The largest error estimate a step may have, in cells.
STEP_TOL = 0.05
#: Step bounds, in cells.
MIN_STEP, MAX_STEP = 1e-3, 1.0
#: The largest value a field cell holds for a wall (fast math: no infinities on the device).
BIG = 1e300
#: Curve states.
RUNNING, DONE, STUCK, TIMEOUT = range(4)
CURVE_STATUS = ("moving", "reached", "stuck", "timeout")

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)
nd3 = ti.types.ndarray(ndim=3)
#: What every curve of one call reads: the field on the half-cell grid (``val``, and ``ex``
#: its exponents for a log field), its unit directions (``grad``), the grid walk's key
#: (``cost``), the cells' kinds, the wall squares and the legal moves; the field's value
#: beyond the grid (``outside``, ``outside_e``), the body's radius and the points a curve
#: may take.
FieldMap = ti.types.argpack(val=nd2, ex=nd2, grad=nd3, cost=nd2, kind=nd2, walls=nd2, moves=nd2,
                            outside=ti.f64, outside_e=ti.i32, radius=ti.f64, max_points=ti.i32)


@ti.func
def _half_square(y, x):
    """The half-cell square holding ``(y, x)`` (:func:`node_values`' nodes): its first
    node's index and the point's place in it, each in [0, 1)."""
    ny, nx = 2.0 * y, 2.0 * x                  # exact, and so is each fraction below: no
    i0, j0 = ti.cast(ti.floor(ny), ti.i32), ti.cast(ti.floor(nx), ti.i32)   # rounding a
    return i0 + 2, j0 + 2, ny - i0, nx - j0    # device's fast math could reorder


@ti.func
def _corner(val: ti.template(), ex: ti.template(), r, c, outside, outside_e,
            logscale: ti.template()):
    """A node's ``(value, exponent)``; ``(outside, outside_e)`` beyond the grid (the
    exponent read only for a log field: ``ex`` is a placeholder otherwise)."""
    v, e = outside, outside_e
    if 0 <= r < val.shape[0] and 0 <= c < val.shape[1]:
        v = val[r, c]
        if ti.static(logscale):
            e = ex[r, c]
    return v, e


@ti.func
def _interp(val: ti.template(), ex: ti.template(), y, x, outside, outside_e,
            logscale: ti.template()):
    """``V``, the bilinear interpolation at ``(y, x)``, as ``(s, e)``: ``s`` itself (``e`` 0)
    for a field of plain values; for a log field (``val`` the mantissas, ``ex`` the
    exponents, :func:`.scaled.from_log`) ``w = s 2^e``, the corners rescaled by their
    largest exponent."""
    i0, j0, fy, fx = _half_square(y, x)
    a, ea = _corner(val, ex, i0, j0, outside, outside_e, logscale)
    b, eb = _corner(val, ex, i0, j0 + 1, outside, outside_e, logscale)
    c, ec = _corner(val, ex, i0 + 1, j0, outside, outside_e, logscale)
    d, ed = _corner(val, ex, i0 + 1, j0 + 1, outside, outside_e, logscale)
    top = 0
    if ti.static(logscale):
        top = ti.max(ti.max(ea, eb), ti.max(ec, ed))
        a, b = a * power_of_two(ea - top, True), b * power_of_two(eb - top, True)
        c, d = c * power_of_two(ec - top, True), d * power_of_two(ed - top, True)
    return (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d), top


@ti.func
def _rises(s1, e1, s0, e0, logscale: ti.template()):
    """Whether ``V`` at the second point, ``(s1, e1)``, exceeds ``(s0, e0)``: for a log
    field ``s 2^e`` compared by the binary exponent of the product, then its mantissa (a
    zero's exponent below every other's)."""
    up = s1 > s0
    if ti.static(logscale):
        m1, k1 = normalised(s1, e1, True)
        m0, k0 = normalised(s0, e0, True)
        up = k1 > k0 or (k1 == k0 and m1 > m0)
    return up


@ti.func
def _direction(grad: ti.template(), y, x):
    """The unit ascent direction at ``(y, x)``, the bilinear interpolation of the half-cell
    nodes' unit directions (:func:`node_values`), and whether there is one."""
    i0, j0, fy, fx = _half_square(y, x)
    gy, gx = 0.0, 0.0
    for k in ti.static(range(4)):
        di, dj = ti.static(k // 2, k % 2)
        r, c = i0 + di, j0 + dj
        wgt = (fy if di else 1.0 - fy) * (fx if dj else 1.0 - fx)
        if 0 <= r < grad.shape[0] and 0 <= c < grad.shape[1]:
            gy += wgt * ti.cast(grad[r, c, 0], ti.f64)
            gx += wgt * ti.cast(grad[r, c, 1], ti.f64)
    norm = ti.sqrt(gy * gy + gx * gx)
    ok = norm > 1e-13
    inv = 1.0 / ti.max(norm, 1e-300)
    return ti.select(ok, gy * inv, 0.0), ti.select(ok, gx * inv, 0.0), ok


@ti.func
def _grown(err):
    """What a taken step's size is multiplied by for its successor: a Heun step's error
    grows as the square of its size, so by 2, 1.5 or 1.25 where ``err`` is at most 0.2,
    0.35 or 0.5 of ``STEP_TOL`` (the next error then about 0.8 of it), else 1 -- chosen by
    thresholds on the error, not a square root, so alike on every device."""
    grow = 1.0
    if err <= 0.2 * STEP_TOL:
        grow = 2.0
    elif err <= 0.35 * STEP_TOL:
        grow = 1.5
    elif err <= 0.5 * STEP_TOL:
        grow = 1.25
    return grow


@ti.func
def _cut(err):
    """What a step refused for its error is multiplied by: a half where a half brings the
    error within ``STEP_TOL`` (at most 4 times it), else a quarter, or an eighth."""
    return ti.select(err <= 4.0 * STEP_TOL, 0.5, ti.select(err <= 16.0 * STEP_TOL, 0.25, 0.125))


@ti.func
def _cell(y, x):
    return ti.cast(ti.floor(y + 0.5), ti.i32), ti.cast(ti.floor(x + 0.5), ti.i32)


@ti.func
def _emit(pts: ti.template(), offset: ti.template(), i, n, y, x, record: ti.template()):
    """Point ``n`` of robot ``i`` at ``(y, x)``: with ``record`` into ``pts[offset[i, 0] +
    n]``, while ``n`` is below the robot's room, ``offset[i, 1]``.  Returns ``n + 1``."""
    if ti.static(record):
        if n < offset[i, 1]:
            k = offset[i, 0] + n
            pts[k, 0] = y
            pts[k, 1] = x
    return n + 1


# long: one thread's whole curve: the step control and the grid walk's fall-back share the
# curve's state (y, x, h, n) in registers.
@ti.kernel
def _trace(m: FieldMap, starts: nd2, offset: nd2, pts: nd2, out: nd2, logscale: ti.template(),
           record: ti.template()):
    """Every robot's streamline on the map ``m``: ``out[i] = (points, status, fall-backs)``;
    with ``record`` its points from ``pts[offset[i, 0]]`` on, as many as its room
    ``offset[i, 1]`` holds (the count goes on beyond it)."""
    for q in range(starts.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            y, x = ti.cast(starts[i, 0], ti.f64), ti.cast(starts[i, 1], ti.f64)
            n = _emit(pts, offset, i, 0, y, x, record)
            state, falls = RUNNING, 0
            h = MAX_STEP
            v0, e0, known = 0.0, 0, False          # V where the curve is, once known
            while state == RUNNING:
                r, c = _cell(y, x)
                if m.kind[r, c] == GOAL:
                    if y != ti.cast(r, ti.f64) or x != ti.cast(c, ti.f64):
                        n = _emit(pts, offset, i, n, ti.cast(r, ti.f64), ti.cast(c, ti.f64), record)
                    state = DONE
                elif n >= m.max_points - 3:
                    state = TIMEOUT
                else:
                    moved = False
                    if not known:
                        v0, e0 = _interp(m.val, m.ex, y, x, m.outside, m.outside_e, logscale)
                    known = False
                    d1y, d1x, ok1 = _direction(m.grad, y, x)
                    if not ok1:
                        h = 0.0
                    while not moved and h >= MIN_STEP:
                        d2y, d2x, ok2 = _direction(m.grad, y + h * d1y, x + h * d1x)
                        err = 0.5 * h * ti.sqrt((d1y - d2y) ** 2 + (d1x - d2x) ** 2)
                        sy, sx = 0.5 * (d1y + d2y), 0.5 * (d1x + d2x)
                        if not ok2:
                            sy, sx = d1y, d1x
                        ny, nx = y + h * sy, x + h * sx
                        v1, e1 = _interp(m.val, m.ex, ny, nx, m.outside, m.outside_e, logscale)
                        ahead = sy * sy + sx * sx >= 0.25        # d1, d2 within 120 degrees
                        if err <= STEP_TOL and ahead and _rises(v1, e1, v0, e0, logscale) and \
                                not _blocked(m.walls, y, x, ny, nx, m.radius):
                            y, x, v0, e0 = ny, nx, v1, e1
                            moved = known = True
                            h = ti.min(MAX_STEP, h * _grown(err))
                        elif err > STEP_TOL:
                            h *= _cut(err)
                        else:
                            h *= 0.5
                    if moved:
                        n = _emit(pts, offset, i, n, y, x, record)
                    else:                                   # the grid walk's step from the centre
                        falls += 1
                        h = MAX_STEP
                        cy, cx = ti.cast(r, ti.f64), ti.cast(c, ti.f64)
                        if y != cy or x != cx:
                            if _blocked(m.walls, y, x, cy, cx, m.radius):
                                state = STUCK
                            else:
                                y, x = cy, cx
                                n = _emit(pts, offset, i, n, y, x, record)
                        if state == RUNNING:
                            d, best = coldest(m.moves, m.cost, r, c)
                            ty = ti.cast(r + d_row(d), ti.f64)
                            tx = ti.cast(c + d_col(d), ti.f64)
                            if d < 0 or best >= m.cost[r, c]:
                                state = STUCK
                            elif _blocked(m.walls, y, x, ty, tx, m.radius):
                                state = STUCK
                            else:
                                y, x = ty, tx
                                n = _emit(pts, offset, i, n, y, x, record)
            out[i, 0] = n
            out[i, 1] = state
            out[i, 2] = falls


def _scaled(values, logscale):
    """``(mantissas, exponents)`` of an array: of ``w`` from its logs (:func:`.scaled.from_log`)
    for a log field, else the values themselves (``-BIG`` for ``-inf``) and exponent 0."""
    if logscale:
        return from_log(values)
    v = np.where(np.isfinite(values), values, -BIG).astype(np.float64)
    return v, np.zeros(v.shape, dtype=np.int32)


def _mean(parts, logscale):
    """The mean of scaled numbers ``[(m, e), ...]``, at their largest exponent (rescaling by
    powers of two is exact)."""
    if not logscale:
        return sum(m for m, _ in parts) / len(parts), parts[0][1]
    top = np.maximum.reduce([e for _, e in parts])
    return sum(np.ldexp(m, e - top) for m, e in parts) / len(parts), top


def _lowest_wall(parts, logscale):
    """``(wall, m, e)``: whether any of ``[(m, e, wall), ...]`` is a wall, and the lowest
    wall's value (values from :func:`_scaled`: a log field's mantissas normalised, so
    ordered by exponent, then mantissa)."""
    have, low_m, low_e = np.zeros(parts[0][0].shape, dtype=bool), parts[0][0], parts[0][1]
    for m, e, wall in parts:
        lower = (e < low_e) | ((e == low_e) & (m < low_m)) if logscale else m < low_m
        take = wall & (~have | lower)
        low_m, low_e, have = np.where(take, m, low_m), np.where(take, e, low_e), have | wall
    return have, low_m, low_e


def node_values(scene, value, outside, logscale):
    """``(mantissas, exponents, directions)``: the half-cell grid of ``value`` (on the
    host, so that every device interpolates the same numbers), ``(2 H + 3, 2 W + 3)``, node
    ``(2 i + 2, 2 j + 2)`` the centre of cell ``(i, j)``, the others every face's midpoint
    and every lattice point, one ring of cells beyond the grid at ``outside`` (walls).

    A node on the boundary of a wall square (a face or a lattice point of one) takes the
    lowest value of the walls there; any other node the mean of the cells it lies between
    (for a log field, of ``w``, in scaled arithmetic).  Interpolated bilinearly over the
    half-cell squares this is the cell centres' bilinear interpolation wherever the four
    centres round a point are open (its restriction to each half square has the same
    corner values), and it holds the walls' value on the whole of every wall square -- so a
    thin wall is a wall from both sides, a seam or a pinch is one too, and the field's zero
    (for ``w``) lies on the walls' faces, not their centres.  ``directions`` (float32, a
    unit vector each): a node's central difference over its four neighbours (the edge's own
    node beyond the grid), 0 where it vanishes."""
    fixed = float(outside) if np.isfinite(outside) else -np.inf
    m, e = _scaled(np.pad(np.asarray(value, dtype=np.float64), 1, constant_values=fixed),
                   logscale)
    wall = np.pad(scene.kind == WALL, 1, constant_values=True)
    h, w = m.shape
    nm, ne = np.empty((2 * h - 1, 2 * w - 1)), np.empty((2 * h - 1, 2 * w - 1), dtype=np.int32)
    nm[::2, ::2], ne[::2, ::2] = m, e
    lo, hi, every = slice(None, -1), slice(1, None), slice(None)     # a cell, the next one
    for at, cells in (((slice(None, None, 2), slice(1, None, 2)), [(every, lo), (every, hi)]),
                      ((slice(1, None, 2), slice(None, None, 2)), [(lo, every), (hi, every)]),
                      ((slice(1, None, 2), slice(1, None, 2)),
                       [(lo, lo), (lo, hi), (hi, lo), (hi, hi)])):
        parts = [(m[c], e[c], wall[c]) for c in cells]
        have, low_m, low_e = _lowest_wall(parts, logscale)
        mean_m, mean_e = _mean([(pm, pe) for pm, pe, _ in parts], logscale)
        nm[at], ne[at] = np.where(have, low_m, mean_m), np.where(have, low_e, mean_e)
    pm, pe = np.pad(nm, 1, mode="edge"), np.pad(ne, 1, mode="edge")
    around = [(pm[2:, 1:-1], pe[2:, 1:-1]), (pm[:-2, 1:-1], pe[:-2, 1:-1]),
              (pm[1:-1, 2:], pe[1:-1, 2:]), (pm[1:-1, :-2], pe[1:-1, :-2])]
    if logscale:
        top = np.maximum.reduce([ne] + [x for _, x in around])
        s, n, ea, wa = (np.ldexp(a, x - top) for a, x in around)
    else:
        s, n, ea, wa = (a for a, _ in around)
    gy, gx = s - n, ea - wa
    norm = np.hypot(gy, gx)
    ok = norm > 1e-13
    inv = np.where(ok, 1.0 / np.where(ok, norm, 1.0), 0.0)
    d = np.stack([gy * inv, gx * inv], axis=-1).astype(np.float32)
    return nm, ne, d


def trace(scene, key, value, outside, logscale, starts, max_points, memory=1 << 30,
          record=True, room=None):
    """Streamlines from ``starts`` (cells): ``(curves, status, fallbacks)`` -- a list of
    ``(k, 2)`` float64 arrays, a status name and a fall-back count per robot (without
    ``record``, statuses and fall-backs only: ``curves`` is ``None``).

    ``key`` is the field's descent key (lower toward the goal, walls high) for the grid
    walk's steps; ``value`` what rises toward the goal (``log w``, ``w`` or ``-u``) on every
    cell, walls included, ``outside`` its value beyond the grid.  A scene made by
    :meth:`.Scene.with_radius` keeps every segment ``meta["radius"]`` from the walls it
    was made from (``meta["walls"]``).

    With ``room`` (points, one number a robot) one launch traces every curve and records
    those that fit their room; those that do not, counted all the same, are traced again
    into exactly their size.  Without it, one launch counts and a second records.  More
    than ``memory`` bytes of points in all is an error.
    """
    starts = np.asarray(starts, dtype=np.int32).reshape(-1, 2)
    n = len(starts)
    if n == 0:
        return [], [], np.zeros(0, dtype=np.int64)
    kind = backend.kernel_array(scene.kind, np.uint8)
    radius = float(scene.meta.get("radius", 0.0))
    walls = backend.kernel_array(wall_mask(scene), np.uint8)
    moves = ti.ndarray(ti.u8, shape=scene.shape)
    legal_moves(kind, moves)
    nm, ne, directions = node_values(scene, value, outside, logscale)
    val, grad = backend.kernel_array(nm, np.float64), backend.kernel_array(directions, np.float32)
    ex = backend.kernel_array(ne if logscale else np.zeros((1, 1)), np.int32)
    (outside,), (outside_e,) = (x.tolist() for x in _scaled(np.array([outside]), logscale))
    cost = backend.kernel_array(finite_cost(key, np.float64), np.float64)
    field_map = FieldMap(val=val, ex=ex, grad=grad, cost=cost, kind=kind, walls=walls,
                         moves=moves, outside=outside, outside_e=outside_e, radius=radius,
                         max_points=max_points)

    def launch(some, rooms, rec):
        """Trace the curves from ``some``, recording each into ``rooms`` points of its own."""
        out = ti.ndarray(ti.i32, shape=(len(some), 3))
        first = np.concatenate([[0], np.cumsum(rooms)[:-1]])
        offset = backend.kernel_array(np.stack([first, rooms], axis=1), np.int32)
        pts = backend.empty((max(int(np.sum(rooms)), 1), 2), np.float64)
        _trace(field_map, backend.to_device(some, ti.i32), offset, pts, out, logscale, rec)
        return backend.host(pts), first, out.to_numpy()

    def too_many(total):
        if 16 * total > memory:
            raise LbbcError(f"smooth: {n} curves of {total:,} points take "
                            f"{16 * total / 2**20:.0f} MiB, more than memory="
                            f"{memory / 2**20:.0f} MiB; expected fewer agents or a larger memory")

    if not record or room is None:
        _, _, res = launch(starts, np.zeros(n, dtype=np.int64), False)
        if not record:
            return None, [CURVE_STATUS[s] for s in res[:, 1]], res[:, 2].astype(np.int64)
        room = res[:, 0].astype(np.int64)
    room = np.broadcast_to(np.asarray(room, dtype=np.int64), (n,))
    if 16 * int(room.sum()) > memory:                 # less room; what does not fit, again
        room = room * (memory // 16) // int(room.sum())
    flat, first, res = launch(starts, room, True)
    counts = res[:, 0].astype(np.int64)
    too_many(int(counts.sum()))
    curves = [flat[a:a + k] for a, k in zip(first, counts)]
    again = np.flatnonzero(counts > room)
    if len(again):
        flat, first, _ = launch(starts[again], counts[again], True)
        for k, a, m in zip(again, first, counts[again]):
            curves[k] = flat[a:a + m]
    return curves, [CURVE_STATUS[s] for s in res[:, 1]], res[:, 2].astype(np.int64)


#: Points a curve may hold per step a grid walk may take (``plan``'s ``max_steps``): its
#: steps are at most ``MAX_STEP`` and, near corners, shorter.
CURVE_POINTS_PER_STEP = 16
#: The room a curve gets for its points, per step of its grid walk and beyond them, in the
#: one launch that records them all (:func:`trace`; maze512's curves, whose
#: 1-wide corridors turn every few cells, take about 3 a step); a curve that needs more is
#: traced again, not cut.
ROOM_PER_STEP, ROOM_EXTRA = 4, 64


def curves_from(scene, u, representation, starts, reachable, max_points, memory,
                 record=True, room=None):
    """The curves of :func:`plan`'s ``smooth=True`` (unreachable starts: one point,
    ``unreachable``); without ``record`` only their statuses and fall-backs (``curves``
    ``None``)."""
    values, rep = field_values(u, representation)
    if rep == "log":
        value, outside = values, (np.log(1.0 - scene.outside) if scene.outside < 1 else -np.inf)
    elif rep == "complement":
        value, outside = values, 1.0 - scene.outside
    else:
        value, outside = -values, -scene.outside
    key = descent_key(values, rep)
    idx = np.flatnonzero(reachable)
    curves, status, falls = trace(scene, key, value, outside, rep == "log", starts[idx],
                                  max_points, memory, record,
                                  None if room is None else np.asarray(room)[idx])
    if not record:
        out_s = np.full(len(starts), "unreachable", dtype=object)
        out_s[idx] = status
        out_f = np.zeros(len(starts), dtype=np.int64)
        out_f[idx] = falls
        return None, out_s.tolist(), out_f
    out_c = [np.asarray([s], dtype=np.float64) for s in starts]
    out_s, out_f = ["unreachable"] * len(starts), np.zeros(len(starts), dtype=np.int64)
    for k, i in enumerate(idx):
        out_c[i], out_s[i], out_f[i] = curves[k], status[k], falls[k]
    return out_c, out_s, out_f


def curve_statuses(scene, u, starts, representation=None):
    """The status of the streamline (:func:`plan`'s ``smooth=True``) from each of
    ``starts``, without keeping its points: a list of names (``reached``, ``stuck``,
    ``timeout``), and the fall-back counts."""
    scene.require_goal()
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    steps = Params().resolved(scene.shape).max_steps
    _, status, falls = curves_from(scene, u, representation, starts,
                                    np.ones(len(starts), dtype=bool),
                                    CURVE_POINTS_PER_STEP * (steps + 1), 0, record=False)
    return status, falls
