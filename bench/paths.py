"""Grid walks against streamlines and their taut (shortened) curves on the shared maps'
queries: length against the octile optimum, exact clearance, turning, wall contacts, and
seconds per 1,000 curves.

    python bench/paths.py [--queries 200] [--repeats 3] [--out bench/results]

Per map: the first ``--queries`` queries of its ``.scen``, the default (log, direct) field
of each distinct goal (``solve_many``), LBBC's grid walk and the streamline
(``plan(..., smooth=True)``) from each start.  Lengths over the ``.scen``'s optimal
(8-connected octile) length; clearance and turning of both paths measured alike (the grid
walk as the polyline through its cell centres); contacts by the exact segment-against-
square test; seconds: 1,000 random starts on the first query's goal, the walks and the
curves beyond them, round-robin, medians.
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
from lbbc_taichi.agents import curves as cv  # noqa: E402
from lbbc_taichi.files import write_text  # noqa: E402
from lbbc_taichi.scenarios import by_goal  # noqa: E402

DATA = ROOT / "tests" / "data" / "movingai"
MAPS = [("maze-128-128-10", "maze-128-128-10-even-2.scen"),
        ("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-even-3.scen"),
        ("rmtst01", "rmtst01.map.scen"), ("random512-20-0", "random512-20-0.map.scen"),
        ("maze512-1-1", "maze512-1-1.map.scen")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args()
    lt.init("cpu")
    rows = []
    for name, scen in MAPS:
        scene = lt.load_scene(DATA / f"{name}.map")
        queries = lt.load_scenarios(DATA / scen)[:a.queries]
        groups = by_goal(range(len(queries)), queries)
        fields = lt.solve_many(scene, [g for g, _ in groups])
        stats = {k: [] for k in ("grid", "curve", "taut")}
        contacts, falls, reached = 0, [], [0, 0]
        for (goal, members), field in zip(groups, fields):
            g = scene.with_goal(goal)
            starts = [q.start for _, q in members]
            opt = np.array([q.optimal_length for _, q in members])
            walk = lt.plan(g, field, starts=starts)
            plan = lt.plan(g, field, starts=starts, smooth=True)
            taut = lt.plan(g, field, starts=starts, smooth=True, shorten=True)
            falls += plan.fallbacks.tolist()
            for k, (_, q) in enumerate(members):
                if opt[k] <= 0:
                    continue
                grid = walk.paths[k].astype(np.float64)
                curve = plan.curves[k]
                reached[0] += walk.status[k] == "reached"
                reached[1] += plan.curve_status[k] == "reached"
                contacts += len(cv.wall_contacts(g, curve)) + len(cv.wall_contacts(g, taut.curves[k]))
                for key, poly, ok in (("grid", grid, walk.status[k] == "reached"),
                                      ("curve", curve, plan.curve_status[k] == "reached"),
                                      ("taut", taut.curves[k], taut.curve_status[k] == "reached")):
                    if ok:
                        turn, _ = cv.turning(poly)
                        stats[key].append((cv.length(poly) / opt[k], cv.clearance(g, poly), turn))
        g = scene.with_goal(groups[0][0])                # 1,000 random starts on one goal
        many = lt.random_free_cells(g, 1000, seed=0)
        walk_s, curve_s, taut_s = [], [], []
        for _ in range(a.repeats):                       # round-robin: walk, curve, taut
            t = time.perf_counter()
            lt.plan(g, fields[0], starts=many)
            walk_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            lt.plan(g, fields[0], starts=many, smooth=True)
            curve_s.append(time.perf_counter() - t - walk_s[-1])
            t = time.perf_counter()                      # (20 of them: numpy on the host)
            lt.plan(g, fields[0], starts=many[:20], smooth=True, shorten=True)
            taut_s.append(50 * (time.perf_counter() - t) - walk_s[-1] - curve_s[-1])
        row = {"map": name, "queries": len(queries), "goals": len(groups),
               "walk_reached": reached[0], "curve_reached": reached[1], "contacts": contacts,
               "fallbacks_median": float(np.median(falls)), "fallbacks_max": int(max(falls)),
               "walk_ms_per_1000": 1e3 * statistics.median(walk_s),
               "curve_ms_per_1000": 1e3 * statistics.median(curve_s),
               "taut_ms_per_1000": 1e3 * statistics.median(taut_s)}
        for key in stats:
            s = np.array(stats[key])
            row |= {f"{key}_ratio_median": float(np.median(s[:, 0])),
                    f"{key}_ratio_p95": float(np.percentile(s[:, 0], 95)),
                    f"{key}_clearance_median": float(np.median(s[:, 1])),
                    f"{key}_turning_median": float(np.median(s[:, 2]))}
        rows.append(row)
        print(row, flush=True)
    lines = ["# Grid walks and streamlines on the shared maps", "",
             f"`python bench/paths.py --queries {a.queries} --repeats {a.repeats}` (cpu, float64, "
             "the default log field by direct; this 2-core VM). Length over the .scen's octile "
             "optimum; clearance is the exact smallest distance to a wall square (cell units; a "
             "grid walk measured as the polyline through its cell centres); turning is the sum "
             "of |change of heading| in radians; contacts by the exact segment-against-square "
             "test; milliseconds for 1,000 random starts on the first query's goal: the walk "
             "(set-up and stepping), the curves beyond it, and the shortening beyond both (timed on "
             "20 of the starts, times 50), medians of round-robin repeats.", "",
             "| map | queries | reached walk / curve | length ratio walk (median, p95) | "
             "curve (median, p95) | taut (median, p95) | clearance walk / curve / taut | "
             "turning walk / curve / taut | contacts | fall-backs (median, max) | "
             "ms per 1,000: walk / curve / taut |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['map']} | {r['queries']} | {r['walk_reached']} / {r['curve_reached']} | "
            f"{r['grid_ratio_median']:.3f}, {r['grid_ratio_p95']:.3f} | "
            f"{r['curve_ratio_median']:.3f}, {r['curve_ratio_p95']:.3f} | "
            f"{r['taut_ratio_median']:.3f}, {r['taut_ratio_p95']:.3f} | "
            f"{r['grid_clearance_median']:.2f} / {r['curve_clearance_median']:.2f} / "
            f"{r['taut_clearance_median']:.2f} | "
            f"{r['grid_turning_median']:.2f} / {r['curve_turning_median']:.2f} / "
            f"{r['taut_turning_median']:.2f} | {r['contacts']} | "
            f"{r['fallbacks_median']:.0f}, {r['fallbacks_max']} | "
            f"{r['walk_ms_per_1000']:.0f} / {r['curve_ms_per_1000']:.0f} / "
            f"{r['taut_ms_per_1000']:.0f} |")
    write_text(Path(a.out) / "paths.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
