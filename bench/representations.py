"""Percent valid, iterations and seconds of each field representation on the shared maps.

    python bench/representations.py [--goals 5] [--method 4egsor] [--out bench/results]

For every Moving AI map in tests/data (copies of ../shared/maps) it takes the first
``--goals`` distinct goals of the map's scenario file, and for the paper's scenes their
own goal; solves each with ``temperature``, ``complement`` and ``log`` (auto omega) and
reports the mean percent valid (free cells connected to the goal whose plain descent
reaches it), the median iterations and the median solve seconds.  Writes
representations.md and .json.
"""

import argparse
import json
import statistics
import sys
from pathlib import Path

import lbbc_taichi as lt
from lbbc_taichi.agents import label_regions, percent_valid
from lbbc_taichi.files import write_text
from lbbc_taichi.representation import REPRESENTATIONS

ROOT = Path(__file__).resolve().parent.parent
MAPS = ROOT / "tests" / "data" / "movingai"


def cases(goals):
    for m in sorted(MAPS.glob("*.map")):
        scene = lt.load_scene(m)
        scen = sorted(MAPS.glob(m.stem + "*.scen"))[0]
        picked = list(dict.fromkeys(q.goal for q in lt.load_scenarios(scen, shape=scene.shape)))
        yield m.stem, scene, picked[:goals]
    for name in ("fig3a", "fig3b"):
        for size in (128, 256):
            scene = lt.load_scene(ROOT / "scenes" / f"{name}.toml", size=size)
            yield f"{name} {size}", scene, [scene.goal]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--method", default="4egsor")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    rows = []
    for name, scene, goals in cases(a.goals):
        labels = label_regions(scene)
        for rep in REPRESENTATIONS:
            valid, its, secs = [], [], []
            for goal in goals:
                g = scene if goal == scene.goal else scene.with_goal(goal)
                r = lt.solve(g, a.method, representation=rep, max_iter=200_000)
                valid.append(percent_valid(g, r, regions=labels))
                its.append(r.iterations)
                secs.append(r.seconds)
            row = {"map": name, "shape": list(scene.shape), "representation": rep,
                   "goals": len(goals), "percent_valid": statistics.mean(valid),
                   "min_percent_valid": min(valid), "iterations": statistics.median(its),
                   "seconds": statistics.median(secs)}
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    lines = [f"# Percent valid by representation ({a.method}, auto omega, tol 1e-10)", "",
             "Mean (min) percent of goal-connected free cells whose plain descent reaches the "
             "goal; median iterations and solve seconds over the goals. Command: "
             f"`python bench/representations.py --goals {a.goals}`.", "",
             "| map | size | goals | " + " | ".join(REPRESENTATIONS) + " |",
             "|---|---|---|" + "---|" * len(REPRESENTATIONS)]
    for name in dict.fromkeys(r["map"] for r in rows):
        rs = {r["representation"]: r for r in rows if r["map"] == name}
        first = next(iter(rs.values()))
        cells = [f"{r['percent_valid']:.1f} % ({r['min_percent_valid']:.1f}); {r['iterations']:.0f} it, "
                 f"{r['seconds']:.2f} s" for r in rs.values()]
        lines.append(f"| {name} | {first['shape'][0]}x{first['shape'][1]} | {first['goals']} | "
                     + " | ".join(cells) + " |")
    out = Path(a.out)
    write_text(out / "representations.json", json.dumps(rows, indent=1))
    write_text(out / "representations.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
