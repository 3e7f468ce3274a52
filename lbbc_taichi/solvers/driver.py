"""The iteration driver: launches sweeps and reads convergence back.

Python decides when to stop; the kernels do every cell.  The device stops the
run itself after the first iteration below ``tol`` (see ``kernels.sweep``), so
reading back every ``CHECK`` iterations costs no extra iterations and the count
stays exact.
"""

import time

import numpy as np
import taichi as ti

from .. import backend
from . import kernels
from .grid import tile
from .stencil import CODES, block_table

#: Iterations between read-backs of the convergence state; the history buffer holds as many.
#: A serial sweep runs them in one launch; a parallel one in launches of
#: ``kernels.PARALLEL_UNROLL``.
CHECK = 32


def start_values(grid, representation):
    """The start array (``grid``'s layout) in ``representation``: fixed cells ``1 - u`` for
    the complement; free cells start at 0."""
    if representation == "temperature":
        return grid.values
    w = 1.0 - grid.values
    w[grid.free] = 0.0
    return w


def run(scene, method, omega, tol, max_iter, initial=None, progress=None,
        representation="temperature", absolute=False, grid=None):
    """Sweep ``scene`` with ``method`` at a fixed ``omega`` in ``representation``.

    ``representation`` is ``"temperature"`` or ``"complement"`` (the log field has its own
    sweeps, :mod:`.ordered`); ``absolute`` measures a complement's change absolutely (as for
    the temperature);
    ``grid`` is the scene tiled for the method's unit (:func:`.grid.tile`), if at hand.
    Returns ``(field, history, converged, compile_seconds)``: the H x W float64
    field (in the representation) and the largest change of every iteration run.
    """
    arch, precision = backend.require()
    fdt = ti.f64 if precision == "f64" else ti.f32
    npdt = np.float64 if precision == "f64" else np.float32
    bh, bw = method.unit
    grid = tile(scene, bh, bw) if grid is None else grid
    start = start_values(grid, representation)
    if initial is not None:
        inner = grid.unpack(start)
        inner[scene.free] = np.asarray(initial, dtype=np.float64)[scene.free]
        start = grid.pack(inner, start)
    vector = ti.types.vector(bh * bw, fdt)
    u = backend.to_device(np.asarray(start, dtype=npdt), vector)
    v = backend.to_device(start.astype(npdt), vector) if method.jacobi else u
    tab = backend.to_device(block_table(bh, bw).astype(npdt), fdt)
    rep = CODES["temperature" if absolute and representation == "complement" else representation]
    pat = backend.to_device(grid.pattern, ti.u8)
    hmax = ti.ndarray(fdt, shape=CHECK)
    state = ti.ndarray(ti.i32, shape=2)
    serial, segments = kernels.loop_form(arch, grid)

    per_launch = CHECK if serial else kernels.PARALLEL_UNROLL

    arrays = kernels.SweepArrays(u=u, v=v, tab=tab, pat=pat, hmax=hmax, state=state)
    form = kernels.SweepForm(segments, bh, bw, method.jacobi, serial, rep)

    def launch(it0, chunk_start, it_end):
        kernels.sweep(arrays, it0, it_end, it0 - chunk_start, omega, tol, per_launch, form)

    t0 = time.perf_counter()
    state.from_numpy(np.array([1, 0], dtype=np.int32))     # done: compiles, changes nothing
    launch(0, 0, 0)
    ti.sync()
    compile_seconds = time.perf_counter() - t0
    state.from_numpy(np.array([0, 0], dtype=np.int32))

    history, done, it = [], False, 0
    while it < max_iter and not done:
        stop = min(it + CHECK, max_iter)
        for it0 in range(it, stop, per_launch):
            launch(it0, it, stop)
        st = state.to_numpy()
        done = bool(st[0])
        end = int(st[1]) if done else stop
        history.extend(hmax.to_numpy()[:end - it].astype(np.float64))
        it = end
        if progress is not None:
            progress(it, history[-1] if history else float("nan"))
    final = v if (method.jacobi and it % 2 == 1) else u
    field = np.ascontiguousarray(grid.unpack(final.to_numpy()), dtype=np.float64)
    return field, np.asarray(history, dtype=np.float64), done, compile_seconds
