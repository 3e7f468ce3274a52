"""Peak memory of a 4096^2 solve and of 10^6 agents, each measured in a fresh process.

    python bench/memory.py [--size 4096] [--agents 1000000] [--out bench/results]

The solve runs 4EGSOR for 200 iterations (memory, not convergence, is measured: the
device holds the field once, with no copy per iteration); the agents walk LBBC on the
peers scene at 512^2 without recording paths.  Peak RSS from ``getrusage``.  Writes
memory.md.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

from lbbc_taichi.files import write_text

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, resource, sys, time
import numpy as np
import lbbc_taichi as lt
from lbbc_taichi.agents import plan
lt.init("cpu")
what, n = sys.argv[1], int(sys.argv[2])
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t = time.perf_counter()
if what == "solve":
    scene = lt.load_scene(sys.argv[3], size=n)
    r = lt.solve(scene, "4egsor", omega=1.99, max_iter=200, representation="temperature")
    extra = {"iterations": r.iterations, "seconds": r.seconds, "cells": n * n}
else:
    scene = lt.load_scene(sys.argv[3], size=512)
    field = lt.solve(scene)
    free = np.argwhere(scene.kind == 0)
    starts = free[np.random.default_rng(0).integers(len(free), size=n)]
    r = plan(scene, field, starts=starts, record_paths=False)
    extra = {"agents": n, "agent_steps": int(r.steps.sum()), "seconds": r.seconds,
             "agent_steps_per_second": r.agent_steps_per_second}
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(extra, what=what, peak_rss_mib=peak, after_import_mib=base)))
"""


def measure(*args):
    out = subprocess.run([sys.executable, "-c", CHILD, *map(str, args)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--agents", type=int, default=1_000_000)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    scene = ROOT / "scenes" / "peers.toml"
    s = measure("solve", a.size, scene)
    g = measure("agents", a.agents, scene)
    field_mib = a.size * a.size * 8 / 2**20
    lines = ["# Peak memory (cpu)", "",
             f"Command: `python bench/memory.py --size {a.size} --agents {a.agents}`.", "",
             "| job | peak RSS MiB | after import MiB | note |", "|---|---|---|---|",
             f"| 4EGSOR solve, {a.size}x{a.size}, 200 iterations | {s['peak_rss_mib']:.0f} | "
             f"{s['after_import_mib']:.0f} | one float64 field is {field_mib:.0f} MiB; "
             f"{s['seconds'] / s['iterations'] * 1e3:.1f} ms per iteration |",
             f"| {g['agents']:,} LBBC agents, peers 512x512, no paths | {g['peak_rss_mib']:.0f} | "
             f"{g['after_import_mib']:.0f} | {g['agent_steps']:,} agent-steps, "
             f"{g['agent_steps_per_second']:.3g} agent-steps/s |"]
    write_text(Path(a.out) / "memory.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
