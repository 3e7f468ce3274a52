"""Continuous paths down a harmonic field: streamlines of its gradient, every robot at once.

A robot at ``(y, x)`` (row, col in cell units; cell ``(r, c)`` is the square
``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``) moves along the unit vector of the field's
gradient, interpolated bilinearly between the cell centres' central differences
(:func:`centre_gradients`; of ``log w`` for the log field, each neighbour's ``w`` relative
to the cell's own, so nothing underflows).  ``V``, the value that must rise along every
step, is the field interpolated bilinearly: ``w`` for the complement, ``-u`` for the
temperature and, for the log field, ``w`` itself in scaled arithmetic without exp or log
(each cell's ``w = m 2^e``, ``m`` in ``[1, 2)`` and ``e`` an integer, made on the host by
:func:`.scaled.from_log`; the four corners rescaled by the square's largest ``e``, and two
values compared by their binary exponents, then their mantissas), so that the same kernel runs where the device has
no 64-bit exp or log (Vulkan).  Walls hold ``w = 0``.

Steps are Heun's (the average of the directions at both ends) with an error estimate
``h |d1 - d2| / 2``: a step is taken when that is at most ``STEP_TOL`` cells, ``V`` grows
along it and the segment keeps off the walls (the exact line-of-sight rule of :mod:`.sight`;
``meta["radius"]`` away from them for a body's scene); otherwise the step is halved,
and it grows ``GROWTH`` times after each success, between ``MIN_STEP`` and ``MAX_STEP``.  Where no step below ``MIN_STEP`` works -- the gradient
vanishes (a saddle, or a flat of the temperature field) or a corner leaves no room -- the
robot goes to its cell's centre and takes one step of the grid's descent walk (a legal
8-connected move to a lower key), a *fall-back* that the result counts; from there the
streamline goes on.  Since ``V`` rises along every streamline stretch and every fall-back
enters a cell of lower key than the last one's, a robot never loops.  It ends on the centre
of the first goal cell it enters.

Two launches of the same integration: the first counts each curve's points, the second
writes them into one buffer of exactly that size.
"""

import numpy as np
import taichi as ti

from .. import backend
from ..errors import LbbcError
from ..scene import GOAL, WALL
from ..solvers.scaled import from_log, normalised, power_of_two
from .behaviours import coldest, d_col, d_row, legal_moves
from .sight import _blocked, wall_mask
from .swarm import finite_cost

#: The largest error estimate a step may have, in cells.
STEP_TOL = 0.05
#: A taken step's successor may be this much longer.
GROWTH = 2.0
#: Taichi 1.7.4's CPU backend hands a parallel loop to threads in runs of 512 iterations:
#: a loop of ``512 n`` iterations whose first of every 512 traces robot ``q // 512`` puts
#: each robot on its own thread.
THREAD_STRIDE = 512
#: Step bounds, in cells.
MIN_STEP, MAX_STEP = 1e-3, 0.5
#: The largest value a field cell holds for a wall (fast math: no infinities on the device).
BIG = 1e300
#: Curve states.
RUNNING, DONE, STUCK, TIMEOUT = range(4)
CURVE_STATUS = ("moving", "reached", "stuck", "timeout")

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)
nd3 = ti.types.ndarray(ndim=3)


def centre_gradients(scene, value, outside, logscale):
    """``(H, W, 2)``: the field's central-difference gradient at each open cell's centre
    (``grad log w`` for a log field, each neighbour's ``w`` relative to the cell's own), 0 on
    walls and on cells the field does not reach."""
    v = np.where(np.isfinite(value), np.asarray(value, dtype=np.float64), -np.inf)
    pad = np.pad(v, 1, constant_values=outside if np.isfinite(outside) else -np.inf)
    centre = pad[1:-1, 1:-1]
    with np.errstate(invalid="ignore", over="ignore"):
        if logscale:
            rel = [np.exp(n - centre) for n in (pad[2:, 1:-1], pad[:-2, 1:-1], pad[1:-1, 2:],
                                                pad[1:-1, :-2])]
            gy, gx = 0.5 * (rel[0] - rel[1]), 0.5 * (rel[2] - rel[3])
        else:
            gy = 0.5 * (pad[2:, 1:-1] - pad[:-2, 1:-1])
            gx = 0.5 * (pad[1:-1, 2:] - pad[1:-1, :-2])
    ok = (scene.kind != WALL) & np.isfinite(centre)
    g = np.stack([np.where(ok, gy, 0.0), np.where(ok, gx, 0.0)], axis=-1)
    return np.ascontiguousarray(np.nan_to_num(g, nan=0.0, posinf=0.0, neginf=0.0))


