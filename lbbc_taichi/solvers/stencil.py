"""The 5-point stencil and the exact block solves, written once for every method.

A method updates units of ``bh x bw`` cells (1x1 point, 1x2 EG, 2x2 4EG).  Each
unit solves its own equations exactly, the values of its neighbours (and of its
fixed cells) moved to the right-hand side; with ``p`` the pattern of free cells
in the unit (bit ``k`` for cell ``k = a*bw + b``), ``TABLE[p]`` is the inverse of
the free cells' matrix embedded in a ``n x n`` matrix, zero on fixed cells.
For the full 2x2 unit it is the paper's ``(1/24)[[7,2,2,1], ...]`` (Eq. 6).

The same stencil serves three representations of the field (``rep``, static):
``TEMPERATURE`` (the paper's u) and ``COMPLEMENT`` (w = 1 - u) add and multiply;
``LOG`` (p = log w) does the same sums in log space -- a sum becomes a
log-sum-exp and a product by a table entry an addition of its log, which is
exact because every entry of every inverse is non-negative (zero entries,
fixed cells and ``w = 0`` walls are ``log 0`` and drop out).  On the device
``log 0`` is the finite ``LOG_ZERO`` (Taichi compiles with fast math, which
assumes no infinities); the driver maps it to and from ``-inf``.
"""

import functools

import numpy as np
import taichi as ti

NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))
TEMPERATURE, COMPLEMENT, LOG = 0, 1, 2
CODES = {"temperature": TEMPERATURE, "complement": COMPLEMENT, "log": LOG}
#: The pattern of a unit of ``n`` cells that are all free.
FULL = {n: (1 << n) - 1 for n in (1, 2, 4)}
#: ``log 0`` on the device: any value at or below ``LOG_ZERO / 2`` is zero.
LOG_ZERO = -1e300


@functools.lru_cache(maxsize=None)
def block_table(bh, bw):
    """``(2**n, n, n)`` float64 inverses of every free-cell pattern of a ``bh x bw`` unit."""
    n = bh * bw
    a = 4.0 * np.eye(n)
    for k in range(n):
        r, c = divmod(k, bw)
        for dr, dc in NEIGHBOURS:
            rr, cc = r + dr, c + dc
            if 0 <= rr < bh and 0 <= cc < bw:
                a[k, rr * bw + cc] = -1.0
    table = np.zeros((2**n, n, n))
    for p in range(1, 2**n):
        free = [k for k in range(n) if p >> k & 1]
        table[p][np.ix_(free, free)] = np.linalg.inv(a[np.ix_(free, free)])
    table.setflags(write=False)
    return table


@functools.lru_cache(maxsize=None)
def log_block_table(bh, bw):
    """``log`` of :func:`block_table` (``LOG_ZERO`` where an entry is zero)."""
    t = block_table(bh, bw)
    table = np.full(t.shape, LOG_ZERO)
    np.log(t, out=table, where=t > 0)
    table.setflags(write=False)
    return table


@ti.func
def _plus(a, b, rep: ti.template()):
    """``a + b``, or in log space ``log(exp a + exp b)`` (``-inf`` is zero)."""
    out = a + b
    if ti.static(rep == LOG):
        hi, lo = ti.max(a, b), ti.min(a, b)
        out = hi
        if lo > ti.static(LOG_ZERO / 2):
            out = hi + ti.log(1.0 + ti.exp(lo - hi))
    return out


@ti.func
def _times(t, x, rep: ti.template()):
    """A table entry times a value (in log space: their sum)."""
    out = 0.0
    if ti.static(rep == LOG):
        out = ti.max(t + x, LOG_ZERO)
    else:
        out = t * x
    return out


@ti.func
def near(src: ti.template(), colour, I, t, s, d: ti.template()):
    """The vector of the unit beside unit ``[colour, I, t]`` in direction ``NEIGHBOURS[d]``
    (``s = (I + colour) % 2``; see :mod:`.grid` for the layout)."""
    o = 1 - colour
    out = src[o, I, t]
    if ti.static(d == 0):
        out = src[o, I - 1, t]
    elif ti.static(d == 1):
        out = src[o, I + 1, t]
    elif ti.static(d == 2):
        out = src[o, I, t - 1 + s]
    else:
        out = src[o, I, t + s]
    return out


