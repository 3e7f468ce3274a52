"""Agent-steps per second for 1, 1,000 and 100,000 LBBC agents on one field.

    python bench/agents.py [--scene fig3b] [--size 256] [--repeats 3] [--out bench/results]

Starts are random free cells; paths are recorded up to 1,000 agents.  Seconds are the
stepping (``PlanResult.seconds``), median of ``--repeats``.  Writes agents.md.
"""

import argparse
import resource
import statistics
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.agents import plan
from lbbc_taichi.files import write_text


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="fig3b")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 1000, 100000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    scene = lt.load_scene(Path(__file__).parent.parent / "scenes" / f"{a.scene}.toml", size=a.size)
    u = lt.solve(scene).u
    free = np.argwhere(scene.kind == lt.FREE)
    rng = np.random.default_rng(0)
    lines = [f"# LBBC agents on {a.scene} at {a.size}x{a.size} (cpu)", "",
             f"Command: `python bench/agents.py --scene {a.scene} --size {a.size} --repeats "
             f"{a.repeats} --counts {' '.join(map(str, a.counts))}`.", "",
             "| agents | agent-steps | seconds (median) | agent-steps/s | reached % | peak RSS MiB |",
             "|---|---|---|---|---|---|"]
    for n in a.counts:
        starts = free[rng.integers(len(free), size=n)]
        runs = [plan(scene, u, starts=starts, record_paths=n <= 1000) for _ in range(a.repeats)]
        sec = statistics.median(r.seconds for r in runs)
        steps = int(runs[0].steps.sum())
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        lines.append(f"| {n} | {steps} | {sec:.3f} | {steps / sec:.3g} | "
                     f"{100 * runs[0].reached.mean():.1f} | {rss:.0f} |")
        print(lines[-1])
    write_text(Path(a.out) / "agents.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
