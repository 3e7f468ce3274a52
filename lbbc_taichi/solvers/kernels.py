"""The sweep kernel shared by every method: several iterations per launch.

One iteration is one sweep over every unit, stored by colour (:mod:`.grid`).
Red-black methods relax the units of colour 0, then colour 1 (unit ``(I, J)`` has
colour ``(I + J) % 2``), each colour one parallel loop over unit rows (or row
segments); Jacobi relaxes every unit from one buffer into the other.  On the CPU a
grid too small to gain from threads sweeps in one serial loop over its iterations.
Each iteration records its largest change in ``hmax`` and, on the device, stops the
run after the first iteration whose largest change is below ``tol``
(``state = [done, iterations]``), so the field and the count are exactly those of
that iteration however rarely the host reads them back.
"""

import os
from typing import NamedTuple

import taichi as ti

from .stencil import FULL, Unit, place, unit_update

#: Taichi 1.7.4's CPU backend runs a parallel loop of ``n`` iterations on at most
#: ``n // 512`` threads (a loop over the 256 unit rows of a 512^2 grid ran on one), so the
#: sweeps loop over row segments, enough to give each thread 512.
ITERATIONS_PER_THREAD = 512
#: Iterations per launch of a parallel sweep (unrolled in the kernel; even, for Jacobi).
PARALLEL_UNROLL = 2
#: Units per segment on the other backends, where each iteration is one GPU thread.
UNITS_PER_SEGMENT = 16

#: On the CPU backend, grids with fewer cells than this sweep on one thread.  Taichi 1.7.4
#: spends 100-200 us starting each parallel loop here (2 threads), and on this 2-thread
#: machine two threads sweep no faster than one up to 1024^2 (bench/results/profile.md).
SERIAL_CELLS = 1_500_000 if (os.cpu_count() or 1) <= 2 else 65_536


def serial_sweeps(arch, cells):
    """Whether a sweep over ``cells`` cells runs its loops serialized."""
    return arch == "cpu" and cells < SERIAL_CELLS


def loop_form(arch, grid):
    """``(serial, segments)`` for sweeping ``grid`` (a :class:`.grid.UnitGrid`) on ``arch``."""
    serial = serial_sweeps(arch, grid.values.size)
    return serial, segments_per_row(arch, *grid.pattern.shape[1:], serial)


