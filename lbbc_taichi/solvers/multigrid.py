"""Multigrid with 4EGSOR's block smoother: ``mg`` (V-cycles) and ``mgcg`` (conjugate
gradients preconditioned by one symmetric V-cycle), for the temperature and the complement.

Levels.  Level 0 is the scene in the sweeps' layout (2x2 units, :mod:`.grid`).  Level 1
has one cell per unit, and each coarser level one cell per 2x2 cells: aggregation, with
the coarse operator Galerkin's ``P^T A P`` for ``P`` piecewise constant.  With the
5-point stencil that operator is 5-point again, with integer coefficients: the diagonal
counts the free cells' equations inside an aggregate, a coupling the free-free pairs
across two neighbouring aggregates.  So walls and the goal stay exactly where they are on
every level -- cells couple only through free cells -- with no rediscretisation that a
one-cell wall would slip through.

V-cycle on ``A e = r`` (zero Dirichlet values): pre-smooth (level 0: one red-black
4EG block Gauss-Seidel sweep, colour 0 then 1; coarser levels: point red-black
Gauss-Seidel with the level's coefficients), restrict the residual (its sum over an
aggregate), recurse, add the coarse correction to every free cell of the aggregate,
post-smooth in the reverse colour order.  The cycle is then a symmetric operator, a
preconditioner for CG.  The coarsest level (at most ``COARSEST`` cells a side) is swept
until it stops changing.

Stopping rule: ``max |r| / 4``, the largest change one Jacobi sweep would make at the
current iterate.  The paper's rule bounds the largest change of the last sweep, which
for Gauss-Seidel and SOR is about that (a point's update is its residual over 4, times
omega): both stop when the field no longer moves by ``tol``.  Unlike a small change of a
slowly converging sweep, a small residual also bounds the error: ``|e| <= |A^-1| |r|``.
"""

import time
from dataclasses import replace

import numpy as np
import taichi as ti

from .. import backend
from .driver import start_values
from .grid import tile
from .kernels import serial_sweeps, unit_row
from .registry import Method, register
from .result import SolveResult
from .stencil import FULL, Unit, block_table, place, unit_residual, unit_solve

#: The coarsest level has at most this many cells along a side.
COARSEST = 4
#: Symmetric (lexicographic, forward and back) sweeps of the coarsest level (at most 16 cells).
COARSEST_SWEEPS = 40
#: Sweeps before and after the coarse correction, on every level.
SWEEPS = 2
#: The coarse correction is scaled up: a piecewise-constant prolongation makes it too
#: small for smooth errors (about half), and CG tolerates more of the scaling than plain
#: V-cycles, which diverged at 1.6 (iterations on peers 512^2: mg 483 at 1.0, 91 at 1.4;
#: mgcg 24 at 1.8 with two sweeps).
SCALE = {"mg": 1.4, "mgcg": 1.8}
#: The default tolerance on ``max |r| / 4`` (checked against SuperLU in the tests: 1e-8).
DEFAULT_TOL = 1e-12

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)
nd3 = ti.types.ndarray(ndim=3)


