"""The log field: ``w = 1 - u`` in scaled storage, swept outward from the goal and back.

Storage.  Each cell keeps ``w`` as a float mantissa and an integer exponent
(``w = m 2^e``, :func:`.stencil.scaled_update`), so ``w`` never underflows and no exp
or log runs in a sweep; the host hands back ``log w``.

Order.  The units are numbered by their distance from the goal in the graph of
coupled units (breadth first, :func:`unit_order`).  Even iterations sweep them in
that order, odd ones in reverse: a symmetric block Gauss-Seidel.  A sweep outward
carries the goal's value to every connected unit at once, where a red-black sweep
moves it one unit per half sweep (a 512^2 maze needs thousands of red-black sweeps
before its far cells are reached at all).

Exactness.  Every update is the exact solve of a unit (omega 1), a combination of
non-negative values with non-negative weights, so nothing cancels: each value keeps
its relative precision however small it is.  From the cold start (free cells 0, a
subsolution) the iterates rise monotonically to ``w`` and stay subsolutions: each
free cell is at most the mean of its four neighbours.  A positive subsolution has no
local maximum off the goal -- a cell at least as large as all its neighbours would
equal them all, and walls are 0 -- so once the first sweep has reached every
connected cell, plain descent on ``-log w`` gets home from all of them.

Stopping.  Every ``CHECK`` sweeps the host reads each field's largest relative change per
sweep and stops a field once the error they leave is below ``tol``
(:func:`.result.estimated_error`: the last change ``c`` and the rate ``rho`` it falls at,
``c rho / (1 - rho)``), the ``estimated error`` criterion: a small change alone is no
small error where the iteration converges slowly (an open 128^2 room stopped on a change of
1e-6 with an error of 6e-4).

On the CPU a field's sweeps run on one thread, serially; the fields of a batch
(:func:`solve_batch`) run side by side, one per thread.  Other archs sweep the same
units in red-black order, each colour one parallel loop.
"""

import time

import numpy as np
import taichi as ti

from .. import backend
from ..backend import THREAD_STRIDE
from ..scene import GOAL
from . import scaled
from .grid import tile
from .registry import Method, register
from .result import SolveResult, estimated_error
from .stencil import FULL, Unit, block_table, place, scaled_update

#: Iterations per launch between read-backs, after each of which the host stops the fields
#: whose estimated error is below tol (the kernels skip a stopped field).
CHECK = 32
#: Bytes a field of a batch costs per cell (storage, order, host copies, the result).
BYTES_PER_CELL = 64
#: Units along each side of a grid whose positions ``unit_order`` can encode.
MAX_UNITS = (1 << 15) - 1

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)
nd3 = ti.types.ndarray(ndim=3)


