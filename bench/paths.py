"""Grid walks against streamlines and their taut (shortened) curves on the shared maps'
queries: length against the octile optimum and the exact any-angle optimum, exact
clearance (and an A* path's), turning, wall contacts, and seconds per 1,000 curves.

    python bench/paths.py [--queries 200] [--repeats 3] [--out bench/results]

Per map: the first ``--queries`` queries of its ``.scen``, the default (log, direct) field
of each distinct goal (``solve_many``), LBBC's grid walk and the streamline
(``plan(..., smooth=True)``) from each start, and the taut curve (``shorten=True``); an
optimal A* path of each query and the exact any-angle optimum (``bench/anyangle.py``; for a
body, its own: ``bench/anyangle_body.py``).
Lengths over the ``.scen``'s optimal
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
sys.path.insert(0, str(ROOT / "bench"))

import anyangle  # noqa: E402
import anyangle_body  # noqa: E402

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.agents import curves as cv  # noqa: E402
from lbbc_taichi.files import write_text  # noqa: E402
from lbbc_taichi.scenarios import by_goal  # noqa: E402

DATA = ROOT / "tests" / "data" / "movingai"
MAPS = [("maze-128-128-10", "maze-128-128-10-even-2.scen"),
        ("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-even-3.scen"),
        ("rmtst01", "rmtst01.map.scen"), ("random512-20-0", "random512-20-0.map.scen"),
        ("maze512-1-1", "maze512-1-1.map.scen")]


def astar_paths(scene, goal, starts):
    """Optimal 8-connected (no corner cutting) paths from each start to ``goal``: one
    Dijkstra tree from the goal (scipy), walked back from each start; cell centres."""
    from scipy.sparse.csgraph import dijkstra

    from realmaps import dijkstra_graph

    graph, index = dijkstra_graph(scene)
    _, pred = dijkstra(graph, indices=index[goal], return_predecessors=True)
    cells = np.argwhere(index >= 0)
    out = []
    for s in starts:
        k, path = index[tuple(s)], []
        while k >= 0:
            path.append(cells[k])
            k = pred[k]
        out.append(np.asarray(path, dtype=np.float64) if path and tuple(path[-1]) == tuple(goal)
                   else None)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--radius", type=float, default=0.0,
                    help="plan for a body of this radius (cells, Scene.with_radius); 0.5 keeps "
                         "every cell and asks the curves for an A* path's clearance")
    a = ap.parse_args()
    lt.init("cpu")
    rows = []
    for name, scen in MAPS:
        scene = lt.load_scene(DATA / f"{name}.map")
        if a.radius > 0:
            scene = scene.with_radius(a.radius)
        queries = [q for q in lt.load_scenarios(DATA / scen)[:a.queries]   # a body's own
                   if scene.kind[q.start] != lt.WALL and scene.kind[q.goal] != lt.WALL]
        if not queries:                         # the body fits nowhere (1-cell corridors)
            print(f"{name}: no query whose ends a body of radius {a.radius:g} fits", flush=True)
            continue
        groups = by_goal(range(len(queries)), queries)
        fields = lt.solve_many(scene, [g for g, _ in groups])
        stats = {k: [] for k in ("grid", "curve", "taut", "astar", "ref")}
        walls = scene.meta.get("walls", scene.kind == lt.WALL)
        if a.radius > 0:
            graph = anyangle_body.tangent_graph(walls, a.radius)
        else:
            graph = anyangle.visibility_graph(walls)
        over_ref = {"curve": [], "taut": []}
        from scipy.spatial import cKDTree

        centres = cv.wall_squares(scene)
        tree = cKDTree(centres)
        contacts, falls, reached = 0, [], [0, 0]
        for (goal, members), field in zip(groups, fields):
            g = scene.with_goal(goal)
            starts = [q.start for _, q in members]
            opt = np.array([q.optimal_length for _, q in members])
            walk = lt.plan(g, field, starts=starts)
            plan = lt.plan(g, field, starts=starts, smooth=True)
            taut = lt.plan(g, field, starts=starts, smooth=True, shorten=True)
            falls += plan.fallbacks.tolist()
            astar = astar_paths(g, goal, starts)
            for k, (_, q) in enumerate(members):
                if opt[k] <= 0 or astar[k] is None:
                    continue
                if a.radius > 0:
                    _, ref = anyangle_body.shortest_path(walls, q.start, q.goal, a.radius,
                                                         graph=graph)
                else:
                    _, ref = anyangle.shortest_path(walls, q.start, q.goal, graph=graph)
                if ref is None:                 # reached by the planner, not by the body:
                    raise SystemExit(f"{name}: {q}: no exact path, but the planner's")
                for key, poly in (("astar", astar[k]), ("ref", ref)):
                    turn, _ = cv.turning(poly)
                    stats[key].append((cv.length(poly) / opt[k], cv.clearance(g, poly, tree, centres),
                                       turn))
                for key, res in (("curve", plan), ("taut", taut)):
                    if res.curve_status[k] == "reached":
                        over_ref[key].append(cv.length(res.curves[k]) / cv.length(ref))
                grid = walk.paths[k].astype(np.float64)
                curve = plan.curves[k]
                reached[0] += walk.status[k] == "reached"
                reached[1] += plan.curve_status[k] == "reached"
                contacts += (len(cv.wall_contacts(g, curve))
                             + len(cv.wall_contacts(g, taut.curves[k])))
                for key, poly, ok in (("grid", grid, walk.status[k] == "reached"),
                                      ("curve", curve, plan.curve_status[k] == "reached"),
                                      ("taut", taut.curves[k], taut.curve_status[k] == "reached")):
                    if ok:
                        turn, _ = cv.turning(poly)
                        stats[key].append((cv.length(poly) / opt[k],
                                           cv.clearance(g, poly, tree, centres), turn))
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
            t = time.perf_counter()
            lt.plan(g, fields[0], starts=many, smooth=True, shorten=True)
            taut_s.append(time.perf_counter() - t - walk_s[-1] - curve_s[-1])
        row = {"map": name, "queries": len(queries), "goals": len(groups),
               "walk_reached": reached[0], "curve_reached": reached[1], "contacts": contacts,
               "fallbacks_median": float(np.median(falls)), "fallbacks_max": int(max(falls)),
               "walk_ms_per_1000": 1e3 * statistics.median(walk_s),
               "curve_ms_per_1000": 1e3 * statistics.median(curve_s),
               "taut_ms_per_1000": 1e3 * statistics.median(taut_s)}
        for key, v in over_ref.items():
            row |= {f"{key}_over_ref_median": float(np.median(v)),
                    f"{key}_over_ref_p95": float(np.percentile(v, 95))}
        for key in stats:
            s = np.array(stats[key])
            row |= {f"{key}_ratio_median": float(np.median(s[:, 0])),
                    f"{key}_ratio_p95": float(np.percentile(s[:, 0], 95)),
                    f"{key}_clearance_median": float(np.median(s[:, 1])),
                    f"{key}_turning_median": float(np.median(s[:, 2]))}
        rows.append(row)
        print(row, flush=True)
    lines = ["# Grid walks, streamlines and taut curves on the shared maps", "",
             f"`python bench/paths.py --queries {a.queries} --repeats {a.repeats}"
             + (f" --radius {a.radius:g}" if a.radius > 0 else "") + "` (cpu, float64, "
             "the default log field by direct; this 2-core VM). Per map, the .scen's first "
             f"{a.queries} queries. *walk*: LBBC's grid walk; *curve*: the streamline "
             "(`plan(smooth=True)`); *taut*: the curve pulled taut (`shorten=True`); *A\\**: an "
             "optimal 8-connected path (scipy's Dijkstra tree from the goal, no corner cutting); "
             + ("*ref*: the exact any-angle optimum of a point robot (`bench/anyangle.py`: A* "
                "over the visibility graph of the convex corners, taut turns only, sight in "
                "integers; independent of the planner's kernels)." if a.radius <= 0 else
                "*ref*: the exact optimum of the body (`bench/anyangle_body.py`: A* over the "
                "tangent graph of the convex corners' circles of the radius, clearance exact to "
                "1e-9 cells; independent of the planner's kernels; its arcs sampled every 0.05 "
                "radians for the clearance and turning columns)."), "",
             "Length over the .scen's octile optimum, and the curves' over the reference's "
             "(median, p95):", "",
             "| map | queries | reached walk / curve | walk | curve | taut | ref | curve / ref | "
             "taut / ref |", "|---|---|---|---|---|---|---|---|---|"]
    pair = (lambda r, k: f"{r[k + '_median']:.3f}, {r[k + '_p95']:.3f}")
    for r in rows:
        lines.append(f"| {r['map']} | {r['queries']} | {r['walk_reached']} / {r['curve_reached']} | "
                     f"{pair(r, 'grid_ratio')} | {pair(r, 'curve_ratio')} | {pair(r, 'taut_ratio')} | "
                     f"{pair(r, 'ref_ratio')} | {pair(r, 'curve_over_ref')} | "
                     f"{pair(r, 'taut_over_ref')} |")
    lines += ["", "Clearance (the exact smallest distance to a wall square, cells; paths through "
              "cell centres measured as polylines) and turning (the sum of |change of heading|, "
              "radians), medians; wall contacts of curves and taut curves by the exact "
              "segment-against-square test; milliseconds for 1,000 random starts on the first "
              "query's goal: the walk (set-up and stepping), the curves beyond it, and the "
              "shortening beyond both, medians of round-robin repeats:", "",
              "| map | clearance A* / walk / curve / taut | turning A* / walk / curve / taut | "
              "contacts | fall-backs (median, max) | ms per 1,000: walk / curve / taut |",
              "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['map']} | {r['astar_clearance_median']:.2f} / {r['grid_clearance_median']:.2f} / "
            f"{r['curve_clearance_median']:.2f} / {r['taut_clearance_median']:.2f} | "
            f"{r['astar_turning_median']:.2f} / {r['grid_turning_median']:.2f} / "
            f"{r['curve_turning_median']:.2f} / {r['taut_turning_median']:.2f} | {r['contacts']} | "
            f"{r['fallbacks_median']:.0f}, {r['fallbacks_max']} | "
            f"{r['walk_ms_per_1000']:.0f} / {r['curve_ms_per_1000']:.0f} / "
            f"{r['taut_ms_per_1000']:.0f} |")
    if a.radius > 0:
        lines[0] += f", for a body of radius {a.radius:g} cells"
    name = "paths.md" if a.radius <= 0 else f"paths-radius-{a.radius:g}.md"
    write_text(Path(a.out) / name, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
