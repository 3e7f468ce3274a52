"""The direct method's triangular solves on Vulkan: one thread per goal over every row (the
layout before the level schedule) against the level schedule, round-robin, each checked
against the CPU's field.

    python bench/vulkan_direct.py [--repeats 3] [--goals 1 16] [--out bench/results]

Per map and goal count: median seconds of the two substitutions (the factorization is
shared and not timed), the share of free cells whose value is finite and the largest
|log w| error against the CPU.  On lavapipe the serial layout is cut short by its loop
limit (65,535 passes per invocation), which the error column shows.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.files import write_text  # noqa: E402
from lbbc_taichi.solvers import direct  # noqa: E402

MAPS = ["maze-128-128-10", "maze512-1-1", "random512-20-0"]


def goals_of(scene, count):
    free = np.argwhere(scene.kind == 0)
    return [tuple(free[k]) for k in np.linspace(0, len(free) - 1, count).astype(int)]


def reference(scene, goals):
    lt.init("cpu")
    f = direct.Factor(scene.kind != 1)
    rhs = np.zeros((len(goals), f.n))
    rhs[np.arange(len(goals)), [f.index[g] for g in goals]] = 1.0
    return f.solve(rhs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--goals", type=int, nargs="+", default=[1, 16])
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args()
    rows = []
    for name in MAPS:
        scene = lt.load_scene(ROOT / "tests" / "data" / "movingai" / f"{name}.map")
        for count in a.goals:
            goals = goals_of(scene, count)
            ref = reference(scene, goals)
            lt.init("vulkan")
            f = direct.Factor(scene.kind != 1)
            rhs = np.zeros((count, f.n))
            rhs[np.arange(count), [f.index[g] for g in goals]] = 1.0
            times, out = {"serial": [], "levels": []}, {}
            for _ in range(a.repeats):
                for layout in ("serial", "levels"):          # round-robin
                    f.serial = layout == "serial"
                    t0 = time.perf_counter()
                    out[layout] = f.solve(rhs)
                    times[layout].append(time.perf_counter() - t0 - f.compile_seconds)
            for layout in ("serial", "levels"):
                got = out[layout]
                fin = np.isfinite(got)
                err = np.abs(np.where(fin, got, 0.0) - ref).max() if fin.all() else float("inf")
                rows.append({"map": name, "goals": count, "layout": layout,
                             "seconds": statistics.median(times[layout]),
                             "finite_percent": 100.0 * fin.mean(), "max_log_error": err,
                             "levels": f.depth + 1, "launches": sum(len(s) for _, s in f.schedule)})
                print(rows[-1], flush=True)
    lines = ["# The direct method on Vulkan: serial rows against the level schedule", "",
             f"`python bench/vulkan_direct.py --repeats {a.repeats} --goals "
             f"{' '.join(map(str, a.goals))}`; Vulkan is Mesa's lavapipe on this 2-core VM (no "
             "GPU). Median seconds of the two triangular solves (factorization shared, not timed), "
             "round-robin; errors against the CPU's field.", "",
             "| map | goals | layout | seconds | finite % | max \\|log w\\| error | levels | launches |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['goals']} | {r['layout']} | {r['seconds']:.3f} | "
                     f"{r['finite_percent']:.2f} | {r['max_log_error']:.2g} | {r['levels']} | "
                     f"{r['launches'] if r['layout'] == 'levels' else 1} |")
    write_text(Path(a.out) / "vulkan-direct.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
