"""Black-box multigrid (Dendy's BoxMG): ``mg`` (V-cycles) and ``mgcg`` (conjugate gradients
preconditioned by one symmetric V-cycle), for the temperature and the complement.

Levels.  Level 0 is the scene's 5-point system of its free cells; every coarser level
keeps every other point of the one above in each direction (standard coarsening: level
``l + 1`` has ``ceil(h / 2) x ceil(w / 2)`` points).  The prolongation ``P`` depends on
the operator (Dendy 1982): a point that is also a coarse point takes its value; a point
between two coarse points in a row interpolates them with weights from its stencil
collapsed onto that row (the column sums to its left and right over its diagonal less its
couplings up and down), and one between two in a column likewise; a point between four
solves its own equation for the values of its eight neighbours.  A fixed cell (wall, goal)
has no coupling, so the weights of its neighbours fall short of 1 beside it: the error is
zero there, on every level, and a one-cell wall cuts the interpolation across it.  The
coarse operators are Galerkin's ``P^T A P``: 9-point stencils, stored by their symmetric
half (centre, east, south, south-east, south-west).  A coarse point that no free cell
interpolates from is fixed.

V-cycle on ``A e = r`` from ``e = 0``: pre-smooth (one Gauss-Seidel sweep: level 0
red-black, exact for 5 points; a coarser level lexicographic, or by four colours
``(i % 2, j % 2)``, exact for 9 points), the residual restricted by ``P^T``, recurse, add
``P`` times the coarse correction, post-smooth in the reverse order: a symmetric operator,
a preconditioner for CG.  Level 0 fuses its passes where the data allow: its pre-smoothing
from ``e = 0`` is one pass (a black point's red neighbours are ``r / 4``), its residual is
then zero on black points and the black neighbours' sum on red ones, computed inside the
restriction (never stored), and the post-smoothing's black pass reads its red neighbours
as prolonged (the prolongation's value at a black point is overwritten unread, at a red
one read only there): two passes down and two up, where there were four and three.  The
coarsest level (at most ``COARSEST`` points a side) is solved with its inverse, computed at
set-up.  A grid too small for threads runs its whole
V-cycle in one serial launch (``_serial_cycle``, with the dot product CG needs next): a
launch costs about 60 us from Python, ten array arguments about 140.  A larger one runs
level 0 as two launches (down and up), a launch per level for each coarse level big enough
for threads, and the rest in one serial launch (``_coarse_cycle``); Taichi's CPU backend
spends about 100 us starting each parallel loop, more than a small level's whole sweep.
Every serial coarse level sweeps lexicographically; a parallel one on the CPU too, in bands
of rows on the threads (:func:`_bands`), and by four colours on the other backends.

Precision.  The V-cycle's arrays -- its correction, the weights, the
coarse levels' stencils and vectors -- are float32 whatever the runtime's precision, and so
is the coarse levels' arithmetic (level 0 adds the runtime's residual in its precision): it
is CG's preconditioner (or ``mg``'s correction), while the iterate, the residual and the
stopping rule stay in the runtime's precision.  A cycle
rounds its correction by about 1e-7, far below the 0.1 it leaves of the error, so the cycle
counts are those of float64 cycles and the converged field is exact as before; a cycle
moves about half the bytes, and the hierarchy holds a third fewer.  (Single-precision
multigrid inside double-precision CG: Kronbichler & Ljungkvist 2019, Goeddeke 2010.)

Every level lives in one padded array per quantity: level ``l``'s points ``(i, j)``,
``1 <= i <= h_l``, ``1 <= j <= w_l``, at ``offset_l + i (w_l + 2) + j``; the ring around them
is zero (no coupling, no weight), so no loop tests a border.

Stopping rule: ``max |r| / 4``, the largest change one Jacobi sweep would make at the
current iterate.  The paper's rule bounds the largest change of the last sweep, which
for Gauss-Seidel and SOR is about that (a point's update is its residual over 4, times
omega): both stop when the field no longer moves by ``tol``.  Unlike a small change of a
slowly converging sweep, a small residual also bounds the error: ``|e| <= |A^-1| |r|``.
"""

import os
import sys
import time
from dataclasses import replace

import numpy as np
import taichi as ti

from .. import backend
from .kernels import ITERATIONS_PER_THREAD, serial_sweeps
from .registry import Method, register
from .result import SolveResult

#: The coarsest level has at most this many points along a side (solved by its inverse).
COARSEST = 8
#: How a level's sweep orders its points: by colours (level 0 everywhere, and a coarse level
#: off the CPU), lexicographically in one serial loop, or in bands of rows on the CPU's threads.
COLOURS, SERIAL, BANDS = 0, 1, 2
#: A coarse level's sweep on threads cuts it into this many bands a thread (:func:`_bands`).
BANDS_A_THREAD = 4
#: Rows a lexicographic sweep updates side by side, each two points behind the one above
#: (which it must follow): the same order's result, with ``WAVE`` independent chains.
WAVE = 4
#: The default tolerance on ``max |r| / 4`` (checked against SuperLU in the tests: 1e-8).
DEFAULT_TOL = 1e-12
#: A hierarchy estimated at this many bytes or more says so on stderr before it is built.
SAY_BYTES = 1 << 30

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)

#: The V-cycle's arrays' type (see Precision above), in Taichi and numpy.
INNER, INNER_NP = ti.f32, np.float32


@ti.func
def _inner(v):
    """``v`` as stored in a V-cycle's array."""
    return ti.cast(v, INNER)


#: The eight neighbours' offsets, those along the row last: a lexicographic sweep waits on them.
NEAR = ((1, 0), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1), (0, 1), (0, -1))
#: Where a coarse coupling ``(di, dj)`` is stored (the symmetric half); slot ``INVERSE``
#: holds ``1 / A[q, q]`` (0 on a fixed point), so a sweep multiplies rather than divides.
SLOT = {(0, 0): 0, (0, 1): 1, (1, 0): 2, (1, 1): 3, (1, -1): 4}
INVERSE = 5
#: Coefficients stored a coarse point.
STRIDE = 6


# --- a level's operator: 5 points from the free mask (level 0), or a stored 9-point stencil

@ti.func
def _coupling(op: ti.template(), q, W, di: ti.template(), dj: ti.template(), five: ti.template()):
    """``-A[q, q + (di, dj)]`` (>= 0): level 0's in the runtime's precision, a coarse
    level's as stored (float32, which its sums keep: no conversions)."""
    if ti.static(five):
        out = 0.0
        if ti.static(di == 0 or dj == 0):
            out = ti.cast(op[q] * op[q + di * W + dj], float)
        return out
    elif ti.static((di, dj) in SLOT):
        return op[STRIDE * q + SLOT[(di, dj)]]
    else:
        return op[STRIDE * (q + di * W + dj) + SLOT[(-di, -dj)]]


