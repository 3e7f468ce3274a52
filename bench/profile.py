"""Where a solve's time goes, per method: sweeps, kernel launches, read-backs, the omega estimate.

    python bench/profile.py [--sizes 128 512] [--repeats 3] [--out bench/results]

For each method on ``scenes/peers.toml`` at omega 1.9 (auto omega's estimate timed
apart): ``solve`` is ``SolveResult.seconds`` for 400 iterations; ``sweeps`` the
same 400 iterations launched back to back with no read-back; ``launch`` the cost of
that many launches of a kernel that does nothing (``sweep`` with ``done`` set);
``rest`` what remains of ``solve``: padding, copies to and from the device, read-backs.  Also the cost of one parallel loop against
a serialized one, the reason sweeps on small CPU grids are serialized.  Medians of
``--repeats``.  Writes profile.md.
"""

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
import taichi as ti

import lbbc_taichi as lt
from lbbc_taichi.files import write_text
from lbbc_taichi.solvers import driver, get_method, jacobi_radius, kernels
from lbbc_taichi.solvers.registry import METHODS as REGISTRY

#: The relaxations (the paper's five), which the sweep driver runs.
METHODS = [n for n, m in REGISTRY.items() if m.solver is None]
from lbbc_taichi.solvers.grid import tile
from lbbc_taichi.solvers.stencil import block_table

ROOT = Path(__file__).resolve().parent.parent
ITERS = 400


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ti.sync()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def sweeps_only(scene, m, done, repeats, serial=None):
    """Seconds for ITERS iterations (``done``: as many launches that return at once);
    ``serial`` forces the loop form (default: the driver's choice)."""
    bh, bw = m.unit
    grid = tile(scene, bh, bw)
    vector = ti.types.vector(bh * bw, ti.f64)
    u = lt.backend.to_device(grid.values, vector)
    v = lt.backend.to_device(grid.values, vector) if m.jacobi else u
    tab = lt.backend.to_device(block_table(bh, bw), ti.f64)
    pat = lt.backend.to_device(grid.pattern, ti.u8)
    hmax = ti.ndarray(ti.f64, shape=driver.CHECK)
    state = ti.ndarray(ti.i32, shape=2)
    if serial is None:
        serial, segments = kernels.loop_form("cpu", grid)
    else:
        segments = kernels.segments_per_row("cpu", *grid.pattern.shape[1:], serial)

    def go():
        state.from_numpy(np.array([int(done), 0], dtype=np.int32))
        per_launch = driver.CHECK if serial else kernels.PARALLEL_UNROLL
        for it0 in range(0, ITERS, per_launch):
            kernels.sweep(u, v, tab, pat, hmax, state, it0, ITERS, it0 % driver.CHECK, 1.9, 0.0,
                          per_launch, segments, bh, bw, m.jacobi, serial, 0)
    go()
    return median_time(go, repeats)


@ti.kernel
def _two_loops(a: ti.types.ndarray(ndim=1)):
    for i in range(a.shape[0]):
        a[i] += 1.0
    for i in range(a.shape[0]):
        a[i] += 1.0


@ti.kernel
def _two_serial_loops(a: ti.types.ndarray(ndim=1)):
    ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] += 1.0
    ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] += 1.0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 512])
    ap.add_argument("--parallel-sizes", type=int, nargs="+", default=[512, 1024, 2048])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    arr = ti.ndarray(ti.f64, shape=2048)      # 2048 iterations: Taichi gives them 2 threads
    loops = {}
    for name, k in (("two parallel loops", _two_loops), ("two serialized loops", _two_serial_loops)):
        k(arr)
        loops[name] = median_time(lambda k=k: [k(arr) for _ in range(1000)], a.repeats) / 1000
    lines = ["# Where the time goes (cpu, float64)", "",
             f"Command: `python bench/profile.py --sizes {' '.join(map(str, a.sizes))} "
             f"--parallel-sizes {' '.join(map(str, a.parallel_sizes))} "
             f"--repeats {a.repeats}`. Scene peers, omega 1.9, {ITERS} iterations; "
             "milliseconds per iteration (median).", "",
             "| size | method | solve | sweeps | launches | rest | Mcell-updates/s (sweeps) "
             "| auto-omega estimate, ms total |", "|---|---|---|---|---|---|---|---|"]
    for n in a.sizes:
        scene = lt.load_scene(ROOT / "scenes" / "peers.toml", size=n)
        cells = int(np.count_nonzero(scene.free))
        for name in METHODS:                       # the relaxations, on the temperature
            m = get_method(name)
            w = 1.9 if m.relaxed else None
            lt.solve(scene, name, omega=w, max_iter=8, representation="temperature")
            solve = statistics.median(lt.solve(scene, name, omega=w, max_iter=ITERS, tol=1e-300,
                                               representation="temperature").seconds
                                      for _ in range(a.repeats))
            sweeps = sweeps_only(scene, m, False, a.repeats)
            launch = sweeps_only(scene, m, True, a.repeats)
            est = (statistics.median(jacobi_radius(scene, m).seconds for _ in range(a.repeats))
                   if m.relaxed else float("nan"))
            ms = 1e3 / ITERS
            lines.append(f"| {n} | {name} | {solve * ms:.3f} | {(sweeps - launch) * ms:.3f} | "
                         f"{launch * ms:.3f} | {max(solve - sweeps, 0.0) * ms:.3f} | "
                         f"{cells * ITERS / max(sweeps - launch, 1e-12) / 1e6:.0f} | "
                         f"{est * 1e3:.1f} |")
            print(lines[-1])
    lines += ["", "4EGSOR sweeps, one thread against the parallel loops (row segments, "
              f"{os.cpu_count()} threads), milliseconds per iteration:", "",
              "| size | serial | parallel | serial / parallel |", "|---|---|---|---|"]
    m = get_method("4egsor")
    for n in a.parallel_sizes:
        scene = lt.load_scene(ROOT / "scenes" / "peers.toml", size=n)
        one, par = (1e3 / ITERS * (sweeps_only(scene, m, False, a.repeats, serial)
                                   - sweeps_only(scene, m, True, a.repeats, serial))
                    for serial in (True, False))
        lines.append(f"| {n} | {one:.3f} | {par:.3f} | {one / par:.2f} |")
        print(lines[-1])
    lines += ["", "A kernel of two 2048-iteration loops that add 1 to an array: "
              + "; ".join(f"{k} {v * 1e6:.0f} us" for k, v in loops.items())
              + ". Taichi's CPU backend starts each parallel loop on its thread pool; that "
                "costs more than a pass over a small grid, so sweeps of grids under "
                f"{kernels.SERIAL_CELLS:,} cells run serialized on this machine."]
    write_text(Path(a.out) / "profile.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
