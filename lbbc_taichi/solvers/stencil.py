"""The 5-point stencil and the exact block solves, written once for every method.

A method updates units of ``bh x bw`` cells (1x1 point, 1x2 EG, 2x2 4EG).  Each
unit solves its own equations exactly, the values of its neighbours (and of its
fixed cells) moved to the right-hand side; with ``p`` the pattern of free cells
in the unit (bit ``k`` for cell ``k = a*bw + b``), ``TABLE[p]`` is the inverse of
the free cells' matrix embedded in a ``n x n`` matrix, zero on fixed cells.
For the full 2x2 unit it is the paper's ``(1/24)[[7,2,2,1], ...]`` (Eq. 6).
"""

import functools

import numpy as np
import taichi as ti

NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))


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


@ti.func
def unit_solve(src: ti.template(), tab: ti.template(), p, r0, c0, bh: ti.template(),
               bw: ti.template()):
    """``(s, x)`` for the unit with top-left ``(r0, c0)`` and free pattern ``p``.

    ``s`` is the right-hand side of the unit's free cells: the values of their
    neighbours outside the unit and of the fixed cells inside it, read from
    ``src``; ``x = TABLE[p] s`` solves the unit exactly (zero on fixed cells).
    A unit with every cell free -- nearly all of them -- takes a branch whose
    inverse is compiled in as constants.
    """
    n = ti.static(bh * bw)
    full = ti.static((1 << n) - 1)
    inverse = ti.static(block_table(bh, bw)[(1 << n) - 1].tolist())
    s = ti.Vector([0.0] * n)
    x = ti.Vector([0.0] * n)
    for k in ti.static(range(n)):
        a, b = ti.static(k // bw, k % bw)
        for d in ti.static(NEIGHBOURS):
            ra, cb = ti.static(a + d[0], b + d[1])
            if ti.static(not (0 <= ra < bh and 0 <= cb < bw)):
                s[k] += src[r0 + ra, c0 + cb]
    if p == full:
        for k in ti.static(range(n)):
            for m in ti.static(range(n)):
                x[k] += ti.static(inverse[k][m]) * s[m]
    else:
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            for d in ti.static(NEIGHBOURS):
                ra, cb = ti.static(a + d[0], b + d[1])
                if ti.static(0 <= ra < bh and 0 <= cb < bw):
                    if (p >> ti.static(ra * bw + cb)) & 1 == 0:
                        s[k] += src[r0 + ra, c0 + cb]
        for k in ti.static(range(n)):
            for m in ti.static(range(n)):
                x[k] += tab[p, k, m] * s[m]
    return s, x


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
def unit_update(src: ti.template(), dst: ti.template(), tab: ti.template(), p, r0, c0,
                omega, bh: ti.template(), bw: ti.template()):
    """Relax the unit with top-left ``(r0, c0)`` and free pattern ``p``.

    Reads neighbours from ``src``, writes the relaxed free cells to ``dst``
    (``u_new = omega * u_exact + (1 - omega) * u_old``, Eq. 8) and returns the
    largest change.  For red-black methods
    ``src`` and ``dst`` are one array; Jacobi passes two.
    """
    _, x = unit_solve(src, tab, p, r0, c0, bh, bw)
    big = 0.0
    for k in ti.static(range(bh * bw)):
        a, b = ti.static(k // bw, k % bw)
        old = src[r0 + a, c0 + b]
        new = old
        if (p >> k) & 1:
            new = omega * x[k] + (1.0 - omega) * old
            big = ti.max(big, ti.abs(new - old))
        dst[r0 + a, c0 + b] = new
    return big
