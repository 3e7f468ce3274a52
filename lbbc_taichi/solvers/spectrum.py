"""The (block) Jacobi spectral radius of a scene, by red-black Lanczos on the device.

``omega="auto"`` needs ``mu``, the spectral radius of the block Jacobi matrix
``B = D^-1 N`` of the scene's free cells (``D`` the units' own equations, ``N``
the couplings between units), for ``omega_opt = 2 / (1 + sqrt(1 - mu^2))``.

``B`` is self-adjoint in the ``D`` inner product, so Lanczos applies, and it
couples each unit only to units of the other colour.  Started on the units of
one colour, the Lanczos vectors then alternate colours: every diagonal
coefficient is zero, and a step computes one colour from the other through
the same exact unit solve the sweeps use (``stencil.unit_solve``) -- half a
sweep.  The largest Ritz value rises monotonically to ``mu`` from below, so a
stopped estimate errs toward the safe side (an omega below the optimum).
"""

import time
from dataclasses import dataclass

import numpy as np
import taichi as ti

from .. import backend
from .grid import tile
from .kernels import PARALLEL_UNROLL, loop_form, nd1, nd3, unit_row, unit_segment
from .omega import optimal_omega
from .stencil import FULL, Unit, block_table, place, unit_energy, unit_solve

#: Stop when the implied optimal omega moved by less than this since the last check.
OMEGA_TOL = 2e-4


@dataclass(frozen=True)
class RadiusEstimate:
    """``mu`` and what it cost: Lanczos ``steps`` (half sweeps each) and ``seconds``."""

    mu: float
    steps: int
    seconds: float
    compile_seconds: float


@ti.kernel
def _start(v: nd3, tab: nd3, pat: nd3, beta: nd1, segments: ti.template(), bh: ti.template(),
           bw: ti.template(), serial: ti.template()):
    """``w_0 = D^-1 1`` on the units of colour 1, zero elsewhere; ``beta[0]`` its D norm."""
    n = ti.static(bh * bw)
    beta[0] = 0.0
    ti.loop_config(serialize=serial)
    for q in range((pat.shape[1] - 2) * segments):
        I, _, lo, hi = unit_segment(1, q, segments, pat.shape[2])
        acc = 0.0
        for t in range(lo, hi):
            p = ti.cast(pat[1, I, t], ti.i32)
            if p != 0:
                x = ti.Vector([0.0] * n)
                for k in ti.static(range(n)):
                    for m in ti.static(range(n)):
                        x[k] += tab[p, k, m]
                    acc += x[k]               # <D^-1 1, D^-1 1>_D = 1 . D^-1 1
                v[1, I, t] = x
        ti.atomic_add(beta[0], acc)
    beta[0] = ti.sqrt(beta[0])


@ti.func
def _unit_step(v: ti.template(), tab: ti.template(), p, colour: ti.template(), I, t, s, a, b,
               bh: ti.template(), bw: ti.template(), full: ti.template()):
    """Overwrite unit ``[colour, I, t]`` of ``v`` with ``a B w - b w_old`` there (``w`` the
    other colour's vector, ``w_old`` this one's); return its share of the squared D norm."""
    x = unit_solve(v, v, tab, p, place(0, colour, I, t, s), ti.static(Unit(bh, bw, full)), 0,
                   0.0)
    x = a * x - b * v[colour, I, t]      # zero on fixed cells, as both terms are
    v[colour, I, t] = x
    return unit_energy(x, p, bh, bw)


@ti.func
def _step_units(v: ti.template(), tab: ti.template(), pat: ti.template(), beta: ti.template(), k,
                a, b, colour: ti.template(), I, s, lo, hi, bh: ti.template(), bw: ti.template()):
    """Step ``k`` on units ``lo <= t < hi`` of unit row ``I``; add their norm to ``beta[k + 1]``."""
    acc = 0.0
    for t in range(lo, hi):
        p = ti.cast(pat[colour, I, t], ti.i32)
        if p == ti.static(FULL[bh * bw]):
            acc += _unit_step(v, tab, p, colour, I, t, s, a, b, bh, bw, True)
        elif p != 0:
            acc += _unit_step(v, tab, p, colour, I, t, s, a, b, bh, bw, False)
    ti.atomic_add(beta[k + 1], acc)


@ti.func
def _step(v: ti.template(), tab: ti.template(), pat: ti.template(), beta: ti.template(), k, k_end,
          colour: ti.template(), segments: ti.template(), bh: ti.template(), bw: ti.template()):
    """Lanczos step ``k`` (on colour ``k % 2``) unless ``k >= k_end`` or the last vector was 0."""
    active = k < k_end and beta[k] > 0
    a, b = 0.0, 0.0
    if active:
        a = 1.0 / beta[k]
        if k > 0:
            b = beta[k] / beta[k - 1]
        beta[k + 1] = 0.0
    if ti.static(segments == 1):                  # as in kernels._colour_pass
        for I in range(1, pat.shape[1] - 1):
            if active:
                s, lo, hi = unit_row(colour, I, pat.shape[2])
                _step_units(v, tab, pat, beta, k, a, b, colour, I, s, lo, hi, bh, bw)
    else:
        for q in range((pat.shape[1] - 2) * segments):
            if active:
                I, s, lo, hi = unit_segment(colour, q, segments, pat.shape[2])
                _step_units(v, tab, pat, beta, k, a, b, colour, I, s, lo, hi, bh, bw)
    if active:
        beta[k + 1] = ti.sqrt(ti.max(beta[k + 1], 0.0))


