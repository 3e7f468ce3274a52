"""Harmonic-field solvers: Jacobi, GS, SOR, EGSOR and 4EGSOR as red-black Taichi kernels."""

import math
import time

import numpy as np

from ..errors import LbbcError
from ..representation import REPRESENTATIONS, check_representation
from . import point, block  # noqa: F401,I001  (registers the methods, in this order)
from .driver import run
from .grid import tile
from .omega import auto_omega, check_omega, optimal_omega
from .registry import METHODS, Method, available_methods
from .result import SolveResult
from .spectrum import jacobi_radius

#: Archs whose Taichi backend has no float64 exp/log (SPIR-V's GLSL.std.450 is 32-bit only).
NO_F64_EXP = ("vulkan", "opengl", "metal")
#: float32 resolves about 1e-7 of the field's range: a tolerance below this cannot be met.
F32_TOL_FLOOR = 1e-6


def get_method(name):
    """The registered :class:`Method` called ``name``."""
    if name not in METHODS:
        raise LbbcError(f"method: unknown method {name!r}; expected one of {', '.join(METHODS)}")
    return METHODS[name]


def default_max_iter(scene):
    """Enough sweeps for Gauss-Seidel on this grid to reach 1e-10 (about 3 N^2 for N^2)."""
    h, w = scene.shape
    return max(10_000, 4 * max(h, w) ** 2)


def solve(scene, method="4egsor", *, omega="auto", tol=1e-10, max_iter=None, initial=None,
          progress=None, representation="temperature"):
    """Solve Laplace's equation on ``scene``: walls and goal fixed, free cells harmonic.

    Parameters
    ----------
    scene : Scene
    method : str
        One of :func:`available_methods` (``jacobi``, ``gs``, ``sor``, ``egsor``, ``4egsor``).
    omega : float in (0, 2) or "auto"
        Relaxation factor; ``"auto"`` uses Young's ``2 / (1 + sqrt(1 - mu^2))``, raised by
        2 % of its distance to 2 (:func:`.omega.auto_omega`), with ``mu`` the scene's
        (block) Jacobi spectral radius, estimated by Lanczos first (:mod:`.spectrum`;
        its time is part of ``seconds``, reported in ``omega_seconds``).
        Ignored (1) by ``jacobi`` and ``gs``.
    tol : float
        Stop after the first iteration whose largest change is below ``tol``.
    max_iter : int, optional
        Bound on iterations; reaching it returns ``converged=False``.
    initial : ndarray, optional
        Start values of the free cells, in the representation (default 0, as in the
        paper; ``-inf`` for ``log``).
    progress : callable, optional
        ``progress(iterations, max_change)`` after every read-back.
    representation : {"temperature", "complement", "log"}
        What is stored and iterated: the paper's ``u`` (walls 1, goal 0); its complement
        ``w = 1 - u`` (walls 0, goal 1), which keeps relative precision down to ~1e-308
        where ``1 - u`` is lost next to 1.0; or ``p = log w``, which never underflows.
        ``max_change`` is ``max |u' - u|``, ``max |w' - w| / |w'|`` and ``max |p' - p|``
        (the change of ``log w``) respectively.  With ``omega="auto"`` the complement
        and log fields are solved in two phases (over-relaxed to an absolute ``tol``,
        then exact block Gauss-Seidel to the relative one; see ``_two_phases``).

    Returns
    -------
    SolveResult

    Notes
    -----
    The stopping rule bounds the last change, not the error: the error is about
    ``rho / (1 - rho)`` times the change, ``rho`` the iteration's convergence
    rate, so Jacobi and Gauss-Seidel (rho near 1) stop far from the solution
    at a tolerance that leaves SOR and the block methods within 1e-8.
    """
    from .. import backend

    m = get_method(method)
    omega = check_omega(omega)
    check_representation(representation)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (tol > 0 and math.isfinite(tol)):
        raise LbbcError(f"tol: expected a positive number, got {tol!r}")
    arch, precision = backend.require()
    if representation == "log" and arch in NO_F64_EXP and precision == "f64":
        raise LbbcError(f"representation: 'log' needs float64 exp and log on the device, which "
                        f"Taichi's {arch} backend lacks (SPIR-V has no 64-bit Exp); expected "
                        "'complement', precision f32, or the cpu or cuda arch")
    if precision == "f32" and tol < F32_TOL_FLOOR:
        raise LbbcError(f"tol: {tol:g} is below what float32 can resolve; expected tol >= "
                        f"{F32_TOL_FLOOR:g} with precision f32 (use f64 for smaller)")
    if max_iter is None:
        max_iter = default_max_iter(scene)
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise LbbcError(f"max_iter: expected a positive integer, got {max_iter!r}")
    if initial is not None and np.shape(initial) != scene.shape:
        raise LbbcError(f"initial: expected an array of shape {scene.shape}, got {np.shape(initial)}")
    t0 = time.perf_counter()
    grid = tile(scene, *m.unit)                       # one tiling for the estimate and the sweeps
    radius, omega_seconds, compile_seconds = float("nan"), 0.0, 0.0
    if not m.relaxed:
        omega = 1.0
    elif omega == "auto":
        est = jacobi_radius(scene, m, grid=grid)
        radius, omega_seconds, compile_seconds = est.mu, est.seconds, est.compile_seconds
        omega = auto_omega(est.mu)
    if representation != "temperature" and not math.isnan(radius):
        field, history, converged, sweep_compile = _two_phases(
            scene, m, omega, float(tol), int(max_iter), initial, progress, representation, grid)
    else:
        field, history, converged, sweep_compile = run(
            scene, m, omega, float(tol), int(max_iter), initial=initial, progress=progress,
            representation=representation, grid=grid)
    compile_seconds += sweep_compile
    return SolveResult(
        u=field, iterations=len(history), converged=converged,
        max_change=float(history[-1]) if len(history) else float("nan"), omega=float(omega),
        method=m.name, arch=arch, precision=precision,
        seconds=time.perf_counter() - t0 - compile_seconds, compile_seconds=compile_seconds,
        history=history, tol=float(tol), free_cells=int(np.count_nonzero(scene.free)),
        radius=radius, omega_seconds=omega_seconds, representation=representation)


