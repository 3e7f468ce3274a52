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
    if np.isnan(f[free]).any():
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
    with np.errstate(divide="ignore"):
        p = f.copy()
        p[~free] = np.log(w_fixed[~free])
        outside = np.log(1.0 - scene.outside) if scene.outside < 1.0 else -np.inf
    if np.isposinf(p[free]).any():
        return float("inf")
    pad = np.pad(p, 1, constant_values=outside)
    lost = free & np.isneginf(p)
    if lost.any():
        for nb in (pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]):
            if (lost & np.isfinite(nb)).any():
                return float("inf")                 # w = 0 beside w > 0: not harmonic
    held = free & ~lost
    if not held.any():
        return 0.0
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        rows = np.exp(pad[1:, 1:-1] - pad[:-1, 1:-1])     # one exp per edge: w_below / w_above
        cols = np.exp(pad[1:-1, 1:] - pad[1:-1, :-1])     # and w_right / w_left; the edge's
        ratio = rows[1:] + cols[:, 1:]                    # other way is 1 / it
        ratio += 1.0 / rows[:-1]
        ratio += 1.0 / cols[:, :-1]
    return float(np.abs(1.0 - 0.25 * ratio[held]).max())


def bound(iterative, tol, precision):
    """The largest residual a converged solve may leave: ``SWEEP_FACTOR * tol`` plus
    rounding after iterations (whatever their criterion), rounding alone for an exact
    solve."""
    exact = EXACT_RESIDUAL[precision]
    return exact if not iterative else SWEEP_FACTOR * tol + exact


def verify(scene, result, limit, criterion):
    """``result``'s residual (see :func:`residual`, absolute for the absolute criteria); an
    :class:`LbbcError` when ``result`` says it converged and the residual exceeds ``limit``."""
    r = residual(scene, result.u, result.representation,
                 absolute=criterion in ("max change", "residual"), precision=result.precision)
    if result.converged and not r <= limit:
        what = "values that are not finite" if not np.isfinite(r) else f"residual {r:.3g}"
        raise LbbcError(f"{scene.name or 'scene'}: solve: the {result.method} method on "
                        f"{result.arch}/{result.precision} stopped as converged, but its "
                        f"{result.representation} field has {what} (at most {limit:.3g} "
                        "expected); the field is wrong, not reported")
    return r
