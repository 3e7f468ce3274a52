"""Every half-sweep and nine-point method against a SuperLU solve of its own system, on real
maps, on one arch: the temperature to the default tolerance, from each map's first query's
goal (a ``.scen`` beside it) or a given goal.

    python bench/own_systems.py --arch cpu [--max-cells N] [--maps MAP ...] [--goal R C]
                                [--methods ...] [--out FILE.md]

Without ``--maps``, the Moving AI maps in ``tests/data/movingai`` and the TurtleBot3 sandbox
(goal 183 242); a scene file (``.toml``, at its own size) keeps its own goal.
"""

import argparse
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.bench import _superlu  # noqa: E402
from lbbc_taichi.scene import scenarios_for  # noqa: E402
from lbbc_taichi.solvers import get_method  # noqa: E402

METHODS = ("sor9", "egsor9", "4egsor9", "hs-sor", "hs-egsor", "hs-4egsor")
DATA = ROOT / "tests" / "data"


def maps(given, goal):
    """``(path, goal)`` of each map."""
    if given:
        return [(m, tuple(goal) if goal else None) for m in given]
    out = [(str(m), None) for m in sorted((DATA / "movingai").glob("*.map"))]
    return out + [(str(DATA / "ros" / "nav2_tb3_sandbox" / "tb3_sandbox.yaml"), (183, 242))]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--maps", nargs="*", default=None)
    ap.add_argument("--goal", type=int, nargs=2, default=None)
    ap.add_argument("--max-cells", type=int, default=None)
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    lt.init(args.arch, "f64")
    lines = [f"# Half-sweep and nine-point methods against their own systems ({args.arch})", "",
             f"`python bench/own_systems.py {' '.join(sys.argv[1:])}`", "",
             "| map | method | sweeps | converged | max error | seconds |", "|---|---|---|---|---|---|"]
    for path, goal in maps(args.maps, args.goal):
        s = lt.load_scene(path)
        if args.max_cells and s.kind.size > args.max_cells:
            continue
        if goal is None and s.goal is None:          # a map: its first query's goal
            scen = next(iter(Path(path).parent.glob(Path(path).stem + "*.scen")))
            goal = scenarios_for(s, scen)[0].goal
        s = s.with_goal(goal) if goal is not None else s   # a scene file: its own
        refs = {}
        for m in args.methods:
            system = get_method(m).system
            if system not in refs:
                refs[system] = _superlu(s.kind, s.values, s.outside, system)
            r = lt.solve(s, m, representation="temperature")
            err = np.abs(r.u - refs[system]).max()
            lines.append(f"| {os.path.basename(path)} | {m} | {r.iterations} | {r.converged} | "
                         f"{err:.1e} | {r.seconds:.2f} |")
            print(lines[-1], flush=True)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
