"""The headline speeds of one checkout, one line of JSON: for comparing commits.

    python bench/speed.py [--repeats 5] [--checkout DIR]   # DIR: e.g. a git worktree

Measures, on the cpu backend: 4EGSOR with auto omega on ``scenes/peers.toml`` at 512^2
to max change < 1e-10 (solve seconds, its auto-omega estimate apart, milliseconds per
iteration, cell-updates per second, process CPU / wall time, compile seconds of a fresh
process -- warm offline cache after the first run); and 100,000 LBBC agents on fig3b at
256^2 (agent-steps per second).  Medians of ``--repeats``.  Every figure comes from the
public API (``lt.solve``, ``plan``), so the script runs unchanged on older commits.
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def measure(root, repeats):
    sys.path.insert(0, str(root))
    import numpy as np

    import lbbc_taichi as lt
    from lbbc_taichi.agents import plan

    lt.init("cpu")
    scene = lt.load_scene(root / "scenes" / "peers.toml", size=512)
    def paper(s):
        """4EGSOR on the temperature (a checkout from before representations takes no kwarg)."""
        try:
            return lt.solve(s, "4egsor", representation="temperature")
        except TypeError:
            return lt.solve(s, "4egsor")

    first = paper(scene)
    runs = []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        r = paper(scene)
        runs.append((time.perf_counter() - w0, time.process_time() - c0, r))
    runs.sort(key=lambda x: x[2].seconds)
    wall, cpu, r = runs[len(runs) // 2]
    sweeps = r.seconds - r.omega_seconds
    free = int(np.count_nonzero(scene.kind == lt.FREE))
    fig = lt.load_scene(root / "scenes" / "fig3b.toml", size=256)
    u = paper(fig)
    cells = np.argwhere(fig.kind == lt.FREE)
    starts = cells[np.random.default_rng(0).integers(len(cells), size=100_000)]
    plan(fig, u, starts=starts, record_paths=False)
    rates = [plan(fig, u, starts=starts, record_paths=False).agent_steps_per_second
             for _ in range(repeats)]
    return {"solve_s": r.seconds, "omega_s": r.omega_seconds, "iterations": r.iterations,
            "ms_per_iteration": 1e3 * sweeps / r.iterations,
            "mcell_updates_per_s": r.iterations * free / sweeps / 1e6,
            "cpu_per_wall": cpu / wall, "compile_s_first": first.compile_seconds,
            "agent_steps_per_s": statistics.median(rates)}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--checkout", default=str(HERE), help="the checkout to measure")
    a = ap.parse_args(argv)
    print(json.dumps(measure(Path(a.checkout).resolve(), a.repeats)))


if __name__ == "__main__":
    main()
