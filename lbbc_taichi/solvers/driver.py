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
from .grid import pad
from .stencil import block_table

#: Iterations per kernel launch (unrolled in the kernel; even, for Jacobi).
UNROLL = 4
#: Iterations between read-backs of the convergence state; the history buffer holds as many.
CHECK = 32


def run(scene, method, omega, tol, max_iter, initial=None, progress=None):
    """Sweep ``scene`` with ``method`` at a fixed ``omega``.

    Returns ``(field, history, converged, compile_seconds)``: the H x W float64
    field and the largest change of every iteration run.
    """
    arch, precision = backend.require()
    fdt = ti.f64 if precision == "f64" else ti.f32
    npdt = np.float64 if precision == "f64" else np.float32
    bh, bw = method.unit
    grid = pad(scene, bh, bw, initial)
    u = backend.to_device(grid.u.astype(npdt), fdt)
    v = backend.to_device(grid.u.astype(npdt), fdt) if method.jacobi else u
    tab = backend.to_device(block_table(bh, bw).astype(npdt), fdt)
    pat = backend.to_device(grid.pattern, ti.u8)
    hmax = ti.ndarray(fdt, shape=CHECK)
    state = ti.ndarray(ti.i32, shape=2)
    serial = kernels.serial_sweeps(arch, grid.u.size)

    def launch(it0, chunk_start, it_end):
        kernels.sweep(u, v, tab, pat, hmax, state, it0, it_end, it0 - chunk_start, omega, tol,
                      bh, bw, UNROLL, method.jacobi, serial)

    t0 = time.perf_counter()
    state.from_numpy(np.array([1, 0], dtype=np.int32))     # done: compiles, changes nothing
    launch(0, 0, 0)
    ti.sync()
    compile_seconds = time.perf_counter() - t0
    state.from_numpy(np.array([0, 0], dtype=np.int32))

    history, done, it = [], False, 0
    while it < max_iter and not done:
        stop = min(it + CHECK, max_iter)
        for it0 in range(it, stop, UNROLL):
            launch(it0, it, stop)
        st = state.to_numpy()
        done = bool(st[0])
        end = int(st[1]) if done else stop
        history.extend(hmax.to_numpy()[:end - it].astype(np.float64))
        it = end
        if progress is not None:
            progress(it, history[-1] if history else float("nan"))
    final = v if (method.jacobi and it % 2 == 1) else u
    field = np.ascontiguousarray(grid.crop(final.to_numpy()), dtype=np.float64)
    return field, np.asarray(history, dtype=np.float64), done, compile_seconds
