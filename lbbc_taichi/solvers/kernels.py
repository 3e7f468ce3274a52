"""The sweep kernel shared by every method: several iterations per launch.

One iteration is one sweep over every unit, stored by colour (:mod:`.grid`).
Red-black methods relax the units of colour 0, then colour 1 (unit ``(I, J)`` has
colour ``(I + J) % 2``), each colour one parallel loop over unit rows; Jacobi
relaxes every unit from one buffer into the other.  Each iteration records its largest change in ``hmax`` and, on the device, stops the run after the first iteration
whose largest change is below ``tol`` (``state = [done, iterations]``), so the
field and the count are exactly those of that iteration however rarely the host
reads them back.
"""

import os

import taichi as ti

from .stencil import FULL, unit_update

#: Unit rows per CPU task: Taichi's default of 512 would put a whole 512^2 grid
#: on one thread.
ROWS_PER_TASK = 4

#: On the CPU backend, grids with fewer cells than this sweep on one thread.  Taichi 1.7.4
#: spends about 100 us starting each parallel loop here (2 threads; 200 us for a kernel of
#: two 128-row loops against 23 us serialized), and on this 2-thread machine two threads
#: sweep no faster than one up to 1024^2 (bench/results/profile.md).
SERIAL_CELLS = 1_500_000 if (os.cpu_count() or 1) <= 2 else 65_536


def serial_sweeps(arch, cells):
    """Whether a sweep over ``cells`` cells runs its loops serialized."""
    return arch == "cpu" and cells < SERIAL_CELLS


nd1 = ti.types.ndarray(ndim=1)
nd3 = ti.types.ndarray(ndim=3)


@ti.func
def unit_row(colour, I, width):
    """``(s, lo, hi)``: unit ``[colour, I, t]`` is unit ``J = 2 t + s`` of its row, and
    ``lo <= t < hi`` are the row's units inside the ghost ring and their neighbours."""
    s = (I + colour) % 2
    return s, 1 - s, width - s


@ti.func
def _row_pass(src: ti.template(), dst: ti.template(), tab: ti.template(), pat: ti.template(),
              hmax: ti.template(), state: ti.template(), j, active,
              omega, colour: ti.template(), bh: ti.template(), bw: ti.template(),
              serial: ti.template(), rep: ti.template()):
    """Relax the units of one colour row by row, in parallel unless ``serial``."""
    ti.loop_config(block_dim=ROWS_PER_TASK, serialize=serial)
    for I in range(1, pat.shape[1] - 1):
        if state[0] == 0 and active:
            big = 0.0
            s, lo, hi = unit_row(colour, I, pat.shape[2])
            for t in range(lo, hi):
                p = ti.cast(pat[colour, I, t], ti.i32)
                if p == ti.static(FULL[bh * bw]):
                    big = ti.max(big, unit_update(src, dst, tab, p, colour, I, t, s,
                                                  omega, bh, bw, rep, True))
                elif p != 0:
                    big = ti.max(big, unit_update(src, dst, tab, p, colour, I, t, s,
                                                  omega, bh, bw, rep, False))
            ti.atomic_max(hmax[j], big)


@ti.kernel
def sweep(u: nd3, v: nd3, tab: nd3, pat: nd3, hmax: nd1, state: nd1,
          it0: ti.i32, it_end: ti.i32, j0: ti.i32, omega: float, tol: float,
          bh: ti.template(), bw: ti.template(), n: ti.template(), jacobi: ti.template(),
          serial: ti.template(), rep: ti.template()):
    """Run iterations ``it0 .. it0+n-1`` (those below ``it_end``) unless already done.

    Iteration ``it0 + s`` records its largest change into ``hmax[j0 + s]``.  Jacobi
    reads ``u`` and writes ``v`` on even iterations and the other way on odd ones
    (``it0`` must be even).
    """
    for s in ti.static(range(n)):
        active = it0 + s < it_end
        if state[0] == 0 and active:
            hmax[j0 + s] = 0.0
        for colour in ti.static(range(2)):
            if ti.static(not jacobi):
                _row_pass(u, u, tab, pat, hmax, state, j0 + s, active, omega, colour, bh, bw, serial, rep)
            elif ti.static(s % 2 == 0):
                _row_pass(u, v, tab, pat, hmax, state, j0 + s, active, omega, colour, bh, bw, serial, rep)
            else:
                _row_pass(v, u, tab, pat, hmax, state, j0 + s, active, omega, colour, bh, bw, serial, rep)
        if state[0] == 0 and active:
            if hmax[j0 + s] < tol:
                state[0] = 1
                state[1] = it0 + s + 1