def unit_order(grid, kind):
    """The units of ``grid`` (a :class:`.grid.UnitGrid`) that the goal reaches, nearest
    first: breadth first over units coupled through a pair of free cells, from the units
    holding a free cell next to a goal cell.  Returns int32 codes ``c << 30 | I << 15 | t``
    of positions ``[c, I, t]`` (a unit grid up to 32767 x 32767, :data:`MAX_UNITS`);
    units the goal cannot reach are left out (their ``w`` is 0).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    bh, bw = grid.unit
    h, w = grid.shape
    two, hu, t_units, _ = grid.values.shape
    wu = 2 * t_units
    free = np.zeros((hu * bh, wu * bw), dtype=bool)
    free[bh:bh + h, bw:bw + w] = kind == 0
    goal = np.zeros((hu * bh + 2, wu * bw + 2), dtype=bool)
    goal[1 + bh:1 + bh + h, 1 + bw:1 + bw + w] = kind == GOAL
    by_goal = free & (goal[:-2, 1:-1] | goal[2:, 1:-1] | goal[1:-1, :-2] | goal[1:-1, 2:])
    cells = free.reshape(hu, bh, wu, bw)
    right = (cells[:, :, :-1, bw - 1] & cells[:, :, 1:, 0]).any(axis=1)
    down = (cells[:-1, bh - 1, :, :] & cells[1:, 0, :, :]).any(axis=-1)
    source = by_goal.reshape(hu, bh, wu, bw).any(axis=(1, 3))
    index = np.arange(hu * wu).reshape(hu, wu)
    root = hu * wu
    rows = np.concatenate([index[:, :-1][right], index[:-1, :][down],
                           np.full(np.count_nonzero(source), root)])
    cols = np.concatenate([index[:, 1:][right], index[1:, :][down], index[source]])
    graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)),
                       shape=(root + 1, root + 1)).tocsr()
    units = breadth_first_order(graph, root, directed=False, return_predecessors=False)[1:]
    i, j = np.divmod(units, wu)
    return ((i + j) % 2 << 30 | i << 15 | j // 2).astype(np.int32)


def scaled_start(grid, initial=None):
    """``(mantissas, exponents)`` of the start, per cell in ``grid``'s layout: fixed cells at
    ``w = 1 - u`` (exactly), free cells at 0 or, given ``initial`` (``log w``, H x W), at
    ``exp(initial)``."""
    mant, exps = scaled.from_float(np.where(grid.free, 0.0, 1.0 - grid.values))
    if initial is not None:
        log2w = grid.pack(np.asarray(initial, dtype=np.float64) / np.log(2.0), np.zeros(mant.shape))
        given = grid.free & np.isfinite(log2w)
        top = np.floor(np.where(given, log2w, 0.0))
        mant = np.where(given, np.exp2(np.where(given, log2w, 0.0) - top), mant)
        exps = np.where(given, top, exps).astype(np.int32)
    return mant, exps


@ti.func
def _unit(m: ti.template(), ex: ti.template(), tab: ti.template(), pat: ti.template(), base,
          colour, I, t, bh: ti.template(), bw: ti.template(), f64: ti.template()):
    """Solve one unit of a field (``base`` its first colour), full or partial; its largest
    relative change."""
    s = (I + colour) % 2
    p = ti.cast(pat[base + colour, I, t], ti.i32)
    big = 0.0
    at = place(base, colour, I, t, s)
    if p == ti.static(FULL[bh * bw]):
        big = scaled_update(m, ex, tab, p, at, ti.static(Unit(bh, bw, True, True, f64)))
    elif p != 0:
        big = scaled_update(m, ex, tab, p, at, ti.static(Unit(bh, bw, False, True, f64)))
    return big


# arguments: launched every chunk of iterations; an argpack costs a CPU launch more than
# plain arguments (bench/results/argpack-cpu.md).
@ti.kernel
def _ordered(m: nd3, ex: nd3, tab: nd3, pat: nd3, order: nd2, count: nd1, hmax: nd2,
             state: nd2, it0: ti.i32, it_end: ti.i32, j0: ti.i32, n: ti.i32,
             bh: ti.template(), bw: ti.template(), f64: ti.template()):
    """Iterations ``it0 .. it0+n-1`` (those below ``it_end``) of every field not yet done,
    each field serially on its own thread: units in ``order[b]`` on even iterations, in
    reverse on odd ones; each iteration's largest change in ``hmax[b, j0 + step]``."""
    for q in range(order.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            b = q // THREAD_STRIDE
            units = count[b]
            for step in range(n):
                it = it0 + step
                if state[b, 0] == 0 and it < it_end:
                    big = 0.0
                    for k in range(units):
                        code = order[b, ti.select(it % 2 == 0, k, units - 1 - k)]
                        t = code & 0x7FFF
                        I = (code >> 15) & 0x7FFF
                        colour = code >> 30
                        big = ti.max(big, _unit(m, ex, tab, pat, 2 * b, colour, I, t, bh, bw, f64))
                    hmax[b, j0 + step] = big


# arguments: launched every iteration (bench/results/argpack-cpu.md: an argpack costs a
# CPU launch more).
@ti.kernel
def _red_black(m: nd3, ex: nd3, tab: nd3, pat: nd3, hmax: nd2, state: nd2, j: ti.i32,
               bh: ti.template(), bw: ti.template(), f64: ti.template()):
    """Iteration ``it`` of every field not yet done in red-black order (the parallel archs):
    each colour one parallel loop over the unit rows of every field."""
    batch, hu, t_units = hmax.shape[0], pat.shape[1], pat.shape[2]    # (no // on SPIR-V)
    for b in range(batch):
        if state[b, 0] == 0:
            hmax[b, j] = 0.0
    for colour in ti.static(range(2)):
        for b, I in ti.ndrange(batch, (1, hu - 1)):
            if state[b, 0] == 0:
                big = 0.0
                for t in range(t_units):
                    big = ti.max(big, _unit(m, ex, tab, pat, 2 * b, colour, I, t, bh, bw, f64))
                ti.atomic_max(hmax[b, j], big)


def solve_batch(scenes, unit, tol, max_iter, initial=None, progress=None):
    """Solve the log field of each of ``scenes`` (one shape) together.

    Returns a list of ``(log_w, history, converged)`` per scene and the compile seconds.
    """
    arch, precision = backend.require()
    f64 = precision == "f64"
    fdt, npdt = (ti.f64, np.float64) if f64 else (ti.f32, np.float32)
    bh, bw = unit
    grids = [tile(s, bh, bw) for s in scenes]
    orders = [unit_order(g, s.kind) for g, s in zip(grids, scenes)]
    starts = [scaled_start(g, initial) for g in grids]
    batch = len(scenes)
    width = max(1, max(len(o) for o in orders))
    order = np.zeros((batch, width), dtype=np.int32)
    for b, o in enumerate(orders):
        order[b, :len(o)] = o
    vector = ti.types.vector(bh * bw, fdt)
    m = backend.to_device(np.concatenate([st[0] for st in starts]).astype(npdt), vector)
    ex = backend.to_device(np.concatenate([st[1] for st in starts]), ti.types.vector(bh * bw, ti.i32))
    pat = backend.to_device(np.concatenate([g.pattern for g in grids]), ti.u8)
    tab = backend.to_device(block_table(bh, bw).astype(npdt), fdt)
    order_nd = backend.to_device(order, ti.i32)
    count = backend.to_device(np.array([len(o) for o in orders], dtype=np.int32), ti.i32)
    hmax = ti.ndarray(fdt, shape=(batch, CHECK))
    state = ti.ndarray(ti.i32, shape=(batch, 1))             # 1: the field is done
    ordered = arch == "cpu"

    def launch(it, stop):
        if ordered:
            _ordered(m, ex, tab, pat, order_nd, count, hmax, state, it, stop, 0, stop - it,
                     bh, bw, f64)
        else:
            for k in range(it, stop):
                _red_black(m, ex, tab, pat, hmax, state, k - it, bh, bw, f64)

    t0 = time.perf_counter()
    state.from_numpy(np.ones((batch, 1), dtype=np.int32))   # all done: compiles, changes nothing
    launch(0, 1)
    ti.sync()
    compile_seconds = time.perf_counter() - t0
    state.from_numpy(np.zeros((batch, 1), dtype=np.int32))

    histories = [[] for _ in scenes]
    it = 0
    done = np.zeros(batch, dtype=bool)
    while it < max_iter and not done.all():
        stop = min(it + CHECK, max_iter)
        launch(it, stop)
        st, hm = state.to_numpy(), hmax.to_numpy().astype(np.float64)
        for b in np.flatnonzero(~done):              # a field stops once the error its
            histories[b].extend(hm[b, :stop - it])   # change and that change's rate leave
            if estimated_error(histories[b]) < tol:  # is below tol (checked every CHECK)
                st[b, 0] = 1
        state.from_numpy(st)
        done = st[:, 0].astype(bool)
        it = stop
        if progress is not None:
            live = [h[-1] for h, d in zip(histories, done) if h and not d]
            progress(it, max(live) if live else min(h[-1] if h else np.nan for h in histories))
    mant, exps = m.to_numpy().astype(np.float64), ex.to_numpy()
    out = [(np.ascontiguousarray(g.unpack(scaled.to_log(mant[2 * b:2 * b + 2], exps[2 * b:2 * b + 2]))),
            np.asarray(histories[b], dtype=np.float64), bool(done[b]))
           for b, g in enumerate(grids)]
    return out, compile_seconds


def solve_many(scenes, opts):
    """The log fields of ``scenes`` (one shape) as :class:`SolveResult`, in batches of as many
    fields as ``opts.memory`` allows."""
    size = max(1, opts.memory // (scenes[0].kind.size * BYTES_PER_CELL))
    out = []
    for k in range(0, len(scenes), size):
        batch = scenes[k:k + size]
        t0 = time.perf_counter()
        fields, compile_seconds = solve_batch(batch, opts.method.unit, opts.tol, opts.max_iter,
                                              opts.initial, opts.progress)
        seconds = (time.perf_counter() - t0 - compile_seconds) / len(batch)
        out += [SolveResult(
            u=field, iterations=len(history), converged=converged,
            max_change=float(history[-1]) if len(history) else float("nan"), omega=1.0,
            method=opts.method.name, arch=opts.arch, precision=opts.precision, seconds=seconds,
            compile_seconds=compile_seconds, history=history, tol=opts.tol,
            free_cells=int(np.count_nonzero(s.free)), representation="log")
            for s, (field, history, converged) in zip(batch, fields)]
    return out


#: The log field's sweeps, by unit: exact solves of a point, a 1x2 group or 4EG's 2x2 group.
SWEEPS = (("ordered-gs", (1, 1), "points"), ("ordered-eg", (1, 2), "1x2 groups"),
          ("ordered-4eg", (2, 2), "2x2 groups (4EGSOR's unit)"))
for name, unit, what in SWEEPS:
    register(Method(name, unit, relaxed=False, solver=solve_many, representations=("log",),
                    tols={"log": 1e-5}, criteria={"log": "estimated error"},
                    description=f"ordered block Gauss-Seidel of the log field over {what}, in "
                                "goal-distance order forward and back (red-black off the CPU)"))