def segments_per_row(arch, rows, width, serial):
    """How many segments the loops cut each of ``rows`` unit rows of ``width`` into: one
    when ``serial``, else a power of two (a compile-time constant: few variants)."""
    if serial:
        return 1
    if arch == "cpu":
        want = -(-ITERATIONS_PER_THREAD * (os.cpu_count() or 1) // rows)
    else:
        want = width // UNITS_PER_SEGMENT
    return 1 << (min(max(want, 1), width) - 1).bit_length()


nd1 = ti.types.ndarray(ndim=1)
nd3 = ti.types.ndarray(ndim=3)
#: A sweep's arrays: the field's two buffers (one for all but Jacobi), the block table, the
#: units' patterns, each iteration's largest change and the run's state ``[done, iterations]``.
SweepArrays = ti.types.argpack(u=nd3, v=nd3, tab=nd3, pat=nd3, hmax=nd1, state=nd1)


class SweepForm(NamedTuple):
    """What a sweep kernel is compiled for (a template: one kernel a form): row segments a
    parallel loop takes, the unit's rows and columns, Jacobi or red-black, one serial loop
    or parallel ones, and the representation's code (:data:`.stencil.CODES`)."""

    segments: int
    bh: int
    bw: int
    jacobi: bool
    serial: bool
    rep: int


@ti.func
def unit_row(colour, I, width):
    """``(s, lo, hi)``: unit ``[colour, I, t]`` is unit ``J = 2 t + s`` of its row, and
    ``lo <= t < hi`` are the row's units inside the ghost ring and their neighbours."""
    s = (I + colour) % 2
    return s, 1 - s, width - s


@ti.func
def unit_segment(colour, q, segments, width):
    """``(I, s, lo, hi)`` of iteration ``q`` of a loop over ``segments`` segments per row:
    the units ``lo <= t < hi`` of unit row ``I`` (see :func:`unit_row`)."""
    I = 1 + q // segments
    k = q % segments
    s, lo, hi = unit_row(colour, I, width)
    return I, s, lo + (hi - lo) * k // segments, lo + (hi - lo) * (k + 1) // segments


@ti.func
def _relax_units(src: ti.template(), dst: ti.template(), tab: ti.template(), pat: ti.template(),
                 hmax: ti.template(), j, omega, colour: ti.template(), I, s, lo, hi,
                 bh: ti.template(), bw: ti.template(), rep: ti.template()):
    """Relax units ``lo <= t < hi`` of unit row ``I`` of ``colour``; fold their largest
    change into ``hmax[j]``."""
    big = 0.0
    for t in range(lo, hi):
        p = ti.cast(pat[colour, I, t], ti.i32)
        at = place(0, colour, I, t, s)
        if p == ti.static(FULL[bh * bw]):
            big = ti.max(big, unit_update(src, dst, tab, p, at, omega,
                                          ti.static(Unit(bh, bw, True)), rep))
        elif p != 0:
            big = ti.max(big, unit_update(src, dst, tab, p, at, omega,
                                          ti.static(Unit(bh, bw, False)), rep))
    ti.atomic_max(hmax[j], big)


@ti.func
def _colour_pass(src: ti.template(), dst: ti.template(), tab: ti.template(), pat: ti.template(),
                 hmax: ti.template(), state: ti.template(), j, active,
                 omega, colour: ti.template(), bh: ti.template(), bw: ti.template(),
                 segments: ti.template(), rep: ti.template()):
    """Relax the units of one colour, a row (or ``segments`` pieces of one) per loop
    iteration: a parallel loop at the kernel's top level, an inner loop in a serial
    kernel.  (The plain loop over rows is kept for one segment: it sweeps a quarter
    faster than the segment loop with one segment.)"""
    if ti.static(segments == 1):
        for I in range(1, pat.shape[1] - 1):
            if state[0] == 0 and active:
                s, lo, hi = unit_row(colour, I, pat.shape[2])
                _relax_units(src, dst, tab, pat, hmax, j, omega, colour, I, s, lo, hi, bh, bw, rep)
    else:
        for q in range((pat.shape[1] - 2) * segments):
            if state[0] == 0 and active:
                I, s, lo, hi = unit_segment(colour, q, segments, pat.shape[2])
                _relax_units(src, dst, tab, pat, hmax, j, omega, colour, I, s, lo, hi, bh, bw, rep)


@ti.func
def _iteration(u: ti.template(), v: ti.template(), tab: ti.template(), pat: ti.template(),
               hmax: ti.template(), state: ti.template(), it, it_end, j, omega, tol,
               forward, segments: ti.template(), bh: ti.template(), bw: ti.template(),
               jacobi: ti.template(), rep: ti.template()):
    """Iteration ``it`` (if below ``it_end`` and not done), its largest change into
    ``hmax[j]``.  Jacobi reads ``u`` and writes ``v`` when ``forward``, else the reverse."""
    active = it < it_end
    if state[0] == 0 and active:
        hmax[j] = 0.0
    for colour in ti.static(range(2)):
        if ti.static(not jacobi):
            _colour_pass(u, u, tab, pat, hmax, state, j, active, omega, colour, bh, bw, segments, rep)
        elif forward:
            _colour_pass(u, v, tab, pat, hmax, state, j, active, omega, colour, bh, bw, segments, rep)
        else:
            _colour_pass(v, u, tab, pat, hmax, state, j, active, omega, colour, bh, bw, segments, rep)
    if state[0] == 0 and active:
        if hmax[j] < tol:
            state[0] = 1
            state[1] = it + 1


@ti.kernel
def sweep(a: SweepArrays, it0: ti.i32, it_end: ti.i32, j0: ti.i32, omega: float, tol: float,
          n: ti.i32, form: ti.template()):
    """Run iterations ``it0 .. it0+n-1`` (those below ``it_end``) unless already done, on
    the arrays ``a``, as ``form`` says (:class:`SweepForm`).

    Iteration ``it0 + s`` records its largest change into ``hmax[j0 + s]``.  Jacobi
    reads ``u`` and writes ``v`` on even iterations and the other way on odd ones
    (``it0`` must be even).  ``serial``: one serial loop over the iterations (the code
    of one iteration, compiled once); else ``PARALLEL_UNROLL`` (``n``) iterations
    unrolled, each colour one parallel loop.
    """
    f = ti.static(form)
    if ti.static(f.serial):
        ti.loop_config(serialize=True)
        for s in range(n):
            _iteration(a.u, a.v, a.tab, a.pat, a.hmax, a.state, it0 + s, it_end, j0 + s, omega,
                       tol, s % 2 == 0, f.segments, f.bh, f.bw, f.jacobi, f.rep)
    else:
        for s in ti.static(range(PARALLEL_UNROLL)):
            _iteration(a.u, a.v, a.tab, a.pat, a.hmax, a.state, it0 + s, it_end, j0 + s, omega,
                       tol, s % 2 == 0, f.segments, f.bh, f.bw, f.jacobi, f.rep)