@ti.func
def unit_solve(src: ti.template(), tab: ti.template(), p, colour, I, t, s, bh: ti.template(),
               bw: ti.template(), rep: ti.template(), full: ti.template()):
    """``x``, the exact solve of unit ``[colour, I, t]`` with free pattern ``p``.

    The right-hand side ``s`` of the unit's free cells is the values of their
    neighbours outside the unit and of the fixed cells inside it, read from
    ``src``; ``x = TABLE[p] s`` (zero on fixed cells).
    In log space (``rep == LOG``, ``tab`` the log table) both are logs.  With
    ``full`` (static) every cell of the unit is free -- nearly all units are --
    and the code has no branch: the inverse is compiled in as constants.
    """
    n = ti.static(bh * bw)
    zero = ti.static(LOG_ZERO if rep == LOG else 0.0)
    inverse = ti.static((log_block_table if rep == LOG else block_table)(bh, bw)[-1].tolist())
    rhs = ti.Vector([zero] * n)
    x = ti.Vector([zero] * n)
    for d in ti.static(range(4)):
        side = near(src, colour, I, t, s, d)
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            ra, cb = ti.static(a + NEIGHBOURS[d][0], b + NEIGHBOURS[d][1])
            if ti.static(not (0 <= ra < bh and 0 <= cb < bw)):
                rhs[k] = _plus(rhs[k], side[ti.static((ra % bh) * bw + cb % bw)], rep)
    if ti.static(full):
        for k in ti.static(range(n)):
            for m in ti.static(range(n)):
                x[k] = _plus(x[k], _times(ti.static(inverse[k][m]), rhs[m], rep), rep)
    else:
        own = src[colour, I, t]
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            for d in ti.static(NEIGHBOURS):
                ra, cb = ti.static(a + d[0], b + d[1])
                if ti.static(0 <= ra < bh and 0 <= cb < bw):
                    if (p >> ti.static(ra * bw + cb)) & 1 == 0:
                        rhs[k] = _plus(rhs[k], own[ti.static(ra * bw + cb)], rep)
        for k in ti.static(range(n)):
            if (p >> k) & 1:
                for m in ti.static(range(n)):
                    if (p >> m) & 1:
                        x[k] = _plus(x[k], _times(tab[p, k, m], rhs[m], rep), rep)
    return x


@ti.func
def relax(x, old, omega, rep: ti.template()):
    """``omega * x + (1 - omega) * old`` (Eq. 8).

    In log space with ``omega > 1`` the second term is negative: the update is
    ``x + log(omega - (omega - 1) exp(old - x))``, and where that argument is not
    positive -- linear SOR would step below zero -- the value is projected onto
    ``w = 0``.  That is projected SOR for ``w >= 0`` (Cryer 1971), which converges
    for ``0 < omega < 2`` to the same solution, since the solution is positive.
    """
    out = omega * x + (1.0 - omega) * old
    if ti.static(rep == LOG):
        out = LOG_ZERO
        if x > ti.static(LOG_ZERO / 2):
            if old <= ti.static(LOG_ZERO / 2):
                out = x + ti.log(omega)
            else:
                arg = omega - (omega - 1.0) * ti.exp(ti.min(old - x, 700.0))
                if arg > 0.0:
                    out = x + ti.log(arg)
    return out


@ti.func
def change(new, old, rep: ti.template()):
    """The stopping rule's measure: ``|new - old|``; relative to ``|new|`` for the
    complement (to ``1e-300`` below it: subnormal numbers carry too few digits);
    of the logs for the log field (``log 0`` to ``log 0`` is no change)."""
    out = ti.abs(new - old)
    if ti.static(rep == COMPLEMENT):
        out = out / ti.max(ti.abs(new), 1e-300)
    if ti.static(rep == LOG):
        if new == old:
            out = 0.0
        elif ti.min(new, old) <= ti.static(LOG_ZERO / 2):
            out = 1e300
    return out


@ti.func
def unit_energy(x, p, bh: ti.template(), bw: ti.template()):
    """``x . D_p x``: the unit's own equations (4 on the diagonal, -1 between its free
    cells) as a quadratic form of the unit vector ``x``, zero on fixed cells."""
    e = 0.0
    for k in ti.static(range(bh * bw)):
        a, b = ti.static(k // bw, k % bw)
        if (p >> k) & 1:
            d = 4.0 * x[k]
            for dd in ti.static(NEIGHBOURS):
                ra, cb = ti.static(a + dd[0], b + dd[1])
                if ti.static(0 <= ra < bh and 0 <= cb < bw):
                    if (p >> ti.static(ra * bw + cb)) & 1:
                        d -= x[ti.static(ra * bw + cb)]
            e += x[k] * d
    return e


@ti.func
def unit_update(src: ti.template(), dst: ti.template(), tab: ti.template(), p, colour, I, t, s,
                omega, bh: ti.template(), bw: ti.template(), rep: ti.template(),
                full: ti.template()):
    """Relax unit ``[colour, I, t]`` with free pattern ``p`` (``full``: see :func:`unit_solve`).

    Reads from ``src``, writes the relaxed free cells to ``dst``
    (``u_new = omega * u_exact + (1 - omega) * u_old``, Eq. 8) and returns the
    largest change.  For red-black methods ``src`` and ``dst`` are one array;
    Jacobi passes two.
    """
    x = unit_solve(src, tab, p, colour, I, t, s, bh, bw, rep, full)
    old = src[colour, I, t]
    new = old
    big = 0.0
    for k in ti.static(range(bh * bw)):
        free = 1
        if ti.static(not full):
            free = (p >> k) & 1
        if free:
            new[k] = relax(x[k], old[k], omega, rep)
            big = ti.max(big, change(new[k], old[k], rep))
    dst[colour, I, t] = new
    return big