@ti.func
def _corner(val: ti.template(), ex: ti.template(), r, c, outside, outside_e):
    """A cell centre's ``(value, exponent)``; ``(outside, outside_e)`` beyond the grid."""
    v, e = outside, outside_e
    if 0 <= r < val.shape[0] and 0 <= c < val.shape[1]:
        v, e = val[r, c], ex[r, c]
    return v, e


@ti.func
def _interp(val: ti.template(), ex: ti.template(), y, x, outside, outside_e,
            logscale: ti.template()):
    """``V``, the bilinear interpolation at ``(y, x)``, as ``(s, e)``: ``s`` itself (``e`` 0)
    for a field of plain values; for a log field (``val`` the mantissas, ``ex`` the
    exponents, :func:`.scaled.from_log`) ``w = s 2^e``, the corners rescaled by their
    largest exponent."""
    i0, j0 = ti.cast(ti.floor(y), ti.i32), ti.cast(ti.floor(x), ti.i32)
    fy, fx = y - i0, x - j0
    a, ea = _corner(val, ex, i0, j0, outside, outside_e)
    b, eb = _corner(val, ex, i0, j0 + 1, outside, outside_e)
    c, ec = _corner(val, ex, i0 + 1, j0, outside, outside_e)
    d, ed = _corner(val, ex, i0 + 1, j0 + 1, outside, outside_e)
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
    """The unit ascent direction at ``(y, x)``, the bilinear interpolation of the centres'
    central-difference gradients (:func:`centre_gradients`), and whether there is one."""
    i0, j0 = ti.cast(ti.floor(y), ti.i32), ti.cast(ti.floor(x), ti.i32)
    fy, fx = y - i0, x - j0
    gy, gx = 0.0, 0.0
    for k in ti.static(range(4)):
        di, dj = ti.static(k // 2, k % 2)
        r, c = i0 + di, j0 + dj
        wgt = (fy if di else 1.0 - fy) * (fx if dj else 1.0 - fx)
        if 0 <= r < grad.shape[0] and 0 <= c < grad.shape[1]:
            gy += wgt * grad[r, c, 0]
            gx += wgt * grad[r, c, 1]
    norm = ti.sqrt(gy * gy + gx * gx)
    ok = norm > 1e-13
    inv = 1.0 / ti.max(norm, 1e-300)
    return ti.select(ok, gy * inv, 0.0), ti.select(ok, gx * inv, 0.0), ok


@ti.func
def _cell(y, x):
    return ti.cast(ti.floor(y + 0.5), ti.i32), ti.cast(ti.floor(x + 0.5), ti.i32)


@ti.func
def _emit(pts: ti.template(), offset: ti.template(), i, n, y, x, record: ti.template()):
    if ti.static(record):
        k = offset[i] + n
        pts[k, 0] = y
        pts[k, 1] = x
    return n + 1


@ti.kernel
def _trace(val: nd2, ex: nd2, grad: nd3, cost: nd2, kind: nd2, walls: nd2, moves: nd2, starts: nd2,
           offset: nd1, pts: nd2, out: nd2, max_points: ti.i32, outside: ti.f64,
           outside_e: ti.i32, radius: ti.f64,
           logscale: ti.template(), record: ti.template()):
    """Every robot's streamline: ``out[i] = (points, status, fall-backs)``; with ``record``
    its points from ``pts[offset[i]]`` on."""
    for q in range(starts.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            y, x = ti.cast(starts[i, 0], ti.f64), ti.cast(starts[i, 1], ti.f64)
            n = _emit(pts, offset, i, 0, y, x, record)
            state, falls = RUNNING, 0
            h = MAX_STEP
            while state == RUNNING:
                r, c = _cell(y, x)
                if kind[r, c] == GOAL:
                    if y != ti.cast(r, ti.f64) or x != ti.cast(c, ti.f64):
                        n = _emit(pts, offset, i, n, ti.cast(r, ti.f64), ti.cast(c, ti.f64), record)
                    state = DONE
                elif n >= max_points - 3:
                    state = TIMEOUT
                else:
                    moved = False
                    v0, e0 = _interp(val, ex, y, x, outside, outside_e, logscale)
                    while not moved and h >= MIN_STEP:
                        d1y, d1x, ok1 = _direction(grad, y, x)
                        if not ok1:
                            h = 0.0
                        else:
                            d2y, d2x, ok2 = _direction(grad, y + h * d1y, x + h * d1x)
                            err = 0.5 * h * ti.sqrt((d1y - d2y) ** 2 + (d1x - d2x) ** 2)
                            sy, sx = 0.5 * (d1y + d2y), 0.5 * (d1x + d2x)
                            if not ok2:
                                sy, sx = d1y, d1x
                            ny, nx = y + h * sy, x + h * sx
                            v1, e1 = _interp(val, ex, ny, nx, outside, outside_e, logscale)
                            if err <= STEP_TOL and _rises(v1, e1, v0, e0, logscale) and not _blocked(walls, y, x, ny, nx, radius):
                                y, x = ny, nx
                                moved = True
                                h = ti.min(MAX_STEP, GROWTH * h)
                            else:
                                h *= 0.5
                    if moved:
                        n = _emit(pts, offset, i, n, y, x, record)
                    else:                                   # the grid walk's step from the centre
                        falls += 1
                        h = MAX_STEP
                        cy, cx = ti.cast(r, ti.f64), ti.cast(c, ti.f64)
                        if y != cy or x != cx:
                            if _blocked(walls, y, x, cy, cx, radius):
                                state = STUCK
                            else:
                                y, x = cy, cx
                                n = _emit(pts, offset, i, n, y, x, record)
                        if state == RUNNING:
                            d, best = coldest(moves, cost, r, c)
                            ty = ti.cast(r + d_row(d), ti.f64)
                            tx = ti.cast(c + d_col(d), ti.f64)
                            if d < 0 or best >= cost[r, c]:
                                state = STUCK
                            elif _blocked(walls, y, x, ty, tx, radius):
                                state = STUCK
                            else:
                                y, x = ty, tx
                                n = _emit(pts, offset, i, n, y, x, record)
            out[i, 0] = n
            out[i, 1] = state
            out[i, 2] = falls


def trace(scene, key, value, outside, logscale, starts, max_points, memory=1 << 30,
          record=True):
    """Streamlines from ``starts`` (cells): ``(curves, status, fallbacks)`` -- a list of
    ``(k, 2)`` float64 arrays, a status name and a fall-back count per robot (without
    ``record``, only the first, counting, launch: ``curves`` is ``None``).

    ``key`` is the field's descent key (lower toward the goal, walls high) for the grid
    walk's steps; ``value`` what rises toward the goal (``log w``, ``w`` or ``-u``) on every
    cell, walls included, ``outside`` its value beyond the grid.  A scene made by
    :meth:`.Scene.with_radius` keeps every segment ``meta["radius"]`` from the walls it
    was made from (``meta["walls"]``).
    """
    starts = np.asarray(starts, dtype=np.int32).reshape(-1, 2)
    n = len(starts)
    if n == 0:
        return [], [], np.zeros(0, dtype=np.int64)
    kind = backend.to_device(np.ascontiguousarray(scene.kind), ti.u8)
    radius = float(scene.meta.get("radius", 0.0))
    walls = backend.to_device(wall_mask(scene), ti.u8)
    moves = ti.ndarray(ti.u8, shape=scene.shape)
    legal_moves(kind, moves)
    grad = backend.to_device(centre_gradients(scene, value, outside, logscale), ti.f64)
    if logscale:
        m, e = from_log(value)
        (outside,), (outside_e,) = from_log([outside])
        val, ex = backend.to_device(m, ti.f64), backend.to_device(e, ti.i32)
    else:
        val = backend.to_device(np.where(np.isfinite(value), value, -BIG).astype(np.float64),
                                ti.f64)
        ex = ti.ndarray(ti.i32, shape=(1, 1))
        outside, outside_e = (float(outside) if np.isfinite(outside) else -BIG), 0
    cost = backend.to_device(finite_cost(key, np.float64), ti.f64)
    st = backend.to_device(starts, ti.i32)
    out = ti.ndarray(ti.i32, shape=(n, 3))
    offset = ti.ndarray(ti.i32, shape=n)
    dummy = ti.ndarray(ti.f64, shape=(1, 2))
    _trace(val, ex, grad, cost, kind, walls, moves, st, offset, dummy, out, max_points,
           float(outside), int(outside_e), radius, logscale, False)
    if not record:
        res = out.to_numpy()
        return None, [CURVE_STATUS[s] for s in res[:, 1]], res[:, 2].astype(np.int64)
    counts = out.to_numpy()[:, 0].astype(np.int64)
    if 16 * int(counts.sum()) > memory:
        raise LbbcError(f"smooth: {len(starts)} curves of {int(counts.sum()):,} points take "
                        f"{16 * int(counts.sum()) / 2**20:.0f} MiB, more than memory="
                        f"{memory / 2**20:.0f} MiB; expected fewer agents or a larger memory")
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32)
    offset.from_numpy(first)
    pts = ti.ndarray(ti.f64, shape=(max(int(counts.sum()), 1), 2))
    _trace(val, ex, grad, cost, kind, walls, moves, st, offset, pts, out, max_points,
           float(outside), int(outside_e), radius, logscale, True)
    flat, res = pts.to_numpy(), out.to_numpy()
    curves = [flat[a:a + k].copy() for a, k in zip(first, counts)]
    return curves, [CURVE_STATUS[s] for s in res[:, 1]], res[:, 2].astype(np.int64)

