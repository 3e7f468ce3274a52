"""The 5-point stencil and the exact block solves, written once for every method.

A method updates units of ``bh x bw`` cells (1x1 point, 1x2 EG, 2x2 4EG).  Each
unit solves its own equations exactly, the values of its neighbours (and of its
fixed cells) moved to the right-hand side; with ``p`` the pattern of free cells
in the unit (bit ``k`` for cell ``k = a*bw + b``), ``TABLE[p]`` is the inverse of
the free cells' matrix embedded in a ``n x n`` matrix, zero on fixed cells.
For the full 2x2 unit it is the paper's ``(1/24)[[7,2,2,1], ...]`` (Eq. 6).

The same stencil serves every representation of the field (``rep``, static):
``TEMPERATURE`` (the paper's u) and ``COMPLEMENT`` (w = 1 - u) are plain values;
``SCALED`` stores ``w`` as a float mantissa and an integer exponent per cell
(``w = m 2^e``), so that ``w`` never underflows: a unit is solved at a reference
exponent, every term rescaled by ``2^(e - reference)`` (an exponent difference, no
exp or log), and every sum stays a sum of non-negative terms, exact to the last bits
whatever the magnitudes.  Units are addressed ``[base + colour, I, t]`` (:mod:`.grid`), ``base``
the first colour of a field in a batch of fields stacked along the first axis.
"""

import functools
from typing import NamedTuple

import numpy as np
import taichi as ti

from .scaled import ZERO_EXPONENT, power_of_two, split_float

NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))
TEMPERATURE, COMPLEMENT, SCALED = 0, 1, 2
CODES = {"temperature": TEMPERATURE, "complement": COMPLEMENT, "log": SCALED}
#: The pattern of a unit of ``n`` cells that are all free.
FULL = {n: (1 << n) - 1 for n in (1, 2, 4)}
#: Patterns whose free cells are not connected inside the unit (the two diagonals of a
#: 2x2 unit): each cell is its own problem, and the two may differ by any factor.
SPLIT = {1: (), 2: (), 4: (0b0110, 0b1001)}


class Unit(NamedTuple):
    """What a unit solve is at compile time (a static argument): ``bh x bw`` cells; ``full``
    every cell free (no branch: the inverse compiled in as constants); ``scaled`` storage
    (mantissas and exponents) and its precision ``f64``."""

    bh: int
    bw: int
    full: bool = False
    scaled: bool = False
    f64: bool = True


@ti.func
def place(base, colour, I, t, s):
    """A unit's address as one vector: ``[base + colour, I, t]`` in the storage, ``s`` the
    side its row's neighbours sit on (:func:`.kernels.unit_row`)."""
    return ti.Vector([base, colour, I, t, s], dt=ti.i32)


@ti.func
def unit_of(src: ti.template(), at):
    """The unit at ``at`` (:func:`place`) of ``src``: its vector of cells."""
    return src[at[0] + at[1], at[2], at[3]]


@ti.func
def set_unit(dst: ti.template(), at, value):
    """Store ``value`` as the unit at ``at`` of ``dst``."""
    dst[at[0] + at[1], at[2], at[3]] = value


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
def near(src: ti.template(), at, d: ti.template()):
    """The entry of the unit beside unit ``[base + colour, I, t]`` in direction
    ``NEIGHBOURS[d]`` (``at`` from :func:`place`; ``s = (I + colour) % 2``; see :mod:`.grid`
    for the layout)."""
    base, colour, I, t, s = at[0], at[1], at[2], at[3], at[4]
    o = base + 1 - colour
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
def outside_sum(src: ti.template(), ex: ti.template(), at, unit: ti.template(), ref):
    """For each cell of the unit at ``at``, the sum of its 5-point neighbours outside the
    unit, read from ``src`` (``unit.scaled``: each term rescaled to ``2^ref[k]``)."""
    bh, bw = ti.static(unit.bh, unit.bw)
    n = ti.static(bh * bw)
    out = ti.Vector([0.0] * n)
    for d in ti.static(range(4)):
        side = near(src, at, d)
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            ra, cb = ti.static(a + NEIGHBOURS[d][0], b + NEIGHBOURS[d][1])
            if ti.static(not (0 <= ra < bh and 0 <= cb < bw)):
                j = ti.static((ra % bh) * bw + cb % bw)
                term = side[j]
                if ti.static(unit.scaled):
                    term *= power_of_two(near(ex, at, d)[j] - ref[k], unit.f64)
                out[k] += term
    return out