@ti.func
def _centre(op: ti.template(), q, five: ti.template()):
    """``A[q, q]``; 0 on a fixed point."""
    if ti.static(five):
        return 4.0 * ti.cast(op[q], float)
    else:
        return op[STRIDE * q]


@ti.func
def _free(v, op: ti.template(), q, five: ti.template()):
    """``v`` on a free point, 0 on a fixed one, without a branch (a map's walls would make it
    mispredict).  A coarse level's fixed point has no couplings: ``v`` is 0 there already."""
    out = v
    if ti.static(five):
        out = v * ti.cast(op[q], float)
    return out


@ti.func
def _near(x: ti.template(), op: ti.template(), q, W, five: ti.template()):
    """``sum_k -A[q, k] x[k]`` over the neighbours.  On level 0 every neighbour counts: a
    fixed one holds the field's value there (its part of the right-hand side), or 0.  A
    coarse level's sum is float32, as its values are."""
    if ti.static(five):
        return x[q - 1] + x[q + 1] + x[q - W] + x[q + W]
    else:
        out = ti.cast(0.0, INNER)
        for k in ti.static(range(8)):
            di, dj = ti.static(NEAR[k])
            out += _coupling(op, q, W, di, dj, False) * x[q + di * W + dj]
        return out


@ti.func
def _colour_pass(x: ti.template(), b: ti.template(), op: ti.template(), o, h, w,
                 colour: ti.template(), five: ti.template()):
    """Relax every point of one colour: red-black ``(i + j) % 2`` on level 0, four colours
    ``(i % 2, j % 2)`` coarser."""
    W = w + 2
    if ti.static(five):
        for i in range(1, h + 1):
            j0 = 1 + (i + 1 + colour) % 2
            for t in range((w - j0 + 2) // 2):
                q = o + i * W + j0 + 2 * t
                x[q] = _inner(_free((b[q] + _near(x, op, q, W, True)) * 0.25, op, q, True))
    else:
        i0, j0 = 2 - colour // 2, 2 - colour % 2
        for s in range((h - i0 + 2) // 2):
            for t in range((w - j0 + 2) // 2):
                q = o + (i0 + 2 * s) * W + j0 + 2 * t
                x[q] = _inner((b[q] + _near(x, op, q, W, False)) * op[STRIDE * q + INVERSE])


@ti.func
def _rows(x: ti.template(), b: ti.template(), op: ti.template(), o, w, lo, hi,
          reverse: ti.template()):
    """One lexicographic Gauss-Seidel pass over rows ``lo .. hi`` of a coarse level (backwards
    for ``reverse``, which reads memory in order); ``WAVE`` rows at a time, each two points
    behind the row before it, which has then updated every neighbour the point reads new
    (the same result as row after row, bit for bit)."""
    W, n = w + 2, hi - lo + 1
    for p in range((n + WAVE - 1) // WAVE):
        for t in range(w + 2 * (WAVE - 1)):
            for k in ti.static(range(WAVE)):
                m, c = p * WAVE + k, t - 2 * k
                if m < n and 0 <= c < w:
                    i = hi - m if ti.static(reverse) else lo + m
                    q = o + i * W + (w - c if ti.static(reverse) else c + 1)
                    x[q] = _inner((b[q] + _near(x, op, q, W, False)) * op[STRIDE * q + INVERSE])


@ti.func
def _bands(x: ti.template(), b: ti.template(), op: ti.template(), o, h, w, band, spread,
           reverse: ti.template()):
    """One Gauss-Seidel sweep of a coarse level on threads: the level cut into bands of
    ``band`` rows, the even bands side by side, then the odd ones (reversed: odd first), each
    by :func:`_rows`.  Two bands of one parity are a band apart, beyond a 9-point stencil's
    reach, so this is a lexicographic sweep of the level in that order, exactly (and its
    reverse, the reverse one).  ``spread``: loop iterations a band (:func:`band_plan`)."""
    bands = (h + band - 1) // band
    for phase in ti.static(range(2)):
        parity = ti.static(1 - phase if reverse else phase)
        for t in range((bands + 1 - parity) // 2 * spread):
            if t % spread == 0:
                lo = (2 * (t // spread) + parity) * band + 1
                _rows(x, b, op, o, w, lo, ti.min(lo + band - 1, h), reverse)


def band_plan(rows, threads):
    """``(band, spread)`` for :func:`_bands` on a level of ``rows`` rows: ``BANDS_A_THREAD``
    bands a thread, each a multiple of ``WAVE`` rows, and ``spread`` loop iterations a band,
    enough to give every thread ``ITERATIONS_PER_THREAD`` (Taichi's CPU backend gives a loop of
    ``n`` iterations at most ``n // 512`` threads, in contiguous shares)."""
    band = WAVE * max(1, -(-rows // (WAVE * BANDS_A_THREAD * threads)))
    per_phase = max(1, -(-rows // band) // 2)
    return band, -(-ITERATIONS_PER_THREAD * threads // per_phase)


@ti.func
def _smooth(x: ti.template(), b: ti.template(), op: ti.template(), o, h, w, band, spread,
            reverse: ti.template(), zero: ti.template(), order: ti.template()):
    """One Gauss-Seidel sweep of a coarse level; ``zero``: from ``x = 0`` (the level is
    cleared first).  ``order``: ``COLOURS``, the four in order (or reversed); ``SERIAL`` (in a
    serial loop): one lexicographic pass (:func:`_rows`), backwards for ``reverse``; ``BANDS``
    (on the CPU's threads): :func:`_bands`."""
    if ti.static(zero):
        W = w + 2
        for i in range(h + 2):
            for j in range(W):
                x[o + i * W + j] = _inner(0.0)
    if ti.static(order == SERIAL):
        _rows(x, b, op, o, w, 1, h, reverse)
    elif ti.static(order == BANDS):
        _bands(x, b, op, o, h, w, band, spread, reverse)
    else:
        for step in ti.static(range(4)):
            _colour_pass(x, b, op, o, h, w, ti.static(3 - step if reverse else step), False)


# --- level 0: one red-black sweep each way, fused with the residual and the transfers -----

@ti.func
def _presmoothed(b: ti.template(), mask: ti.template(), q, W, red: ti.template()):
    """A level-0 point's value after one red-black sweep of ``A x = b`` from ``x = 0``: ``b / 4``
    on a red point, ``(b + its red neighbours' b / 4) / 4`` on a black one (as the two passes
    round it; ``b`` is 0 on fixed cells)."""
    out = _inner(b[q] * 0.25)
    if ti.static(not red):
        near = _inner(b[q - 1] * 0.25) + _inner(b[q + 1] * 0.25) + _inner(b[q - W] * 0.25) \
            + _inner(b[q + W] * 0.25)
        out = _inner(_free((b[q] + near) * 0.25, mask, q, True))
    return out


@ti.func
def _presmooth(x: ti.template(), b: ti.template(), mask: ti.template(), h, w):
    """Level 0's pre-smoothing, both colours in one pass (:func:`_presmoothed`), ``LANES``
    points at a time, stores last.  Point ``(i, j)`` is red where ``i + j`` is even."""
    W = w + 2
    for i in range(1, h + 1):
        if i % 2 == 1:
            _presmooth_row(x, b, mask, i * W, w, W, 0)
        else:
            _presmooth_row(x, b, mask, i * W, w, W, 1)


@ti.func
def _presmooth_row(x: ti.template(), b: ti.template(), mask: ti.template(), at, w, W,
                   red: ti.template()):
    """Row ``at`` of :func:`_presmooth`, its red points at ``j - 1`` of parity ``red``."""
    for g in range(w // LANES):
        v = ti.Vector([0.0] * LANES, dt=INNER)
        for u in ti.static(range(LANES)):
            v[u] = _presmoothed(b, mask, at + 1 + g * LANES + u, W, u % 2 == red)
        for u in ti.static(range(LANES)):
            x[at + 1 + g * LANES + u] = v[u]
    for j in range(w // LANES * LANES + 1, w + 1):
        if (j - 1) % 2 == red:
            x[at + j] = _presmoothed(b, mask, at + j, W, True)
        else:
            x[at + j] = _presmoothed(b, mask, at + j, W, False)


@ti.func
def _red_residual(x: ti.template(), mask: ti.template(), q, W, last, clamp: ti.template()):
    """The residual at a red point ``q`` after :func:`_presmooth`: its black neighbours' sum
    (its own ``4 x`` is ``b``; a black point's residual is 0, its equation just solved).
    ``clamp``: ``q`` may be on the ring, whose neighbours may lie outside ``0 .. last``."""
    n, s, west, east = q - W, q + W, q - 1, q + 1
    if ti.static(clamp):
        n, s, west, east = ti.max(n, 0), ti.min(s, last), ti.max(west, 0), ti.min(east, last)
    return _free(x[west] + x[east] + x[n] + x[s], mask, q, True)


@ti.func
def _restrict0(x: ti.template(), mask: ti.template(), h, w, wts: ti.template(), bc: ti.template(),
               oc, hc, wc):
    """``bc = P^T r`` for level 0's residual after :func:`_presmooth`, without storing ``r``:
    each coarse point gathers its red fine points' (:func:`_red_residual`)."""
    W, Wc, last = w + 2, wc + 2, (h + 2) * (w + 2) - 1
    for I in range(1, hc + 1):
        for J in range(1, wc + 1):
            acc = ti.cast(0.0, INNER)
            for d, e in ti.static(ti.ndrange(3, 3)):
                if ti.static((d + e) % 2 == 0):
                    q = (2 * I - 2 + d) * W + 2 * J - 2 + e
                    slot = ti.static((1 if d == 0 else 0) * 2 + (1 if e == 0 else 0))
                    acc += wts[4 * q + slot] * _red_residual(x, mask, q, W, last, d != 1)
            bc[oc + I * Wc + J] = _inner(acc)


@ti.func
def _postsmooth(x: ti.template(), b: ti.template(), mask: ti.template(), h, w, wts: ti.template(),
                xc: ti.template(), oc, wc):
    """``x += P xc`` on level 0, then one red-black sweep in reverse (black, red), in two
    passes: the black points from their red neighbours as prolonged (a black point's own
    prolonged value would be overwritten unread, and a red one's is read only there), then
    the red ones.  The same numbers as the three passes, bit for bit."""
    for i in range(1, h + 1):
        if i % 2 == 1:
            _black_row(x, b, mask, i, h, w, wts, xc, oc, wc, 2)
        else:
            _black_row(x, b, mask, i, h, w, wts, xc, oc, wc, 1)
    _colour_pass(x, b, mask, 0, h, w, 0, True)


@ti.func
def _black_row(x: ti.template(), b: ti.template(), mask: ti.template(), i, h, w,
               wts: ti.template(), xc: ti.template(), oc, wc, j0: ti.template()):
    """Row ``i`` of :func:`_postsmooth`'s black pass, its black points at ``j0, j0 + 2, ...``,
    ``LANES`` at a time, stores last."""
    W, Wc, n = w + 2, wc + 2, (w - j0 + 2) // 2
    for g in range(n // LANES):
        v = ti.Vector([0.0] * LANES, dt=INNER)
        for u in ti.static(range(LANES)):
            v[u] = _black(x, b, mask, i, j0 + 2 * (g * LANES + u), h, w, wts, xc, oc, Wc)
        for u in ti.static(range(LANES)):
            x[i * W + j0 + 2 * (g * LANES + u)] = v[u]
    for t in range(n // LANES * LANES, n):
        x[i * W + j0 + 2 * t] = _black(x, b, mask, i, j0 + 2 * t, h, w, wts, xc, oc, Wc)


@ti.func
def _black(x: ti.template(), b: ti.template(), mask: ti.template(), i, j, h, w,
           wts: ti.template(), xc: ti.template(), oc, Wc):
    """Black point ``(i, j)`` relaxed from its four red neighbours as prolonged (a neighbour
    on the ring as well: 0 there)."""
    west = _prolonged(x, 0, i, j - 1, h, w, wts, 0, xc, oc, Wc)
    east = _prolonged(x, 0, i, j + 1, h, w, wts, 0, xc, oc, Wc)
    north = _prolonged(x, 0, i - 1, j, h, w, wts, 0, xc, oc, Wc)
    south = _prolonged(x, 0, i + 1, j, h, w, wts, 0, xc, oc, Wc)
    near = west + east + north + south                # (the order _near adds them in)
    q = i * (w + 2) + j
    return _inner(_free((b[q] + near) * 0.25, mask, q, True))


@ti.func
def _point_residual(x: ti.template(), b: ti.template(), op: ti.template(), q, W):
    """``(b - A x)[q]`` on a coarse level."""
    return b[q] - _centre(op, q, False) * x[q] + _near(x, op, q, W, False)


@ti.func
def _restrict(x: ti.template(), b: ti.template(), op: ti.template(), r: ti.template(), o, h, w,
              wts: ti.template(), ow, bc: ti.template(), oc, hc, wc):
    """``r = b - A x`` on a coarse level, then ``bc = P^T r`` on the next (each coarse point
    gathers the 3 x 3 points around its own)."""
    W, Wc = w + 2, wc + 2
    for i in range(1, h + 1):
        for g in range(w // LANES):                       # LANES at a time, stores last
            at = o + i * W + 1 + g * LANES
            v = ti.Vector([0.0] * LANES, dt=INNER)
            for u in ti.static(range(LANES)):
                v[u] = _point_residual(x, b, op, at + u, W)
            for u in ti.static(range(LANES)):
                r[at + u] = v[u]
        for j in range(w // LANES * LANES + 1, w + 1):
            q = o + i * W + j
            r[q] = _point_residual(x, b, op, q, W)
    for I in range(1, hc + 1):
        for J in range(1, wc + 1):
            acc = ti.cast(0.0, INNER)
            for d, e in ti.static(ti.ndrange(3, 3)):
                q = (2 * I - 2 + d) * W + 2 * J - 2 + e
                acc += wts[4 * (ow + q) + ti.static((1 if d == 0 else 0) * 2 + (1 if e == 0 else 0))] * r[o + q]
            bc[oc + I * Wc + J] = _inner(acc)


@ti.func
def _prolong(x: ti.template(), o, h, w, wts: ti.template(), ow, xc: ti.template(), oc, wc):
    """``x += P xc``: each point adds its weights times the four coarse points around it."""
    W, Wc = w + 2, wc + 2
    for i in range(1, h + 1):
        for g in range(w // LANES):                       # LANES at a time, stores last
            v = ti.Vector([0.0] * LANES, dt=INNER)
            for u in ti.static(range(LANES)):
                v[u] = _prolonged(x, o, i, 1 + g * LANES + u, h, w, wts, ow, xc, oc, Wc)
            for u in ti.static(range(LANES)):
                x[o + i * W + 1 + g * LANES + u] = v[u]
        for j in range(w // LANES * LANES + 1, w + 1):
            x[o + i * W + j] = _prolonged(x, o, i, j, h, w, wts, ow, xc, oc, Wc)


@ti.func
def _prolonged(x: ti.template(), o, i, j, h, w, wts: ti.template(), ow, xc: ti.template(), oc,
               Wc):
    """``(x + P xc)`` at point ``(i, j)`` of an ``h x w`` level: its weights times the four
    coarse points around it.  A point on the ring (``x`` and its weights 0 there) reads the
    coarse points of the level's nearest point: those around it may lie past the next
    level's array."""
    q = i * (w + 2) + j
    c = oc + ((ti.min(ti.max(i, 1), h) - 1) // 2 + 1) * Wc + (ti.min(ti.max(j, 1), w) - 1) // 2 + 1
    p = 4 * (ow + q)
    return _inner(x[o + q] + (wts[p] * xc[c] + wts[p + 1] * xc[c + 1] + wts[p + 2] * xc[c + Wc]
                              + wts[p + 3] * xc[c + Wc + 1]))


# --- set-up: the prolongation and the Galerkin operator of each level ---------------------

@ti.kernel
def _weights(op: ti.types.ndarray(), o: int, h: int, w: int, wts: nd1, ow: int, five: ti.template(),
             serial: ti.template()):
    """The prolongation's weights from level (``op``, ``o``) to the next: at each point, its
    weights to the coarse points ``(I, J), (I, J + 1), (I + 1, J), (I + 1, J + 1)``,
    ``(I, J)`` = the point's real indices halved."""
    W = w + 2
    ti.loop_config(serialize=serial)
    for i in range(1, h + 1):
        for j in range(1, w + 1):
            q = i * W + j
            c = _centre(op, o + q, five)
            p = ti.Vector([0.0, 0.0, 0.0, 0.0])
            if c > 0.0:
                if (i - 1) % 2 == 0 and (j - 1) % 2 == 0:
                    p[0] = 1.0
                elif (i - 1) % 2 == 0:                            # between two in a row
                    den = c - _coupling(op, o + q, W, -1, 0, five) - _coupling(op, o + q, W, 1, 0, five)
                    if den > 0.0:
                        p[0] = (_coupling(op, o + q, W, -1, -1, five) + _coupling(op, o + q, W, 0, -1, five)
                                + _coupling(op, o + q, W, 1, -1, five)) / den
                        p[1] = (_coupling(op, o + q, W, -1, 1, five) + _coupling(op, o + q, W, 0, 1, five)
                                + _coupling(op, o + q, W, 1, 1, five)) / den
                elif (j - 1) % 2 == 0:                            # between two in a column
                    den = c - _coupling(op, o + q, W, 0, -1, five) - _coupling(op, o + q, W, 0, 1, five)
                    if den > 0.0:
                        p[0] = (_coupling(op, o + q, W, -1, -1, five) + _coupling(op, o + q, W, -1, 0, five)
                                + _coupling(op, o + q, W, -1, 1, five)) / den
                        p[2] = (_coupling(op, o + q, W, 1, -1, five) + _coupling(op, o + q, W, 1, 0, five)
                                + _coupling(op, o + q, W, 1, 1, five)) / den
            for k in ti.static(range(4)):
                wts[4 * (ow + q) + k] = _inner(p[k])
    ti.loop_config(serialize=serial)
    for i in range(1, h + 1):                             # between four: its own equation
        for j in range(1, w + 1):
            q = i * W + j
            c = _centre(op, o + q, five)
            if (i - 1) % 2 == 1 and (j - 1) % 2 == 1 and c > 0.0:
                p = ti.Vector([0.0, 0.0, 0.0, 0.0])
                for k in ti.static(range(8)):
                    di, dj = ti.static(NEAR[k])
                    a = _coupling(op, o + q, W, di, dj, five)
                    n = 4 * (ow + q + di * W + dj)
                    for s in ti.static(range(4)):
                        si, sj = ti.static(s // 2 + (1 if di == 1 else 0), s % 2 + (1 if dj == 1 else 0))
                        if ti.static(si <= 1 and sj <= 1):
                            p[si * 2 + sj] += a * wts[n + s]
                for k in ti.static(range(4)):
                    wts[4 * (ow + q) + k] = _inner(p[k] / c)


#: The stored couplings' offsets, by slot; every point's offset and its eight neighbours'.
STORED = tuple(SLOT)
AROUND = ((0, 0),) + NEAR
#: The weights a point of each parity can have: (0, 0) its own coarse point, (0, 1) the two
#: in its row, (1, 0) the two in its column, (1, 1) all four.
LIVE = {(0, 0): (0,), (0, 1): (0, 1), (1, 0): (0, 2), (1, 1): (0, 1, 2, 3)}


def _galerkin_term(d, q, k):
    """For the coupling ``(P^T A P)[a, a + STORED[d]]``, the fine point ``q = 2a + AROUND[q]``
    and its neighbour ``q + AROUND[k]``: ``(q's weight slot towards a, k's towards a + d)``
    where both can be nonzero, else ``()`` (known from the parities alone)."""
    (dI, dJ), (qi, qj), (di, dj) = STORED[d], AROUND[q], AROUND[k]
    s = (1 if qi < 0 else 0) * 2 + (1 if qj < 0 else 0)
    ki, kj = qi + di, qj + dj
    t = (dI - ki // 2, dJ - kj // 2)
    if s in LIVE[(qi % 2, qj % 2)] and t[0] in (0, 1) and t[1] in (0, 1) \
            and t[0] * 2 + t[1] in LIVE[(ki % 2, kj % 2)]:
        return s, t[0] * 2 + t[1]
    return ()


#: Where a level lies in the hierarchy's arrays: its points' offset, its rows and columns and
#: its weights' offset.
LevelShape = ti.types.struct(o=ti.i32, h=ti.i32, w=ti.i32, ow=ti.i32)


@ti.kernel
def _galerkin(op: ti.types.ndarray(), wts: nd1, st: nd1, fine: LevelShape, coarse: LevelShape,
              five: ti.template(), serial: ti.template()):
    """The next level's stencil ``P^T A P`` (its symmetric half): each coarse point ``a``
    gathers ``sum over q, k of P[q, a] A[q, k] P[k, a + d]`` over the terms that can be
    nonzero (:func:`_galerkin_term`).  A ``q`` on the level's ring has no weights; its ``A``
    and its neighbour's weight are read at the nearest point of the level (``r``), whose
    neighbours lie inside its arrays."""
    o, h, w, ow = fine.o, fine.h, fine.w, fine.ow
    oc, hc, wc = coarse.o, coarse.h, coarse.w
    W, Wc = w + 2, wc + 2
    ti.loop_config(serialize=serial)
    for I in range(1, hc + 1):
        for J in range(1, wc + 1):
            at = STRIDE * (oc + I * Wc + J)
            for d in ti.static(range(5)):
                acc = 0.0
                for n in ti.static(range(9)):
                    for k in ti.static(range(9)):
                        term = ti.static(_galerkin_term(d, n, k))
                        if ti.static(len(term) == 2):
                            qi, qj = ti.static(AROUND[n])
                            di, dj = ti.static(AROUND[k])
                            i, j = 2 * I - 1 + qi, 2 * J - 1 + qj
                            q = i * W + j
                            r = ti.min(ti.max(i, 1), h) * W + ti.min(ti.max(j, 1), w)
                            a = 0.0
                            if ti.static(k == 0):
                                a = _centre(op, o + r, five)
                            else:
                                a = -_coupling(op, o + r, W, di, dj, five)
                            acc += wts[4 * (ow + q) + term[0]] * a * wts[4 * (ow + r + di * W + dj) + term[1]]
                stored = _inner(acc if ti.static(d == 0) else -acc)
                st[at + d] = stored
                if ti.static(d == 0):
                    st[at + INVERSE] = _inner(1.0 / stored if stored > 0.0 else 0.0)


# --- the cycle --------------------------------------------------------------------------

@ti.func
def _down_level(x: ti.template(), b: ti.template(), op: ti.template(), r: ti.template(), o, h, w,
                wts: ti.template(), ow, bc: ti.template(), oc, hc, wc, band, spread,
                five: ti.template(), order: ti.template()):
    """Pre-smooth ``A x = b`` from ``x = 0``, restrict its residual into the next level's ``bc``."""
    if ti.static(five):
        _presmooth(x, b, op, h, w)
        _restrict0(x, op, h, w, wts, bc, oc, hc, wc)
    else:
        _smooth(x, b, op, o, h, w, band, spread, False, True, order)
        _restrict(x, b, op, r, o, h, w, wts, ow, bc, oc, hc, wc)


@ti.func
def _up_level(x: ti.template(), b: ti.template(), op: ti.template(), o, h, w, wts: ti.template(),
              ow, xc: ti.template(), oc, wc, band, spread, five: ti.template(),
              order: ti.template()):
    """Add the next level's correction ``P xc``, post-smooth (the pre-smoothing reversed)."""
    if ti.static(five):
        _postsmooth(x, b, op, h, w, wts, xc, oc, wc)
    else:
        _prolong(x, o, h, w, wts, ow, xc, oc, wc)
        _smooth(x, b, op, o, h, w, band, spread, True, False, order)


# arguments: launched per level per V-cycle with the level's own vectors; an argpack costs a
# CPU launch more than plain arguments (bench/results/argpack-cpu.md).
@ti.kernel
def _down(x: nd1, b: nd1, op: ti.types.ndarray(), r: nd1, o: int, h: int, w: int, wts: nd1, ow: int,
          bc: nd1, oc: int, hc: int, wc: int, band: int, spread: int, five: ti.template(),
          serial: ti.template(), order: ti.template()):
    """One level on the way down: pre-smooth ``A x = b`` from ``x = 0``, restrict its
    residual into the next level's ``bc``."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for _ in range(1):
            _down_level(x, b, op, r, o, h, w, wts, ow, bc, oc, hc, wc, band, spread, five, order)
    else:
        _down_level(x, b, op, r, o, h, w, wts, ow, bc, oc, hc, wc, band, spread, five, order)


# arguments: as _down's, its way back up.
@ti.kernel
def _up(x: nd1, b: nd1, op: ti.types.ndarray(), o: int, h: int, w: int, wts: nd1, ow: int,
        xc: nd1, oc: int, wc: int, band: int, spread: int, five: ti.template(),
        serial: ti.template(), order: ti.template()):
    """One level on the way up: add the next level's correction, post-smooth."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for _ in range(1):
            _up_level(x, b, op, o, h, w, wts, ow, xc, oc, wc, band, spread, five, order)
    else:
        _up_level(x, b, op, o, h, w, wts, ow, xc, oc, wc, band, spread, five, order)


@ti.func
def _coarse_levels(x: ti.template(), b: ti.template(), r: ti.template(), st: ti.template(),
                   wts: ti.template(), meta: ti.template(), first, inverse: ti.template()):
    """The V-cycle of the coarse levels from ``first`` down on ``A x = b`` (``first``'s
    ``b`` set), in a serial loop: ``meta[l] = (offset, h, w, weights' offset)`` of coarse
    level ``l``; the last is solved by ``inverse`` over its padded points."""
    n = meta.shape[0]
    for l in range(first, n - 1):
        o, h, w, ow = meta[l, 0], meta[l, 1], meta[l, 2], meta[l, 3]
        _down_level(x, b, st, r, o, h, w, wts, ow, b, meta[l + 1, 0], meta[l + 1, 1],
                    meta[l + 1, 2], 1, 1, False, SERIAL)
    o = meta[n - 1, 0]
    for p in range(inverse.shape[0]):
        acc = ti.cast(0.0, INNER)
        for k in range(inverse.shape[0]):
            acc += inverse[p, k] * b[o + k]
        x[o + p] = _inner(acc)
    for m in range(n - 1 - first):
        l = n - 2 - m
        o, h, w, ow = meta[l, 0], meta[l, 1], meta[l, 2], meta[l, 3]
        _up_level(x, b, st, o, h, w, wts, ow, x, meta[l + 1, 0], meta[l + 1, 2], 1, 1, False,
                  SERIAL)


@ti.kernel
def _coarse_cycle(x: nd1, b: nd1, r: nd1, st: nd1, wts: nd1, meta: nd2, first: int, inverse: nd2):
    """:func:`_coarse_levels` in one launch, below levels that run in parallel."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        _coarse_levels(x, b, r, st, wts, meta, first, inverse)


# arguments: launched once a V-cycle, every CG iteration, on the CPU; an argpack costs a
# launch more than plain arguments there (bench/results/argpack-cpu.md).
@ti.kernel
def _serial_cycle(e: nd1, r: nd1, mask: nd1, h: int, w: int, xc: nd1, bc: nd1, rc: nd1,
                  st: nd1, wts: nd1, meta: nd2, inverse: nd2, n: int, sums: nd1):
    """The whole V-cycle for ``A e = r`` in one serial launch (a grid too small for threads:
    each launch costs about 60 us from Python), and ``r . e`` into ``sums[1]``, which CG
    needs next."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        _down_level(e, r, mask, rc, 0, h, w, wts, 0, bc, meta[0, 0], meta[0, 1], meta[0, 2], 1, 1,
                    True, COLOURS)
        _coarse_levels(xc, bc, rc, st, wts, meta, 0, inverse)
        _up_level(e, r, mask, 0, h, w, wts, 0, xc, meta[0, 0], meta[0, 2], 1, 1, True, COLOURS)
        sums[1] = _dot_range(r, e, 0, n)


# --- level 0's vectors: residual, CG ------------------------------------------------------

#: Elements a reduction adds up locally before it writes its share (``_gather`` sums them).
CHUNK = 512
#: Points a row's reduction takes at a time: their loads and arithmetic first, then their
#: stores.  LLVM vectorizes that (``LANES`` partial sums and maxima side by side); a loop
#: that stores as it goes is not vectorized, since Taichi's code reloads every array's
#: address after each store (seen in the IR).  ``_residual`` at 4096^2: 16 against 28 ms.
LANES = 8


@ti.func
def _lanes():
    return ti.Vector([0.0] * LANES)


@ti.func
def _dot_range(x: ti.template(), y: ti.template(), start, stop):
    """``x[start:stop] . y[start:stop]``: a plain loop, which LLVM vectorizes (fast math lets
    it keep partial sums; it stores nothing).  At 4096^2: 7-12 ms against 23 in ``LANES``
    sums with a test per element."""
    acc = 0.0
    for k in range(start, stop):
        acc += x[k] * y[k]
    return acc


@ti.func
def _gather(parts: ti.template(), start, n, sums: ti.template(), slot: ti.template()):
    """``sums[0] = max(parts[start:start + n])`` or ``sums[1] =`` their sum, in one serial loop: no
    backend needs float atomics (Vulkan's lack 64-bit ones)."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        acc = 0.0
        for k in range(start, start + n):
            if ti.static(slot == 0):
                acc = ti.max(acc, parts[k])
            else:
                acc += parts[k]
        sums[slot] = acc


@ti.func
def _level0_residual(x: ti.template(), mask: ti.template(), q, W, sign):
    return _free(sign * (_near(x, mask, q, W, True) - 4.0 * x[q]), mask, q, True)


# arguments: launched every CG iteration (bench/results/argpack-cpu.md: an argpack costs
# a CPU launch more).
@ti.kernel
def _residual(x: nd1, mask: nd1, out: nd1, h: int, w: int, sign: float, sums: nd1, parts: nd1,
              serial: ti.template()):
    """``out = sign (sum of neighbours - 4 x)`` on the free cells (with the fixed cells'
    values in ``x``: the field's residual; zero there: ``-A x``), and into ``sums``:
    ``max |out|`` and ``x . out`` (``parts``: scratch, each row's share)."""
    W = w + 2
    ti.loop_config(serialize=serial)
    for i in range(1, h + 1):
        top, dot = _lanes(), _lanes()
        for g in range(w // LANES):
            at = i * W + 1 + g * LANES
            v, here = _lanes(), _lanes()
            for u in ti.static(range(LANES)):
                here[u] = x[at + u]
                v[u] = _level0_residual(x, mask, at + u, W, sign)
            top = ti.max(top, ti.abs(v))
            dot += here * v
            for u in ti.static(range(LANES)):
                out[at + u] = v[u]
        most, total = top.max(), dot.sum()
        for j in range(w // LANES * LANES + 1, w + 1):
            q = i * W + j
            v = _level0_residual(x, mask, q, W, sign)
            out[q] = v
            most, total = ti.max(most, ti.abs(v)), total + x[q] * v
        parts[i - 1], parts[h + i - 1] = most, total
    _gather(parts, 0, h, sums, 0)
    _gather(parts, h, h, sums, 1)


@ti.kernel
def _combine(y: nd1, a: float, x: nd1, b: float, serial: ti.template()):
    """``y = a y + b x``."""
    ti.loop_config(serialize=serial)
    for k in range(y.shape[0]):
        y[k] = a * y[k] + b * x[k]


# arguments: launched every CG iteration (bench/results/argpack-cpu.md: an argpack costs
# a CPU launch more).
@ti.kernel
def _cg_step(x: nd1, r: nd1, p: nd1, q: nd1, n: int, alpha: float, sums: nd1, parts: nd1,
             serial: ti.template()):
    """``x += alpha p``, ``r -= alpha q`` (``n`` long), and ``max |r|`` into ``sums[0]``.
    Plain loads and stores: Taichi makes ``+=`` on an array element atomic in a parallel
    loop unless the index is the loop's own (a compare-exchange loop: 54 against 8 ms at
    2048^2); ``LANES`` at a time, stores last."""
    chunks = (n + CHUNK - 1) // CHUNK
    ti.loop_config(serialize=serial)
    for c in range(chunks):
        top = _lanes()
        for g in range(CHUNK // LANES):
            at = c * CHUNK + g * LANES
            if at + LANES <= n:
                nx, nr = _lanes(), _lanes()
                for u in ti.static(range(LANES)):
                    nx[u] = x[at + u] + alpha * p[at + u]
                    nr[u] = r[at + u] - alpha * q[at + u]
                top = ti.max(top, ti.abs(nr))
                for u in ti.static(range(LANES)):
                    x[at + u] = nx[u]
                    r[at + u] = nr[u]
            else:
                for k in range(at, n):
                    x[k] = x[k] + alpha * p[k]
                    r[k] = r[k] - alpha * q[k]
                    top[0] = ti.max(top[0], ti.abs(r[k]))
        parts[c] = top.max()
    _gather(parts, 0, chunks, sums, 0)


@ti.kernel
def _dot(x: nd1, y: nd1, n: int, sums: nd1, parts: nd1, serial: ti.template()):
    """``sums[1]``: the dot product of ``x`` and ``y`` (``n`` long).  (A kernel's
    ``x.shape[0]`` kept in a variable does not compile for Vulkan.)"""
    chunks = (n + CHUNK - 1) // CHUNK
    ti.loop_config(serialize=serial)
    for c in range(chunks):
        parts[c] = _dot_range(x, y, c * CHUNK, ti.min(c * CHUNK + CHUNK, n))
    _gather(parts, 0, chunks, sums, 1)


def level_shapes(shape):
    """The real shapes of the levels, level 0 first, down to at most ``COARSEST`` a side
    (at least two levels)."""
    shapes = [tuple(shape)]
    while len(shapes) == 1 or max(shapes[-1]) > COARSEST:
        h, w = shapes[-1]
        shapes.append(((h + 1) // 2, (w + 1) // 2))
    return shapes


def memory_bytes(shape, precision="f64"):
    """The bytes a hierarchy of a grid of ``shape`` holds: level 0's four vectors in the
    runtime's precision, the V-cycle's correction (float32), mask and weights, and every
    coarser level's three vectors, stencil and weights (float32)."""
    f, g = (8 if precision == "f64" else 4), np.dtype(INNER_NP).itemsize
    sizes = [(h + 2) * (w + 2) for h, w in level_shapes(shape)]
    return sizes[0] * (4 * f + g + 1 + 4 * g) + sum(sizes[1:]) * (3 + STRIDE + 4) * g


class Hierarchy:
    """A scene's levels on the device and the V-cycle over them.  ``serial``: every level's
    loop form (serialized or not); by default each level's by its size.  ``order``: how a
    coarse level that runs on threads sweeps, ``BANDS`` or ``COLOURS``; by default bands on
    the CPU, colours elsewhere."""

    def __init__(self, scene, representation, serial=None, initial=None, order=None):
        arch, precision = backend.require()
        _, npdt = backend.float_types()                   # the runtime's precision
        h, w = scene.shape
        need = memory_bytes(scene.shape, precision)
        if need >= SAY_BYTES:
            print(f"multigrid: the levels of a {h} x {w} grid take about {need / 2**30:.1f} GiB",
                  file=sys.stderr, flush=True)
        self.shape = scene.shape

        def serial_at(cells):
            return serial_sweeps(arch, cells) if serial is None else serial

        self.serial = serial_at(h * w)
        free = scene.free
        values = np.where(free, 0.0, scene.values)
        outside = scene.outside
        if representation == "complement":
            values, outside = np.where(free, 0.0, 1.0 - values), 1.0 - outside
        if initial is not None:
            values = np.where(free, np.asarray(initial, dtype=np.float64), values)
        vec = backend.kernel_array                        # on the CPU: numpy arrays, no copies

        def zeros(n, dtype=INNER_NP):
            return vec(np.zeros(n, dtype), dtype)

        n = (h + 2) * (w + 2)
        self.x = vec(np.pad(values, 1, constant_values=outside).ravel(), npdt)
        self.r, self.p, self.q = (zeros(n, npdt) for _ in range(3))    # CG's: the runtime's precision
        self.z = zeros(n)                                             # the V-cycle's correction
        self.mask = vec(np.pad(free, 1).ravel(), np.uint8)
        shapes = level_shapes(scene.shape)
        sizes = [(a + 2) * (b + 2) for a, b in shapes]
        wo = np.concatenate([[0], np.cumsum(sizes[:-1])])         # weights: levels 0 .. L-2
        co = np.concatenate([[0], np.cumsum(sizes[1:])])          # the rest: levels 1 .. L-1
        self.shapes = shapes
        self.wts = zeros(4 * int(wo[-1]))                 # 4 weights a point
        self.st = zeros(STRIDE * int(co[-1]))             # STRIDE coefficients a point
        self.xc, self.bc, self.rc = (zeros(int(co[-1])) for _ in range(3))
        # every level's (operator, offset, shape, weights' offset); level 0's is the mask
        self.levels = [(self.mask, 0) + shapes[0] + (0,)] + [
            (self.st, int(co[l - 1])) + shapes[l] + (int(wo[l]) if l < len(shapes) - 1 else 0,)
            for l in range(1, len(shapes))]
        for l, (op, o, hl, wl, ow) in enumerate(self.levels[:-1]):
            _weights(op, o, hl, wl, self.wts, ow, l == 0, serial_at(hl * wl))
            _galerkin(op, self.wts, self.st, LevelShape(o=o, h=hl, w=wl, ow=ow),
                      LevelShape(o=self.levels[l + 1][1], h=shapes[l + 1][0], w=shapes[l + 1][1],
                                 ow=0), l == 0, serial_at(hl * wl))
        self.meta = vec(np.asarray([lv[1:] for lv in self.levels[1:]]), np.int32)
        self.inverse = vec(self._coarsest_inverse(*self.levels[-1][1:4]), INNER_NP)
        # the coarse levels that run a launch each (parallel); the rest run in one
        self.alone = [l for l in range(1, len(shapes) - 1) if not serial_at(shapes[l][0] * shapes[l][1])]
        order = (BANDS if arch == "cpu" else COLOURS) if order is None else order
        self.order = [COLOURS] + [order] * (len(shapes) - 1)     # level 0: red-black
        threads = backend.threads() or os.cpu_count() or 1
        self.bands = [band_plan(hl, threads) for hl, _ in shapes]
        self.sums = zeros(2, npdt)                        # max |r|, a dot product
        self.parts = zeros(2 * h + n // CHUNK + 1, npdt)  # reductions' shares

    def _coarsest_inverse(self, o, h, w):
        """The inverse of the coarsest level's operator over its padded points (zero rows and
        columns on its fixed ones), from its stencil."""
        W, n = w + 2, (h + 2) * (w + 2)
        st = backend.host(self.st).reshape(-1, STRIDE)[o:o + n]
        a = np.zeros((n, n))
        for (di, dj), slot in SLOT.items():
            for q in range(n):
                k = q + di * W + dj
                if 0 <= k < n and st[q, slot] != 0.0:
                    v = st[q, 0] if slot == 0 else -st[q, slot]
                    a[q, k] = a[k, q] = v
        live = st[:, 0] > 0.0
        inv = np.zeros((n, n))
        if live.any():
            inv[np.ix_(live, live)] = np.linalg.inv(a[np.ix_(live, live)])
        return (inv + inv.T) / 2.0                        # symmetric to the last bit, rounded or not

    def residual(self, x, out, sign=1.0):
        """``out = sign (sum - 4 x)`` on the free cells of level 0; ``(max |out|, x . out)``."""
        h, w = self.shape
        _residual(x, self.mask, out, h, w, sign, self.sums, self.parts, self.serial)
        sums = backend.host(self.sums)
        return float(sums[0]), float(sums[1])

    def vcycle(self, r, e, dot=False):
        """``e`` = one symmetric V-cycle for ``A e = r``, from ``e = 0``; ``r . e`` if ``dot``."""
        lv, serial = self.levels, self.serial
        if serial and not self.alone:
            _serial_cycle(e, r, self.mask, *self.shape, self.xc, self.bc, self.rc, self.st,
                          self.wts, self.meta, self.inverse, r.shape[0], self.sums)
            return float(backend.host(self.sums)[1]) if dot else None
        for l in [0] + self.alone:                        # down, a launch per level
            x, b = (e, r) if l == 0 else (self.xc, self.bc)
            op, o, h, w, ow = lv[l]
            _, oc, hc, wc, _ = lv[l + 1]
            _down(x, b, op, self.rc, o, h, w, self.wts, ow, self.bc, oc, hc, wc, *self.bands[l],
                  l == 0, serial and l == 0, self.order[l])
        _coarse_cycle(self.xc, self.bc, self.rc, self.st, self.wts, self.meta, len(self.alone), self.inverse)
        for l in reversed([0] + self.alone):              # and up
            x, b = (e, r) if l == 0 else (self.xc, self.bc)
            op, o, h, w, ow = lv[l]
            _, oc, _, wc, _ = lv[l + 1]
            _up(x, b, op, o, h, w, self.wts, ow, self.xc, oc, wc, *self.bands[l], l == 0,
                serial and l == 0, self.order[l])
        return self.dot(r, e) if dot else None

    def dot(self, a, b):
        _dot(a, b, a.shape[0], self.sums, self.parts, self.serial)
        return float(backend.host(self.sums)[1])

    def field(self):
        h, w = self.shape
        return np.ascontiguousarray(backend.host(self.x).reshape(h + 2, w + 2)[1:-1, 1:-1], dtype=np.float64)


def _iterate(h, opts, conjugate):
    """V-cycles or preconditioned CG on the field ``h.x``; the history of ``max |r| / 4``."""
    history = []
    change = h.residual(h.x, h.r)[0] / 4.0
    if conjugate:
        rz = h.vcycle(h.r, h.z, dot=True)
        _combine(h.p, 0.0, h.z, 1.0, h.serial)
    while change >= opts.tol and len(history) < opts.max_iter:
        if conjugate:
            pq = h.residual(h.p, h.q, -1.0)[1]           # q = A p (p is zero on fixed cells)
            _cg_step(h.x, h.r, h.p, h.q, h.x.shape[0], rz / pq, h.sums, h.parts, h.serial)
            change = float(backend.host(h.sums)[0]) / 4.0
        else:
            h.vcycle(h.r, h.z)
            _combine(h.x, 1.0, h.z, 1.0, h.serial)
            change = h.residual(h.x, h.r)[0] / 4.0
        history.append(change)
        if opts.progress is not None:
            opts.progress(len(history), change)
        if conjugate and change >= opts.tol:
            rz, old = h.vcycle(h.r, h.z, dot=True), rz
            _combine(h.p, rz / old, h.z, 1.0, h.serial)
    return np.asarray(history), change < opts.tol


def _compile(opts, conjugate, serial):
    """Compile (or load) every kernel of a solve on a 32^2 room, in the loop forms of the
    solve's (a parallel level 0 has serial coarse levels below it); the seconds it took."""
    from ..scene import SceneBuilder

    t0 = time.perf_counter()
    room = SceneBuilder(32).outer_wall().goal((16, 16)).build()
    for form in {serial, True}:
        h = Hierarchy(room, opts.representation, form)
        _iterate(h, replace(opts, max_iter=1, progress=None), conjugate)
    ti.sync()
    return time.perf_counter() - t0


def solve_family(scenes, opts, conjugate):
    """The ``mg`` or ``mgcg`` results for ``scenes``, one after the other, in the runtime's
    precision; the kernels are compiled first, apart from the solve's time."""
    arch, _ = backend.require()          # one shape: one loop form, compiled once
    serial = serial_sweeps(arch, scenes[0].shape[0] * scenes[0].shape[1])
    compile_seconds = _compile(opts, conjugate, serial)
    out = []
    for scene in scenes:
        t0 = time.perf_counter()
        h = Hierarchy(scene, opts.representation, initial=opts.initial)
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        history, converged = _iterate(h, opts, conjugate)
        out.append(SolveResult(
            u=h.field(), iterations=len(history), converged=converged,
            max_change=float(history[-1]) if len(history) else 0.0, omega=float("nan"),
            method="mgcg" if conjugate else "mg", arch=opts.arch, precision=opts.precision,
            seconds=time.perf_counter() - t1 + setup, compile_seconds=compile_seconds,
            history=history,
            tol=opts.tol, free_cells=int(np.count_nonzero(scene.free)),
            representation=opts.representation))
    return out


TOLS = {"temperature": DEFAULT_TOL, "complement": DEFAULT_TOL}
CRITERIA = {"temperature": "residual", "complement": "residual"}
register(Method("mg", unit=(1, 1), relaxed=False, solver=lambda s, o: solve_family(s, o, False),
                tols=TOLS, criteria=CRITERIA, growth=1.0,
                description="black-box multigrid V-cycles (Dendy's operator-dependent "
                            "interpolation, Galerkin 9-point levels)"))
register(Method("mgcg", unit=(1, 1), relaxed=False, solver=lambda s, o: solve_family(s, o, True),
                tols=TOLS, criteria=CRITERIA, growth=1.0,
                description="CG preconditioned by one symmetric black-box multigrid V-cycle"))
