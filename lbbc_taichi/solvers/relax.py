"""A relaxation's field: the paper's red-black sweeps of a unit (:mod:`.driver`), with
omega estimated first where it is ``"auto"`` (:mod:`.spectrum`)."""

import time

import numpy as np

from .driver import run
from .grid import tile
from .omega import auto_omega
from .result import SolveResult
from .spectrum import jacobi_radius


def relax(scene, opts):
    """A relaxation's temperature or complement field: red-black sweeps (:mod:`.driver`)."""
    m, omega, tol, max_iter = opts.method, opts.omega, opts.tol, opts.max_iter
    t0 = time.perf_counter()
    grid = tile(scene, *m.unit)                       # one tiling for the estimate and the sweeps
    radius, omega_seconds, compile_seconds = float("nan"), 0.0, 0.0
    if not m.relaxed:
        omega = 1.0
    elif omega == "auto":
        est = jacobi_radius(scene, m, grid=grid)
        radius, omega_seconds, compile_seconds = est.mu, est.seconds, est.compile_seconds
        omega = auto_omega(est.mu)
    if opts.representation == "complement" and omega > 1.0:
        field, history, converged, sweep_compile = two_phases(
            scene, m, omega, tol, max_iter, opts.initial, opts.progress, grid)
    else:
        field, history, converged, sweep_compile = run(
            scene, m, omega, tol, max_iter, initial=opts.initial, progress=opts.progress,
            representation=opts.representation, grid=grid)
    compile_seconds += sweep_compile
    return SolveResult(
        u=field, iterations=len(history), converged=converged,
        max_change=float(history[-1]) if len(history) else float("nan"), omega=float(omega),
        method=m.name, arch=opts.arch, precision=opts.precision,
        seconds=time.perf_counter() - t0 - compile_seconds, compile_seconds=compile_seconds,
        history=history, tol=tol, free_cells=int(np.count_nonzero(scene.free)),
        radius=radius, omega_seconds=omega_seconds, representation=opts.representation)


def two_phases(scene, m, omega, tol, max_iter, initial, progress, grid):
    """The complement at an omega above 1: over-relax, then relax exactly.

    Over-relaxation converges in the absolute sense but not in the relative one: its
    iteration matrix has negative entries, so the rounding noise of large values
    (about 1e-16 of them) reaches cells whose values are far smaller and never dies
    out there.  Phase 1 therefore solves the complement at ``omega`` to an absolute
    ``tol``; phase 2 continues at omega 1 (block Gauss-Seidel, all weights positive)
    to the relative ``tol``.  ``history`` holds both phases' changes, in order.
    """
    w, h1, ok, c1 = run(scene, m, omega, tol, max_iter, initial=initial, progress=progress,
                        representation="complement", absolute=True, grid=grid)
    w = np.where(scene.free, np.maximum(w, 0.0), w)
    left = max_iter - len(h1)
    if not ok or left < 1:
        return w, h1, False, c1
    shown = None if progress is None else (lambda it, ch: progress(len(h1) + it, ch))
    field, h2, ok, c2 = run(scene, m, 1.0, tol, left, initial=w, progress=shown,
                            representation="complement", grid=grid)
    return field, np.concatenate([h1, h2]), ok, c1 + c2
