"""The nine-point Laplacian and its relaxations: ``gs9``, ``sor9``, ``egsor9`` (EGSOR9L) and
``4egsor9`` (4EG9L), the paper's references [20], [22] and [23].

At a free cell the nine-point stencil asks

    u = (4 (N + S + E + W) + (NE + NW + SE + SW)) / 20,

with walls, the goal and the outside at their temperatures, as the five-point one does.  A
unit of ``bh x bw`` cells (1x1 point, 1x2 EG, 2x2 4EG) solves its own free cells' nine-point
equations exactly, the cells around it (and its own fixed cells) on the right-hand side
(:func:`block_table9`: the inverse of each free-cell pattern's matrix), then over-relaxes.

Ordering: red-black does not decouple the nine-point stencil (a diagonal neighbour has the
same colour), so the units are swept in four colours, ``(I mod 2, J mod 2)`` of the unit's
row and column: no two units of one colour touch, even diagonally, so each colour is one
parallel loop, and a sweep is four.  This ordering is not consistently ordered, so Young's
formula for omega is a rule of thumb here: ``omega="auto"`` applies it (:func:`.omega.auto_omega`)
to the nine-point (block) Jacobi spectral radius, estimated from the five-point one
(:func:`estimated_radius9`).

The temperature only; the stopping rule is the paper's (the largest change of a sweep
below ``tol``), and the solve checks the nine-point residual (:func:`.check.nine_point_residual`).
Float64 only.
"""

import functools
import time

import numpy as np
import taichi as ti

from .. import backend
from ..scene.model import FREE
from .kernels import serial_sweeps
from .omega import auto_omega
from .registry import Method, register
from .result import SolveResult

#: The eight neighbours and their weights, in the order every sum takes them.
STENCIL9 = ((-1, 0, 4.0), (1, 0, 4.0), (0, -1, 4.0), (0, 1, 4.0),
            (-1, -1, 1.0), (-1, 1, 1.0), (1, -1, 1.0), (1, 1, 1.0))
#: Sweeps between two read-backs of the largest change.
CHUNK = 16
UNITS = {"gs9": (1, 1), "sor9": (1, 1), "egsor9": (1, 2), "4egsor9": (2, 2)}
#: Each five-point relaxation's nine-point kin (``solve(..., stencil="9")``).
KIN = {"gs": "gs9", "sor": "sor9", "egsor": "egsor9", "4egsor": "4egsor9"}
#: The four colours of units, in the order a sweep takes them.
COLOURS = ((0, 0), (0, 1), (1, 0), (1, 1))


@functools.lru_cache(maxsize=None)
def block_table9(bh, bw):
    """``(2**n, n, n)`` float64: for each pattern ``p`` of free cells of a ``bh x bw`` unit
    (bit ``k`` for cell ``k = a * bw + b``), the inverse of its free cells' nine-point
    matrix (20 on the diagonal, -4 and -1 to the unit's other free cells), zero on fixed
    cells."""
    n = bh * bw
    a = 20.0 * np.eye(n)
    for k in range(n):
        r, c = divmod(k, bw)
        for dr, dc, weight in STENCIL9:
            if 0 <= r + dr < bh and 0 <= c + dc < bw:
                a[k, (r + dr) * bw + c + dc] = -weight
    table = np.zeros((2 ** n, n, n))
    for p in range(1, 2 ** n):
        free = [k for k in range(n) if p >> k & 1]
        table[np.ix_([p], free, free)] = np.linalg.inv(a[np.ix_(free, free)])
    return table


