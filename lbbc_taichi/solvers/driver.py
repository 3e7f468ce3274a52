"""The iteration driver: launches sweeps, reads convergence back, adapts omega.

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
from .omega import AdaptiveOmega
from .result import SolveResult
from .stencil import block_table

#: Iterations per kernel launch (unrolled in the kernel; even, for Jacobi).
UNROLL = 4
#: Iterations between read-backs of the convergence state and the history
#: (``ADAPT_CHECK`` while omega adapts); the history buffer holds ``CHECK``.
CHECK = 32
ADAPT_CHECK = 8


def run(scene, method, omega, tol, max_iter, initial=None, progress=None):
    """Solve ``scene`` with ``method``; ``omega`` is a float or an :class:`AdaptiveOmega`."""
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
    hsq = ti.ndarray(fdt, shape=CHECK)
    state = ti.ndarray(ti.i32, shape=2)
    adaptive = omega if isinstance(omega, AdaptiveOmega) else None

    it_start = [0]

    def launch(it0, it_end, w):
        kernels.sweep(u, v, tab, pat, hmax, hsq, state, it0, it_end, it0 - it_start[0], w, tol,
                      bh, bw, UNROLL, method.jacobi)

    t0 = time.perf_counter()
    state.from_numpy(np.array([1, 0], dtype=np.int32))     # done: compiles, changes nothing
    launch(0, 0, 1.0)
    ti.sync()
    compile_seconds = time.perf_counter() - t0
    state.from_numpy(np.array([0, 0], dtype=np.int32))

    maxes, sqs, omegas = [], [], []
    done, it = False, 0
    t0 = time.perf_counter()
    while it < max_iter and not done:
        w = adaptive.omega if adaptive else omega
        step = ADAPT_CHECK if adaptive and not adaptive.frozen else CHECK
        stop = min(it + step, max_iter)
        it_start[0] = it
        for it0 in range(it, stop, UNROLL):
            launch(it0, stop, w)
        st = state.to_numpy()
        done = bool(st[0])
        end = int(st[1]) if done else stop
        n = end - it
        maxes.extend(hmax.to_numpy()[:n].astype(np.float64))
        sqs.extend(hsq.to_numpy()[:n].astype(np.float64))
        omegas.extend([w] * n)
        it = end
        if adaptive and not done:
            adaptive.observe(sqs, omegas)
        if progress is not None:
            progress(it, maxes[-1] if maxes else float("nan"))
    final = v if (method.jacobi and it % 2 == 1) else u
    field = grid.crop(final.to_numpy()).astype(np.float64)
    seconds = time.perf_counter() - t0
    history = np.asarray(maxes, dtype=np.float64)
    return SolveResult(
        u=np.ascontiguousarray(field), iterations=it, converged=done,
        max_change=float(history[-1]) if it else float("nan"),
        omega=float(omegas[-1]) if omegas else float(adaptive.omega if adaptive else omega),
        method=method.name, arch=arch, precision=precision, seconds=seconds,
        compile_seconds=compile_seconds, history=history,
        omegas=np.asarray(omegas, dtype=np.float64), tol=float(tol),
        free_cells=int(np.count_nonzero(scene.free)))