# arguments: launched every chunk of the power iteration's steps (bench/results/argpack-cpu.md:
# an argpack costs a CPU launch more).
@ti.kernel
def _steps(v: nd3, tab: nd3, pat: nd3, beta: nd1, k0: ti.i32, k_end: ti.i32, n: ti.i32,
           segments: ti.template(), bh: ti.template(), bw: ti.template(), serial: ti.template()):
    """Lanczos steps ``k0 .. k0+n-1`` (those below ``k_end``; ``k0`` and ``n`` even).

    ``v`` holds unnormalised Lanczos vectors ``w_j = beta[j] q_j``: before step ``k``,
    ``w_k`` on colour ``(k + 1) % 2`` and ``w_(k-1)`` on colour ``k % 2``.  Step ``k``
    overwrites the latter with ``w_(k+1) = B q_k - beta_k q_(k-1)`` and stores its
    D norm in ``beta[k + 1]``, so no pass divides by a norm.  ``serial``: one serial
    loop over pairs of steps; else ``PARALLEL_UNROLL`` (``n``) steps unrolled, each one
    parallel loop (as in ``kernels.sweep``).
    """
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for pair in range((n + 1) // 2):          # a last odd step stops at k_end
            _step(v, tab, pat, beta, k0 + 2 * pair, k_end, 0, segments, bh, bw)
            _step(v, tab, pat, beta, k0 + 2 * pair + 1, k_end, 1, segments, bh, bw)
    else:
        for st in ti.static(range(PARALLEL_UNROLL)):
            _step(v, tab, pat, beta, k0 + st, k_end, st % 2, segments, bh, bw)


def largest_ritz_value(beta):
    """Largest eigenvalue of the tridiagonal matrix with zero diagonal and ``beta`` beside it,
    by bisection on the tridiagonal matrix itself (LAPACK's ``stebz`` through scipy): linear
    in the steps, where a dense eigensolver would be cubic."""
    from scipy.linalg import eigh_tridiagonal

    b = np.asarray(beta, dtype=np.float64)
    if len(b) == 0:
        return 0.0
    n = len(b) + 1
    top = eigh_tridiagonal(np.zeros(n), b, eigvals_only=True, select="i",
                           select_range=(n - 1, n - 1))
    return float(max(top[0], 0.0))


def jacobi_radius(scene, method, max_steps=None, grid=None):
    """Estimate the block Jacobi spectral radius of ``scene`` for ``method``'s unit
    (``grid``: the scene tiled for that unit, :func:`.grid.tile`, if at hand).

    Returns
    -------
    RadiusEstimate
    """
    _, precision = backend.require()
    fdt = ti.f64 if precision == "f64" else ti.f32
    npdt = np.float64 if precision == "f64" else np.float32
    bh, bw = method.unit
    grid = tile(scene, bh, bw) if grid is None else grid
    if not grid.pattern.any():
        return RadiusEstimate(0.0, 0, 0.0, 0.0)
    if max_steps is None:
        max_steps = 8 * max(scene.shape) + 64
    v = backend.to_device(np.zeros(grid.values.shape, dtype=npdt), ti.types.vector(bh * bw, fdt))
    tab = backend.to_device(block_table(bh, bw).astype(npdt), fdt)
    pat = backend.to_device(grid.pattern, ti.u8)
    beta = ti.ndarray(fdt, shape=max_steps + 1)

    t0 = time.perf_counter()
    serial, segments = loop_form(backend.current()[0], grid)
    _steps(v, tab, pat, beta, 0, 0, 2, segments, bh, bw, serial)   # compiles, changes nothing
    ti.sync()
    compile_seconds = time.perf_counter() - t0

    t0 = time.perf_counter()
    _start(v, tab, pat, beta, segments, bh, bw, serial)
    k, mu, last_omega, check = 0, 0.0, 1.0, 16
    while k < max_steps:
        stop = min(k + check, max_steps)
        per_launch = stop - k if serial else PARALLEL_UNROLL
        for k0 in range(k, stop, per_launch):
            _steps(v, tab, pat, beta, k0, stop, per_launch, segments, bh, bw, serial)
        b = beta.to_numpy()[1:stop + 1].astype(np.float64)
        k = stop
        done = not np.all(b > 1e-12)              # an invariant subspace: the Ritz values are exact
        if done:
            b = b[: int(np.argmin(b > 1e-12))]
        mu = largest_ritz_value(b)
        omega = optimal_omega(mu)
        if done or omega - last_omega < OMEGA_TOL:
            break
        last_omega = omega
        check = max(16, k // 16 * 2)      # fewer checks as it settles; k stays even
    return RadiusEstimate(min(mu, 1.0), k, time.perf_counter() - t0, compile_seconds)
