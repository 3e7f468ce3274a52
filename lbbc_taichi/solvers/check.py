"""A solve checks its own field: finite where it must be, and the residual of the equation.

Each free cell of a harmonic field equals the mean of its four neighbours (fixed cells and
the outside at their temperatures).  :func:`residual` measures how far a field is from
that, in the sense its representation keeps:

- ``temperature``: ``max |u_i - mean_i|`` (absolute, as ``u`` is stored);
- ``complement``: ``max |w_i - mean_i| / max(w_i, mean_i)`` (relative; below the
  precision's smallest normal number, ``COMPLEMENT_FLOOR``, a value counts absolutely;
  a negative ``w`` is infinitely wrong), or absolute as the temperature's for a solve that
  stopped on an absolute criterion (multigrid's residual);
- ``log``: ``max |1 - mean_i / w_i|`` from the differences ``p_j - p_i`` (relative, at any
  magnitude).  A cell at ``w = 0`` (``-inf``) next to a cell above 0 is infinitely wrong:
  the goal's whole connected region must hold finite values, and nothing else may.

A NaN anywhere on a free cell is an infinite residual.  :func:`verify` turns a residual
above a method's bound (:func:`bound`) into a one-line error, so a field that is not a
solution is never reported ``converged``.

What it proves, and what not.  A passed check bounds the residual -- how far each cell is
from the mean of its neighbours -- not the error, the distance from the solution: the error
is the residual carried through the inverse of the 5-point matrix, up to about ``N^2 / 8``
times larger on a grid of side ``N``, and an iteration whose convergence rate is near 1
stops with a small residual far from the solution.  Measured: ``gs`` on fig3b at 128 passes
with a residual of 1.0e-10 and an error of 1.4e-7 against SuperLU (``4egsor``: 3.9e-11 and
4.8e-10).  It does prove that the field is finite exactly where it must be, and that the
log field's region of finite values is the goal's; the benchmark (:mod:`..bench`) measures
the error itself against an independent sparse LU solve.
"""

import numpy as np

from ..errors import LbbcError

#: Below the smallest normal number of the precision a complement's value counts absolutely,
#: as the stopping rule counts it (``stencil.smallest_normal``): subnormals carry too few
#: digits for a relative residual.
COMPLEMENT_FLOOR = {"f64": float(np.finfo(np.float64).tiny), "f32": float(np.finfo(np.float32).tiny)}
#: How far above the stopping tolerance an iteration's residual may stand: after a sweep a
#: cell's residual is its own over-relaxed part plus its neighbours' later changes, at most
#: three times the largest change (measured: at most 1.0x on fig3b, rooms and maze-128 for
#: every method and representation; multigrid's criterion is the residual itself).
SWEEP_FACTOR = 8.0
#: The log field's check clips each neighbour's log ratio to this: a ratio to a cell at
#: ``w = 0`` (``-inf``) counts ``e^-60`` (1e-26), not 0, and one of a wrong field at least
#: ``e^60`` -- an infinite residual is then about 1e25 (a harmonic field's are within ln 4).
EXP_CLIP = 60.0
#: The residual an exact solve leaves, per precision: rounding in sums of positive terms.
EXACT_RESIDUAL = {"f64": 1e-9, "f32": 1e-3}


def _neighbour_sum(a, pad):
    """The sum of each cell's four neighbours, ``pad`` outside the grid."""
    p = np.pad(a, 1, constant_values=pad)
    return p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:]


def residual(scene, field, representation, absolute=False, precision="f64"):
    """The field's largest residual over the free cells of ``scene``, in the sense of its
    representation (see the module's note; ``absolute`` measures the complement's as the
    temperature's, for a solve stopped on an absolute criterion); ``inf`` where a value is
    NaN or where the log field's region of finite values is not the goal's."""
    free = scene.kind == 0
    if not free.any():
        return 0.0
    f = np.asarray(field, dtype=np.float64)
    if np.isnan(f).any() and np.isnan(f[free]).any():      # (the first test is the fast one)
        return float("inf")
    if representation == "temperature":
        u = np.where(free, f, scene.values)
        if not np.isfinite(u[free]).all():
            return float("inf")
        return float(np.abs(u - _neighbour_sum(u, scene.outside) / 4.0)[free].max())
    w_fixed = 1.0 - scene.values
    if representation == "complement":
        w = np.where(free, f, w_fixed)
        if not np.isfinite(w[free]).all() or (not absolute and (w[free] < 0).any()):
            return float("inf")                    # relative precision keeps w >= 0
        mean = _neighbour_sum(w, 1.0 - scene.outside) / 4.0
        scale = 1.0 if absolute else np.maximum(np.maximum(w, mean), COMPLEMENT_FLOOR[precision])
        return float((np.abs(w - mean) / scale)[free].max())
    # full-grid passes only: no boolean indexing or masked reduction, and no NaN or
    # infinity into exp (numpy's exp takes a slow path for them); 4.9 against 11 ms at 512^2
    with np.errstate(divide="ignore"):
        p = np.where(free, f, np.log(w_fixed, out=np.full(f.shape, -np.inf),
                                     where=~free & (w_fixed > 0)))
        outside = np.log(1.0 - scene.outside) if scene.outside < 1.0 else -np.inf
    if not p.max() < np.inf:                            # +inf on a free cell
        return float("inf")
    pad = np.pad(p, 1, constant_values=outside)
    lost = free & np.isneginf(p)
    if lost.any():
        for nb in (pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]):
            if (lost & np.isfinite(nb)).any():
                return float("inf")                 # w = 0 beside w > 0: not harmonic
    held = free & ~lost
    np.maximum(pad, -1e300, out=pad)                # w = 0 as a finite log far below
    with np.errstate(over="ignore", divide="ignore"):
        edges = []
        for d in (pad[1:, 1:-1] - pad[:-1, 1:-1], pad[1:-1, 1:] - pad[1:-1, :-1]):
            np.clip(d, -EXP_CLIP, EXP_CLIP, out=d)  # w_below / w_above, w_right / w_left
            edges.append(np.exp(d, out=d))          # (one exp per edge; its other way is 1 / it)
        rows, cols = edges
        ratio = rows[1:] + cols[:, 1:]
        ratio += 1.0 / rows[:-1]
        ratio += 1.0 / cols[:, :-1]
    ratio *= -0.25
    ratio += 1.0
    np.abs(ratio, out=ratio)
    ratio *= held                                   # (finite everywhere, by the clip)
    return float(ratio.max())