@ti.func
def unit_solve(src: ti.template(), ex: ti.template(), tab: ti.template(), p, at,
               unit: ti.template(), ref, extra):
    """``x``, the exact solve of the unit at ``at`` (:func:`place`) with free pattern ``p``.

    The right-hand side ``r`` of the unit's free cells is the values of their
    neighbours outside the unit and of the fixed cells inside it, read from
    ``src``, plus ``extra`` (a source term per cell, or 0); ``x = TABLE[p] r`` (zero on
    fixed cells).  With ``unit.scaled`` the values are mantissas whose exponents ``ex``
    holds, and each term of cell ``k`` is rescaled to ``2^ref[k]`` (``x[k]`` is then
    relative to ``2^ref[k]``; cells that the inverse couples must share their ``ref``).
    With ``unit.full`` every cell of the unit is free -- nearly all units are -- and the
    code has no branch: the inverse is compiled in as constants.
    """
    bh, bw = ti.static(unit.bh, unit.bw)
    n = ti.static(bh * bw)
    inverse = ti.static(block_table(bh, bw)[-1].tolist())
    rhs = outside_sum(src, ex, at, unit, ref) + extra
    x = ti.Vector([0.0] * n)
    if ti.static(unit.full):
        for k in ti.static(range(n)):
            for m in ti.static(range(n)):
                x[k] += ti.static(inverse[k][m]) * rhs[m]
    else:
        own = unit_of(src, at)
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            for d in ti.static(NEIGHBOURS):
                ra, cb = ti.static(a + d[0], b + d[1])
                if ti.static(0 <= ra < bh and 0 <= cb < bw):
                    j = ti.static(ra * bw + cb)
                    if (p >> j) & 1 == 0:
                        term = own[j]
                        if ti.static(unit.scaled):
                            term *= power_of_two(unit_of(ex, at)[j] - ref[k], unit.f64)
                        rhs[k] += term
        for k in ti.static(range(n)):
            if (p >> k) & 1:
                for m in ti.static(range(n)):
                    if (p >> m) & 1:
                        x[k] += tab[p, k, m] * rhs[m]
    return x