def coarse_levels(grid):
    """``[(d, right, down), ...]``: the Galerkin operator of each level from 1 down, as the
    diagonal and the couplings to the right and the lower neighbour (float64 arrays)."""
    hu, t_units = grid.pattern.shape[1], grid.pattern.shape[2]
    cells = np.zeros((hu * 2, 2 * t_units * 2), dtype=bool)
    cells[2:2 + grid.shape[0], 2:2 + grid.shape[1]] = grid.unpack(grid.free)
    f = cells.reshape(hu, 2, 2 * t_units, 2).astype(np.int64)
    inside = (f[:, 0, :, 0] * f[:, 0, :, 1] + f[:, 1, :, 0] * f[:, 1, :, 1]
              + f[:, 0, :, 0] * f[:, 1, :, 0] + f[:, 0, :, 1] * f[:, 1, :, 1])
    d = 4 * f.sum(axis=(1, 3)) - 2 * inside
    right = np.zeros_like(d)
    right[:, :-1] = (f[:, :, :-1, 1] * f[:, :, 1:, 0]).sum(axis=1)
    down = np.zeros_like(d)
    down[:-1, :] = (f[:-1, 1, :, :] * f[1:, 0, :, :]).sum(axis=-1)
    levels = [(d, right, down)]
    while max(d.shape) > COARSEST:
        h, w = d.shape
        pad = ((0, h % 2), (0, w % 2))
        d4, r4, w4 = (np.pad(a, pad).reshape((h + 1) // 2, 2, (w + 1) // 2, 2) for a in (d, right, down))
        d = d4.sum(axis=(1, 3)) - 2 * r4[:, :, :, 0].sum(axis=1) - 2 * w4[:, 0, :, :].sum(axis=-1)
        right, down = r4[:, :, :, 1].sum(axis=1), w4[:, 1, :, :].sum(axis=-1)
        levels.append((d, right, down))
    return [tuple(a.astype(np.float64) for a in level) for level in levels]


# --- level 0: the units ----------------------------------------------------------------

@ti.kernel
def _fine_smooth(e: nd3, r: nd3, tab: nd3, pat: nd3, reverse: ti.template(), serial: ti.template()):
    """One red-black block Gauss-Seidel sweep of ``A e = r`` (zero on fixed cells)."""
    for step in ti.static(range(2)):
        colour = ti.static(1 - step if reverse else step)
        ti.loop_config(serialize=serial)
        for I in range(1, pat.shape[1] - 1):
            s, lo, hi = unit_row(colour, I, pat.shape[2])
            for t in range(lo, hi):
                p = ti.cast(pat[colour, I, t], ti.i32)
                at = place(0, colour, I, t, s)
                if p == ti.static(FULL[4]):
                    e[colour, I, t] = unit_solve(e, e, tab, p, at, ti.static(Unit(2, 2, True)), 0,
                                                 r[colour, I, t])
                elif p != 0:                              # (zero on its fixed cells)
                    e[colour, I, t] = unit_solve(e, e, tab, p, at, ti.static(Unit(2, 2, False)), 0,
                                                 r[colour, I, t])


@ti.kernel
def _fine_residual(x: nd3, rhs: nd3, pat: nd3, out: nd3, coarse: nd2, sign: float,
                   serial: ti.template()):
    """``out = sign * (rhs + sum of neighbours - 4 x)`` on the free cells, and each unit's sum
    of it into ``coarse`` (level 1's right-hand side)."""
    for colour in ti.static(range(2)):
        ti.loop_config(serialize=serial)
        for I in range(1, pat.shape[1] - 1):
            s, lo, hi = unit_row(colour, I, pat.shape[2])
            for t in range(lo, hi):
                p = ti.cast(pat[colour, I, t], ti.i32)
                res = ti.Vector([0.0] * 4)
                at = place(0, colour, I, t, s)
                if p == ti.static(FULL[4]):
                    res = sign * unit_residual(x, p, at, ti.static(Unit(2, 2, True)),
                                               rhs[colour, I, t])
                elif p != 0:
                    res = sign * unit_residual(x, p, at, ti.static(Unit(2, 2, False)),
                                               rhs[colour, I, t])
                out[colour, I, t] = res
                coarse[I, 2 * t + s] = res.sum()


@ti.kernel
def _fine_prolong(e: nd3, pat: nd3, coarse: nd2, scale: float, serial: ti.template()):
    """Add each unit's coarse correction, times ``scale``, to its free cells."""
    for colour in ti.static(range(2)):
        ti.loop_config(serialize=serial)
        for I in range(1, pat.shape[1] - 1):
            s, lo, hi = unit_row(colour, I, pat.shape[2])
            for t in range(lo, hi):
                p = ti.cast(pat[colour, I, t], ti.i32)
                if p != 0:
                    add = e[colour, I, t]
                    for k in ti.static(range(4)):
                        if (p >> k) & 1:
                            add[k] += scale * coarse[I, 2 * t + s]
                    e[colour, I, t] = add


@ti.kernel
def _zero(y: nd3, coarse: nd2, serial: ti.template()):
    """Zero a level-0 vector and a level's array."""
    ti.loop_config(serialize=serial)
    for c, I in ti.ndrange(2, y.shape[1]):
        for t in range(y.shape[2]):
            y[c, I, t] = ti.Vector([0.0] * 4)
    ti.loop_config(serialize=serial)
    for i in range(coarse.shape[0]):
        for j in range(coarse.shape[1]):
            coarse[i, j] = 0.0


@ti.kernel
def _combine(y: nd3, a: float, x: nd3, b: float, serial: ti.template()):
    """``y = a y + b x``."""
    ti.loop_config(serialize=serial)
    for c, I in ti.ndrange(2, y.shape[1]):
        for t in range(y.shape[2]):
            y[c, I, t] = a * y[c, I, t] + b * x[c, I, t]


@ti.kernel
def _cg_step(x: nd3, r: nd3, p: nd3, q: nd3, alpha: float, out: nd1, serial: ti.template()):
    """``x += alpha p``, ``r -= alpha q``, and ``max |r|`` into ``out[0]``."""
    out[0] = 0.0
    ti.loop_config(serialize=serial)
    for c, I in ti.ndrange(2, x.shape[1]):
        acc = 0.0
        for t in range(x.shape[2]):
            x[c, I, t] += alpha * p[c, I, t]
            r[c, I, t] -= alpha * q[c, I, t]
            acc = ti.max(acc, ti.abs(r[c, I, t]).max())
        ti.atomic_max(out[0], acc)


@ti.kernel
def _reduce(x: nd3, y: nd3, out: nd1, largest: ti.template(), serial: ti.template()):
    """``out[0]``: the dot product of ``x`` and ``y``, or (``largest``) ``max |x|``; a
    row's share is summed locally, one atomic per row."""
    out[0] = 0.0
    ti.loop_config(serialize=serial)
    for c, I in ti.ndrange(2, x.shape[1]):
        acc = 0.0
        for t in range(x.shape[2]):
            if ti.static(largest):
                acc = ti.max(acc, ti.abs(x[c, I, t]).max())
            else:
                acc += x[c, I, t].dot(y[c, I, t])
        if ti.static(largest):
            ti.atomic_max(out[0], acc)
        else:
            out[0] += acc


# --- coarse levels: a 5-point operator with coefficients ---------------------------------

@ti.func
def _near_sum(x: ti.template(), right: ti.template(), down: ti.template(), i, j):
    h, w = x.shape[0], x.shape[1]
    out = 0.0
    if j + 1 < w:
        out += right[i, j] * x[i, j + 1]
    if j > 0:
        out += right[i, j - 1] * x[i, j - 1]
    if i + 1 < h:
        out += down[i, j] * x[i + 1, j]
    if i > 0:
        out += down[i - 1, j] * x[i - 1, j]
    return out


@ti.func
def _relax(x: ti.template(), b: ti.template(), d: ti.template(), right: ti.template(),
           down: ti.template(), i, j):
    if d[i, j] > 0.0:
        x[i, j] = (b[i, j] + _near_sum(x, right, down, i, j)) / d[i, j]


@ti.kernel
def _coarse_smooth(x: nd2, b: nd2, d: nd2, right: nd2, down: nd2, reverse: ti.template(),
                   zero: ti.template(), serial: ti.template()):
    """One red-black point Gauss-Seidel sweep of the level's ``A x = b`` (``zero``: from
    ``x = 0``, set first)."""
    if ti.static(zero):
        ti.loop_config(serialize=serial)
        for i in range(x.shape[0]):
            for j in range(x.shape[1]):
                x[i, j] = 0.0
    for step in ti.static(range(2)):
        colour = ti.static(1 - step if reverse else step)
        ti.loop_config(serialize=serial)
        for i in range(x.shape[0]):
            for q in range((x.shape[1] - (i + colour) % 2 + 1) // 2):
                _relax(x, b, d, right, down, i, 2 * q + (i + colour) % 2)


@ti.kernel
def _coarsest(x: nd2, b: nd2, d: nd2, right: nd2, down: nd2, sweeps: ti.i32):
    """``sweeps`` symmetric Gauss-Seidel sweeps of the coarsest level from ``x = 0``, in one
    serial loop."""
    ti.loop_config(serialize=True)
    for q in range(x.shape[0] * x.shape[1]):
        x[q // x.shape[1], q % x.shape[1]] = 0.0
    ti.loop_config(serialize=True)
    for _ in range(sweeps):
        for q in range(2 * x.shape[0] * x.shape[1]):
            k = q if q < x.shape[0] * x.shape[1] else 2 * x.shape[0] * x.shape[1] - 1 - q
            _relax(x, b, d, right, down, k // x.shape[1], k % x.shape[1])


@ti.kernel
def _coarse_residual(x: nd2, b: nd2, d: nd2, right: nd2, down: nd2, coarse: nd2,
                     serial: ti.template()):
    """The level's residual ``b - A x``, summed over each 2x2 block into ``coarse``."""
    ti.loop_config(serialize=serial)
    for I, J in ti.ndrange(coarse.shape[0], coarse.shape[1]):
        acc = 0.0
        for a, c in ti.static(ti.ndrange(2, 2)):
            i, j = 2 * I + a, 2 * J + c
            if i < x.shape[0] and j < x.shape[1]:
                if d[i, j] > 0.0:
                    acc += b[i, j] - d[i, j] * x[i, j] + _near_sum(x, right, down, i, j)
        coarse[I, J] = acc


@ti.kernel
def _coarse_prolong(x: nd2, d: nd2, coarse: nd2, scale: float, serial: ti.template()):
    ti.loop_config(serialize=serial)
    for i, j in ti.ndrange(x.shape[0], x.shape[1]):
        if d[i, j] > 0.0:
            x[i, j] += scale * coarse[i // 2, j // 2]


class Hierarchy:
    """A scene's levels on the device and the V-cycle over them."""

    def __init__(self, scene, representation, scale, serial=None):
        arch, _ = backend.require()
        fdt, npdt = backend.float_types()                 # the runtime's precision
        self.scale = scale
        self.grid = grid = tile(scene, 2, 2)
        self.serial = serial_sweeps(arch, grid.values.size) if serial is None else serial
        vec = ti.types.vector(4, fdt)
        self.x = backend.to_device(start_values(grid, representation).astype(npdt), vec)
        zeros = np.zeros(grid.values.shape, dtype=npdt)
        self.r, self.e, self.z, self.p, self.q, self.zero = (backend.to_device(zeros, vec) for _ in range(6))
        self.pat = backend.to_device(grid.pattern, ti.u8)
        self.tab = backend.to_device(block_table(2, 2).astype(npdt), fdt)
        self.levels = []
        for d, right, down in coarse_levels(grid):
            arrays = {"d": d, "right": right, "down": down, "x": np.zeros_like(d), "b": np.zeros_like(d)}
            self.levels.append({k: backend.to_device(v.astype(npdt), fdt) for k, v in arrays.items()})
        self.scalar = ti.ndarray(fdt, shape=1)

    def residual(self, x, rhs, out, sign=1.0):
        """``out = sign (rhs + sum - 4 x)`` on level 0 (and its restriction into level 1)."""
        _fine_residual(x, rhs, self.pat, out, self.levels[0]["b"], sign, self.serial)

    def vcycle(self, r, e):
        """``e`` = one symmetric V-cycle for ``A e = r``, from ``e = 0``."""
        _zero(e, self.levels[0]["x"], self.serial)
        for _ in range(SWEEPS):
            _fine_smooth(e, r, self.tab, self.pat, False, self.serial)
        self.residual(e, r, self.q)                      # q: scratch; level 1's b is what counts
        self._coarse(0)
        _fine_prolong(e, self.pat, self.levels[0]["x"], self.scale, self.serial)
        for _ in range(SWEEPS):
            _fine_smooth(e, r, self.tab, self.pat, True, self.serial)

    def _coarse(self, k):
        lv = self.levels[k]
        args = (lv["x"], lv["b"], lv["d"], lv["right"], lv["down"])
        if k == len(self.levels) - 1:
            _coarsest(*args, COARSEST_SWEEPS)
            return
        for sweep in range(SWEEPS):
            _coarse_smooth(*args, False, sweep == 0, self.serial)
        _coarse_residual(*args, self.levels[k + 1]["b"], self.serial)
        self._coarse(k + 1)
        _coarse_prolong(lv["x"], lv["d"], self.levels[k + 1]["x"], self.scale, self.serial)
        for _ in range(SWEEPS):
            _coarse_smooth(*args, True, False, self.serial)

    def dot(self, a, b):
        _reduce(a, b, self.scalar, False, self.serial)
        return float(self.scalar.to_numpy()[0])

    def largest(self, a):
        _reduce(a, a, self.scalar, True, self.serial)
        return float(self.scalar.to_numpy()[0])


def _iterate(h, opts, conjugate):
    """V-cycles or preconditioned CG on the field ``h.x``; the history of ``max |r| / 4``."""
    history = []
    h.residual(h.x, h.zero, h.r)
    change = h.largest(h.r) / 4.0
    if conjugate:
        h.vcycle(h.r, h.z)
        h.p.copy_from(h.z)
        rz = h.dot(h.r, h.z)
    while change >= opts.tol and len(history) < opts.max_iter:
        if conjugate:
            h.residual(h.p, h.zero, h.q, -1.0)           # q = A p (p is zero on fixed cells)
            _cg_step(h.x, h.r, h.p, h.q, rz / h.dot(h.p, h.q), h.scalar, h.serial)
            change = float(h.scalar.to_numpy()[0]) / 4.0
        else:
            h.vcycle(h.r, h.e)
            _combine(h.x, 1.0, h.e, 1.0, h.serial)
            h.residual(h.x, h.zero, h.r)
            change = h.largest(h.r) / 4.0
        history.append(change)
        if opts.progress is not None:
            opts.progress(len(history), change)
        if conjugate and change >= opts.tol:
            h.vcycle(h.r, h.z)
            rz, old = h.dot(h.r, h.z), rz
            _combine(h.p, rz / old, h.z, 1.0, h.serial)
    return np.asarray(history), change < opts.tol


def _compile(opts, conjugate, serial):
    """Compile (or load) every kernel of a solve on a 32^2 room, in the same loop form as
    the solve's; the seconds it took."""
    from ..scene import SceneBuilder

    t0 = time.perf_counter()
    room = SceneBuilder(32).outer_wall().goal((16, 16)).build()
    h = Hierarchy(room, opts.representation, SCALE["mgcg" if conjugate else "mg"], serial)
    _iterate(h, replace(opts, max_iter=1, progress=None), conjugate)
    ti.sync()
    return time.perf_counter() - t0


def solve_family(scenes, opts, conjugate):
    """The ``mg`` or ``mgcg`` results for ``scenes``, one after the other, in the runtime's
    precision; the kernels are compiled first, apart from the solve's time."""
    arch, _ = backend.require()          # one shape: one loop form, compiled once
    serial = serial_sweeps(arch, tile(scenes[0], 2, 2).values.size)
    compile_seconds = _compile(opts, conjugate, serial)
    out = []
    for scene in scenes:
        t0 = time.perf_counter()
        h = Hierarchy(scene, opts.representation, SCALE["mgcg" if conjugate else "mg"])
        if opts.initial is not None:
            inner = h.grid.unpack(start_values(h.grid, opts.representation))
            inner[scene.free] = np.asarray(opts.initial, dtype=np.float64)[scene.free]
            h.x.from_numpy(h.grid.pack(inner, start_values(h.grid, opts.representation)))
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        history, converged = _iterate(h, opts, conjugate)
        field = np.ascontiguousarray(h.grid.unpack(h.x.to_numpy()), dtype=np.float64)
        out.append(SolveResult(
            u=field, iterations=len(history), converged=converged,
            max_change=float(history[-1]) if len(history) else 0.0, omega=float("nan"),
            method="mgcg" if conjugate else "mg", arch=opts.arch, precision=opts.precision,
            seconds=time.perf_counter() - t1 + setup, compile_seconds=compile_seconds,
            history=history,
            tol=opts.tol, free_cells=int(np.count_nonzero(scene.free)),
            representation=opts.representation))
    return out


TOLS = {"temperature": DEFAULT_TOL, "complement": DEFAULT_TOL}
CRITERIA = {"temperature": "residual", "complement": "residual"}
register(Method("mg", unit=(2, 2), relaxed=False, solver=lambda s, o: solve_family(s, o, False),
                tols=TOLS, criteria=CRITERIA, growth=1.0,
                description="multigrid V-cycles, 4EG block smoother, Galerkin aggregation"))
register(Method("mgcg", unit=(2, 2), relaxed=False, solver=lambda s, o: solve_family(s, o, True),
                tols=TOLS, criteria=CRITERIA, growth=1.0,
                description="CG preconditioned by one symmetric multigrid V-cycle"))