def half_sweep_parity(kind):
    """Which cells a half-sweep iterates on (:mod:`.halfsweep`): those whose ``row + col``
    has this parity -- 0 (even), unless every goal cell's is odd, so that the goal is always
    among them."""
    goal = np.argwhere(np.asarray(kind) == 2)
    return 1 if len(goal) and (goal.sum(axis=1) % 2 == 1).all() else 0


def _stencil_residual(scene, u, mean):
    """The largest ``|u - mean(cross, diagonal)|`` over the free cells of the temperature
    ``u``, ``cross`` and ``diagonal`` each cell's sums of its four neighbours and of its four
    diagonal ones (fixed cells and the outside at their temperatures); ``inf`` where a free
    cell is not finite."""
    free = scene.kind == 0
    if not free.any():
        return 0.0
    f = np.where(free, np.asarray(u, dtype=np.float64), scene.values)
    if not np.isfinite(f[free]).all():
        return float("inf")
    p = np.pad(f, 1, constant_values=scene.outside)
    cross = p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:]
    diagonal = p[:-2, :-2] + p[:-2, 2:] + p[2:, :-2] + p[2:, 2:]
    return float(np.abs(f - mean(cross, diagonal))[free].max())


def half_sweep_cells(kind):
    """The cells a half-sweep iterates on: ``row + col`` of :func:`half_sweep_parity`."""
    h, w = np.shape(kind)
    return np.add.outer(np.arange(h), np.arange(w)) % 2 == half_sweep_parity(kind)


def half_sweep_residual(scene, u):
    """The largest residual of the temperature ``u`` in the half-sweep's own system
    (:mod:`.halfsweep`): at the free cells of the half-sweep's parity
    (:func:`half_sweep_parity`), from the mean of their four diagonal neighbours; at the
    other free cells, from the mean of their four neighbours."""
    half = half_sweep_cells(scene.kind)
    return _stencil_residual(scene, u, lambda cross, diagonal:
                             np.where(half, diagonal, cross) / 4.0)


def nine_point_residual(scene, u):
    """The largest residual of the temperature ``u`` in the nine-point system
    (:mod:`.ninepoint`): each free cell against ``(4 (N + S + E + W) + NE + NW + SE + SW) /
    20``, fixed cells and the outside at their temperatures."""
    return _stencil_residual(scene, u, lambda cross, diagonal: (4.0 * cross + diagonal) / 20.0)


def bound(iterative, tol, precision):
    """The largest residual a converged solve may leave: ``SWEEP_FACTOR * tol`` plus
    rounding after iterations (whatever their criterion), rounding alone for an exact
    solve."""
    exact = EXACT_RESIDUAL[precision]
    return exact if not iterative else SWEEP_FACTOR * tol + exact


def verify(scene, result, limit, criterion, system="five-point"):
    """``result``'s residual in its ``system`` (see :func:`residual`, absolute for the
    absolute criteria; :func:`half_sweep_residual`, :func:`nine_point_residual`); an
    :class:`LbbcError` when ``result`` says it converged and the residual exceeds
    ``limit``."""
    if system == "half-sweep":
        r = half_sweep_residual(scene, result.u)
    elif system == "nine-point":
        r = nine_point_residual(scene, result.u)
    else:
        r = residual(scene, result.u, result.representation,
                     absolute=criterion in ("max change", "residual"), precision=result.precision)
    if result.converged and not r <= limit:
        what = "values that are not finite" if not np.isfinite(r) else f"residual {r:.3g}"
        raise LbbcError(f"{scene.name or 'scene'}: solve: the {result.method} method on "
                        f"{result.arch}/{result.precision} stopped as converged, but its "
                        f"{result.representation} field has {what} (at most {limit:.3g} "
                        "expected); the field is wrong, not reported")
    return r