@ti.func
def unit_residual(src: ti.template(), p, at, unit: ti.template(), extra):
    """``extra + sum of the 5-point neighbours - 4 x`` at each free cell of the unit at
    ``at`` of ``src`` (zero on fixed cells): the residual of ``A x = extra`` when fixed
    cells hold their Dirichlet values."""
    bh, bw, full = ti.static(unit.bh, unit.bw, unit.full)
    n = ti.static(bh * bw)
    own = unit_of(src, at)
    out = outside_sum(src, src, at, unit, 0) + extra
    for k in ti.static(range(n)):
        a, b = ti.static(k // bw, k % bw)
        for d in ti.static(NEIGHBOURS):
            ra, cb = ti.static(a + d[0], b + d[1])
            if ti.static(0 <= ra < bh and 0 <= cb < bw):
                out[k] += own[ti.static(ra * bw + cb)]
        out[k] -= 4.0 * own[k]
        if not is_free(p, k, full):
            out[k] = 0.0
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


def smallest_normal():
    """The smallest normal number of the running precision (read when a kernel compiles)."""
    from .. import backend

    return float(np.finfo(np.float32 if backend.current()[1] == "f32" else np.float64).tiny)


@ti.func
def unit_update(src: ti.template(), dst: ti.template(), tab: ti.template(), p, at, omega,
                unit: ti.template(), rep: ti.template()):
    """Relax the unit at ``at`` with free pattern ``p`` (``unit``: see :func:`unit_solve`)
    in the temperature or the complement.

    Reads from ``src``, writes the relaxed free cells to ``dst``
    (``u_new = omega * u_exact + (1 - omega) * u_old``, Eq. 8) and returns the
    largest change: ``|u_new - u_old|``, relative to ``|u_new|`` for the complement
    (to the smallest normal number below it, :func:`smallest_normal`: subnormal numbers
    carry too few digits).  For red-black
    methods ``src`` and ``dst`` are one array; Jacobi passes two.
    """
    x = unit_solve(src, src, tab, p, at, unit, 0, 0.0)
    old = unit_of(src, at)
    new = old
    big = 0.0
    for k in ti.static(range(unit.bh * unit.bw)):
        if is_free(p, k, unit.full):
            new[k] = omega * x[k] + (1.0 - omega) * old[k]
            step = ti.abs(new[k] - old[k])
            if ti.static(rep == COMPLEMENT):
                step = step / ti.max(ti.abs(new[k]), ti.static(smallest_normal()))
            big = ti.max(big, step)
    set_unit(dst, at, new)
    return big


@ti.func
def is_free(p, k: ti.template(), full: ti.template()):
    """Whether cell ``k`` of a unit with free pattern ``p`` is free (always, when ``full``)."""
    free = True
    if ti.static(not full):
        free = (p >> k) & 1 == 1
    return free


@ti.func
def term_exponents(ex: ti.template(), p, at, unit: ti.template()):
    """For each cell of the unit at ``at``, the largest exponent among the terms of its
    right-hand side (``ZERO_EXPONENT`` where all are zero)."""
    bh, bw, full = ti.static(unit.bh, unit.bw, unit.full)
    n = ti.static(bh * bw)
    out = ti.Vector([ZERO_EXPONENT] * n, dt=ti.i32)
    for d in ti.static(range(4)):
        side = near(ex, at, d)
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            ra, cb = ti.static(a + NEIGHBOURS[d][0], b + NEIGHBOURS[d][1])
            if ti.static(not (0 <= ra < bh and 0 <= cb < bw)):
                out[k] = ti.max(out[k], side[ti.static((ra % bh) * bw + cb % bw)])
    if ti.static(not full):
        own = unit_of(ex, at)
        for k in ti.static(range(n)):
            a, b = ti.static(k // bw, k % bw)
            for d in ti.static(NEIGHBOURS):
                ra, cb = ti.static(a + d[0], b + d[1])
                if ti.static(0 <= ra < bh and 0 <= cb < bw):
                    if (p >> ti.static(ra * bw + cb)) & 1 == 0:
                        out[k] = ti.max(out[k], own[ti.static(ra * bw + cb)])
    return out


@ti.func
def scaled_update(m: ti.template(), ex: ti.template(), tab: ti.template(), p, at,
                  unit: ti.template()):
    """Solve the unit at ``at`` exactly (block Gauss-Seidel, omega 1) in the scaled field
    ``w = m 2^e`` (mantissas ``m``, exponents ``ex``, one per cell; ``unit.scaled``).

    A unit whose free cells are connected is solved at one reference, the largest
    exponent among the terms of its free cells' right-hand sides: every term is
    rescaled by a power of two ``<= 1`` (a term below the smallest normal number next
    to the largest is dropped; it is below the rounding of the largest).  The cells of
    a split pattern (``SPLIT``) are separate problems, each at its own reference.
    Each new value is stored with its mantissa in [1, 2); fixed cells keep theirs.
    Returns the largest relative change ``|w_new - w_old| / w_new`` of the free cells
    (1 for a cell that was zero).
    """
    bh, bw, full, f64 = ti.static(unit.bh, unit.bw, unit.full, unit.f64)
    n = ti.static(bh * bw)
    ref = term_exponents(ex, p, at, unit)
    split = False
    for q in ti.static(SPLIT[n]):
        if ti.static(not full):
            if p == q:
                split = True
    if not split:
        top = ZERO_EXPONENT
        for k in ti.static(range(n)):
            if is_free(p, k, full):
                top = ti.max(top, ref[k])
        ref = ti.Vector([top] * n, dt=ti.i32)
    x = unit_solve(m, ex, tab, p, at, unit, ref, 0.0)
    old, old_e = unit_of(m, at), unit_of(ex, at)
    new, new_e = old, old_e
    big = 0.0
    for k in ti.static(range(n)):
        if is_free(p, k, full):
            if x[k] > 0.0:
                mantissa, shift = split_float(x[k], f64)
                new[k] = mantissa
                new_e[k] = ref[k] + shift
                before = old[k] * power_of_two(old_e[k] - new_e[k], f64)
                big = ti.max(big, ti.abs(new[k] - before) / new[k])
    set_unit(m, at, new)
    set_unit(ex, at, new_e)
    return big