def _two_phases(scene, m, omega, tol, max_iter, initial, progress, representation, grid):
    """``auto`` for the complement and log fields: over-relax, then relax exactly.

    Over-relaxation converges in the absolute sense but not in the relative one: its
    iteration matrix has negative entries, so the rounding noise of large values
    (about 1e-16 of them) reaches cells whose values are far smaller and never dies
    out there.  Phase 1 therefore solves the complement at ``omega`` to an absolute
    ``tol``; phase 2 continues at omega 1 (block Gauss-Seidel, all weights positive,
    exact in log space) to the representation's relative ``tol``.  ``history`` holds
    both phases' changes, in order.
    """
    if initial is not None and representation == "log":
        initial = np.exp(initial)
    w, h1, ok, c1 = run(scene, m, omega, tol, max_iter, initial=initial, progress=progress,
                        representation="complement", absolute=True, grid=grid)
    w = np.where(scene.free, np.maximum(w, 0.0), w)
    if representation == "log":
        with np.errstate(divide="ignore"):
            w = np.log(w)
    left = max_iter - len(h1)
    if not ok or left < 1:
        return w, h1, False, c1
    shown = None if progress is None else (lambda it, ch: progress(len(h1) + it, ch))
    field, h2, ok, c2 = run(scene, m, 1.0, tol, left, initial=w, progress=shown,
                            representation=representation, grid=grid)
    return field, np.concatenate([h1, h2]), ok, c1 + c2


def omega_scan(scene, method, omegas, *, tol=1e-10, max_iter=None, representation="temperature"):
    """The paper's procedure: iterations to converge for each omega.

    Returns
    -------
    dict
        ``{omega: iterations}`` (``None`` where ``max_iter`` was reached).
    """
    out = {}
    for w in omegas:
        r = solve(scene, method, omega=float(w), tol=tol, max_iter=max_iter,
                  representation=representation)
        out[float(w)] = r.iterations if r.converged else None
    return out


__all__ = ["solve", "omega_scan", "available_methods", "get_method", "SolveResult", "Method",
           "METHODS", "optimal_omega", "check_omega", "jacobi_radius",
           "REPRESENTATIONS"]