# arguments: launched every iteration, a colour at a time (bench/results/argpack-cpu.md:
# an argpack costs a CPU launch more).
@ti.kernel
def _sweep(u: ti.types.ndarray(ndim=2), kind: ti.types.ndarray(ndim=2),
           table: ti.types.ndarray(ndim=3), change: ti.types.ndarray(ndim=1), it: ti.i32,
           ci: ti.i32, cj: ti.i32, omega: ti.f64, bh: ti.template(), bw: ti.template(),
           serial: ti.template()):
    """One colour ``(ci, cj)`` of units of ``bh x bw``: each unit's free cells solved
    exactly, over-relaxed by ``omega``; the largest change into ``change[it]``; ``serial``:
    on one thread (:func:`.kernels.serial_sweeps`)."""
    n_i, n_j = (u.shape[0] - 2) // bh, (u.shape[1] - 2) // bw
    ti.loop_config(serialize=serial)
    for a, b in ti.ndrange((n_i - ci + 1) // 2, (n_j - cj + 1) // 2):
        r0, c0 = 1 + (2 * a + ci) * bh, 1 + (2 * b + cj) * bw
        p = 0
        for k in ti.static(range(bh * bw)):
            if kind[r0 + k // bw, c0 + k % bw] == 0:
                p |= 1 << k
        if p != 0:
            rhs = ti.Vector([0.0] * (bh * bw), dt=ti.f64)
            for k, d in ti.static(ti.ndrange(bh * bw, 8)):
                r, c, dr, dc, weight = ti.static(k // bw, k % bw, *STENCIL9[d])
                if ti.static(0 <= r + dr < bh and 0 <= c + dc < bw):
                    if (p >> ((r + dr) * bw + c + dc)) & 1 == 0:         # a fixed cell of it
                        rhs[k] += weight * u[r0 + r + dr, c0 + c + dc]
                else:
                    rhs[k] += weight * u[r0 + r + dr, c0 + c + dc]
            for k in ti.static(range(bh * bw)):
                if (p >> k) & 1:
                    x = 0.0
                    for j in ti.static(range(bh * bw)):
                        x += table[p, k, j] * rhs[j]
                    old = u[r0 + k // bw, c0 + k % bw]
                    new = old + omega * (x - old)
                    u[r0 + k // bw, c0 + k % bw] = new
                    ti.atomic_max(change[it], ti.abs(new - old))


def padded(scene, bh, bw):
    """``(u, kind)``: the scene's temperatures and kinds in a frame of one cell (the outside,
    a wall) and rounded up to whole units."""
    h, w = scene.shape
    hp, wp = -(-h // bh) * bh + 2, -(-w // bw) * bw + 2
    u = np.full((hp, wp), scene.outside, dtype=np.float64)
    kind = np.ones((hp, wp), dtype=np.uint8)
    u[1:h + 1, 1:w + 1] = np.where(scene.kind == FREE, 0.0, scene.values)
    kind[1:h + 1, 1:w + 1] = np.where(scene.kind == FREE, 0, 1)
    return u, kind


def sweep_once(u, kind, omega, unit):
    """One sweep (four colours) of the padded ``u`` (:func:`padded`, on the CPU) in place;
    its largest change."""
    change = np.zeros(1)
    for ci, cj in COLOURS:
        _sweep(u, kind, block_table9(*unit), change, 0, ci, cj, float(omega), *unit, False)
    return float(change[0])


#: ``(1 - mu9) / (1 - mu5)`` of a unit's (block) Jacobi radii, to leading order in the cell
#: size: on a smooth mode the nine-point matrix gives ``6 lambda h^2`` and the five-point one
#: ``lambda h^2``, over the row sums of the unit's diagonal block (20, 16, 11 and 4, 3, 2):
#: 6/5, 9/8, 12/11 (measured on five scenes at 128^2: 1.184-1.199, 1.111-1.124, 1.077-1.090).
RADIUS_RATIO = {(1, 1): 6 / 5, (1, 2): 9 / 8, (2, 2): 12 / 11}
#: The five-point method of each unit, whose Lanczos estimate the ratio scales.
FIVE_POINT = {(1, 1): "sor", (1, 2): "egsor", (2, 2): "4egsor"}


def estimated_radius9(scene, unit):
    """The nine-point (block) Jacobi radius for ``unit`` from the five-point one's Lanczos
    estimate (:func:`.spectrum.jacobi_radius`, on the running backend) and
    :data:`RADIUS_RATIO`: what ``omega="auto"`` uses (the tests hold it to a sparse
    eigensolve of the nine-point matrix, which costs a factorization)."""
    from .registry import METHODS
    from .spectrum import jacobi_radius

    mu5 = jacobi_radius(scene, METHODS[FIVE_POINT[unit]]).mu
    return max(0.0, 1.0 - RADIUS_RATIO[unit] * (1.0 - mu5))


def solve_family(scenes, opts):
    """One :class:`SolveResult` per scene: four-colour sweeps of the method's unit."""
    arch, precision = backend.require()
    if precision != "f64":
        from ..errors import LbbcError

        raise LbbcError(f"precision: {opts.method.name} runs in float64; expected precision f64")
    unit = opts.method.unit
    out = []
    for scene in scenes:
        t0 = time.perf_counter()
        radius, omega_seconds = float("nan"), 0.0
        omega = opts.omega
        if not opts.method.relaxed:
            omega = 1.0
        elif omega == "auto":
            radius = estimated_radius9(scene, unit)
            omega = auto_omega(radius)
            omega_seconds = time.perf_counter() - t0
        u_host, kind = padded(scene, *unit)
        if opts.initial is not None:
            h, w = scene.shape
            start = np.asarray(opts.initial, dtype=np.float64)
            u_host[1:h + 1, 1:w + 1] = np.where(scene.kind == FREE, start, u_host[1:h + 1, 1:w + 1])
        u = backend.kernel_array(u_host, np.float64)
        kind_d = backend.kernel_array(kind, np.uint8)
        table = backend.kernel_array(block_table9(*unit), np.float64)
        change = backend.kernel_array(np.zeros(CHUNK), np.float64)
        serial = serial_sweeps(arch, scene.kind.size)
        tc = time.perf_counter()                 # compiles: omega 0 changes nothing
        _sweep(u, kind_d, table, change, 0, 0, 0, 0.0, *unit, serial)
        ti.sync()
        compile_seconds = time.perf_counter() - tc
        history, converged = [], False
        while len(history) < opts.max_iter and not converged:
            if isinstance(change, np.ndarray):
                change[:] = 0.0
            else:
                change.from_numpy(np.zeros(CHUNK))
            steps = min(CHUNK, opts.max_iter - len(history))
            for it in range(steps):
                for ci, cj in COLOURS:
                    _sweep(u, kind_d, table, change, it, ci, cj, float(omega), *unit, serial)
            for c in backend.host(change)[:steps]:
                history.append(float(c))
                if c < opts.tol:
                    converged = True
                    break
            if opts.progress is not None:
                opts.progress(len(history), history[-1])
        h, w = scene.shape
        field = np.array(backend.host(u)[1:h + 1, 1:w + 1])
        field[scene.kind != FREE] = scene.values[scene.kind != FREE]
        out.append(SolveResult(
            u=field, iterations=len(history), converged=converged,
            max_change=history[-1] if history else float("nan"), omega=float(omega),
            method=opts.method.name, arch=arch, precision=precision,
            seconds=time.perf_counter() - t0 - compile_seconds, compile_seconds=compile_seconds,
            history=np.array(history), tol=opts.tol, free_cells=int(np.count_nonzero(scene.free)),
            radius=radius, omega_seconds=omega_seconds, representation="temperature"))
    return out


_NAMES = {"gs9": "four-colour Gauss-Seidel", "sor9": "four-colour SOR",
          "egsor9": "EGSOR9L, 1x2 groups", "4egsor9": "4EG9L, 2x2 groups"}
for _name, _unit in UNITS.items():
    register(Method(_name, _unit, relaxed=_name != "gs9", solver=solve_family,
                    representations=("temperature",), tols={"temperature": 1e-10},
                    criteria={"temperature": "max change"}, system="nine-point",
                    growth=2.0 if _name == "gs9" else 1.5,
                    description=f"nine-point Laplacian: {_NAMES[_name]}, in four colours"))
