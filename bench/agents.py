"""Agent-steps per second for 1, 1,000 and 100,000 LBBC agents on one field.

    python bench/agents.py [--scene fig3b] [--size 256] [--repeats 3]
"""

import argparse
import resource
import statistics
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.agents import plan


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="fig3b")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 1000, 100000])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    lt.init("cpu")
    scene = lt.load_scene(Path(__file__).parent.parent / "scenes" / f"{a.scene}.toml", size=a.size)
    u = lt.solve(scene).u
    free = np.argwhere(scene.kind == lt.FREE)
    rng = np.random.default_rng(0)
    print("| agents | agent-steps | seconds (median) | agent-steps/s | reached % | peak RSS MiB |")
    print("|---|---|---|---|---|---|")
    for n in a.counts:
        starts = free[rng.integers(len(free), size=n)]
        runs = [plan(scene, u, starts=starts, record_paths=n <= 1000) for _ in range(a.repeats)]
        sec = statistics.median(r.seconds for r in runs)
        steps = int(runs[0].steps.sum())
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"| {n} | {steps} | {sec:.3f} | {steps / sec:.3g} | "
              f"{100 * runs[0].reached.mean():.1f} | {rss:.0f} |")


if __name__ == "__main__":
    main()
