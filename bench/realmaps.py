"""Real maps: each representation and method, a Dijkstra distance field, goals per second,
the controllers' path lengths and the ordered sweeps' tolerance, per shared map.

    python bench/realmaps.py [--maps tests/data] [--goals 3] [--queries 200] [--repeats 3]
                             [--out bench/results]

For every map under ``--maps`` (Moving AI ``.map`` with its ``.scen``, ROS ``.yaml``) in one
run:

* per field -- temperature (4EGSOR, auto omega), complement (4EGSOR, two phases), log by
  the direct method, log by the ordered sweeps (4EGSOR's unit) -- the median iterations,
  solve seconds, ns per cell-update and the mean percent valid over the first
  ``--goals`` goals, round-robin: each repeat runs every contender once per goal;
* a Dijkstra distance field of the same goals (scipy.sparse.csgraph, 8-connected, no
  corner cutting; the graph built once per map, not timed);
* goals per second of ``solve_many`` over the distinct goals of the first
  ``--queries`` queries (the map's factorization included), and ``run_scenarios`` on
  them for each controller: reached %, median length ratio, wall seconds;
* the ordered sweeps at tolerances 1e-2 .. 1e-10 on the first goal: iterations,
  seconds, percent valid, the largest error of log w against the direct field, and the
  descent path lengths from 200 random connected cells against the direct field's.

Writes realmaps.md and realmaps.json.
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.agents import label_regions, percent_valid, plan
from lbbc_taichi.files import write_text
from lbbc_taichi.scenarios import run_scenarios
from lbbc_taichi.solvers import solve_many

ROOT = Path(__file__).resolve().parent.parent
FIELDS = {"temperature 4egsor": ("4egsor", "temperature"),
          "complement 4egsor": ("4egsor", "complement"),
          "log direct": ("direct", "log"),
          "log ordered-4eg": ("ordered-4eg", "log")}
TOLS = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10)
CONTROLLERS = ("descent", "lbbc", "lbbc-paper")


def maps(folder):
    """``(name, scene, scen or None)`` for every map under ``folder``."""
    for path in sorted(Path(folder).rglob("*")):
        if path.suffix == ".map":
            scen = sorted(path.parent.glob(path.stem + "*.scen")) + sorted(path.parent.glob(path.name + ".scen"))
            yield path.stem, lt.load_scene(path), scen[0] if scen else None
        elif path.suffix == ".yaml":
            yield path.stem, lt.load_scene(path), None


def goals_of(scene, scen, count, queries, seed=0):
    """The first ``count`` distinct goals, and those of the first ``queries`` queries."""
    if scen is not None:
        qs = lt.load_scenarios(scen, shape=scene.shape)[:queries]
        goals = list(dict.fromkeys(q.goal for q in qs))
        return goals[:count], goals
    labels = label_regions(scene)
    big = np.bincount(labels[labels >= 0]).argmax()
    cells = np.argwhere(labels == big)
    pick = np.random.default_rng(seed).choice(len(cells), size=min(queries, len(cells)), replace=False)
    goals = [tuple(int(v) for v in cells[k]) for k in pick]
    return goals[:count], goals


def dijkstra_graph(scene):
    """The 8-connected, no-corner-cutting move graph of the open cells (CSR) and the index."""
    import scipy.sparse as sp

    ok = scene.kind != 1
    h, w = scene.shape
    index = np.full(scene.shape, -1)
    index[ok] = np.arange(np.count_nonzero(ok))
    rows, cols, cost = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        src_r, dst_r = slice(0, h - dr), slice(dr, h)
        src_c, dst_c = slice(max(0, -dc), w - max(0, dc)), slice(max(0, dc), w + min(0, dc))
        a = ok[src_r, src_c] & ok[dst_r, dst_c]
        if dr and dc:                                    # no corner cutting
            a &= ok[dst_r, src_c] & ok[src_r, dst_c]
        i, j = index[src_r, src_c][a], index[dst_r, dst_c][a]
        rows += [i, j]
        cols += [j, i]
        cost.append(np.full(2 * i.size, np.sqrt(2.0) if dr and dc else 1.0))
    n = int(np.count_nonzero(ok))
    return sp.csr_matrix((np.concatenate(cost), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n)), index


def ns_per_update(r):
    """Sweep seconds (the omega estimate left out) per free-cell update, in ns."""
    if not r.iterations:
        return None
    return 1e9 * (r.seconds - r.omega_seconds) / (r.iterations * r.free_cells)


def contenders(scene, goals, labels, repeats):
    """Round-robin timings of every field and the Dijkstra field over ``goals``."""
    from scipy.sparse.csgraph import dijkstra

    graph, index = dijkstra_graph(scene)
    runs = {name: [] for name in list(FIELDS) + ["Dijkstra distance field"]}
    valid = {name: [] for name in FIELDS}
    for rep in range(repeats):
        for goal in goals:
            g = scene.with_goal(goal)
            for name, (method, representation) in FIELDS.items():
                r = lt.solve(g, method, representation=representation)
                runs[name].append(r)
                if rep == 0:
                    valid[name].append(percent_valid(g, r, regions=labels))
            t0 = time.perf_counter()
            dijkstra(graph, indices=index[goal])
            runs["Dijkstra distance field"].append(time.perf_counter() - t0)
    rows = []
    for name, rs in runs.items():
        if name in FIELDS:
            rows.append({"field": name, "iterations": statistics.median(r.iterations for r in rs),
                         "seconds": statistics.median(r.seconds for r in rs),
                         "compile_seconds": max(r.compile_seconds for r in rs),
                         "ns_per_cell_update": (statistics.median(ns_per_update(r) for r in rs)
                                                if rs[0].iterations else None),
                         "percent_valid": statistics.mean(valid[name]),
                         "min_percent_valid": min(valid[name])})
        else:
            rows.append({"field": name, "iterations": None, "seconds": statistics.median(rs),
                         "compile_seconds": 0.0, "ns_per_cell_update": None,
                         "percent_valid": None, "min_percent_valid": None})
    return rows


def tolerance_study(scene, goal, labels, starts=200, seed=0):
    """The ordered sweeps at each tolerance against the direct field on ``goal``."""
    g = scene.with_goal(goal)
    exact = lt.solve(g)
    conn = np.argwhere((labels == labels[goal]) & (g.kind == 0))
    pick = conn[np.random.default_rng(seed).choice(len(conn), size=min(starts, len(conn)), replace=False)]
    ref = plan(g, exact, starts=pick, controller="descent", record_paths=False).lengths
    fin = np.isfinite(exact.u)
    out = []
    for tol in TOLS:
        r = lt.solve(g, "ordered-4eg", tol=tol)
        lengths = plan(g, r, starts=pick, controller="descent", record_paths=False)
        ratio = lengths.lengths / np.maximum(ref, 1e-9)
        out.append({"tol": tol, "iterations": r.iterations, "seconds": r.seconds,
                    "percent_valid": percent_valid(g, r, regions=labels),
                    "max_log_error": float(np.abs(r.u[fin] - exact.u[fin]).max()),
                    "median_length_ratio": float(np.median(ratio)),
                    "max_length_ratio": float(np.max(ratio))})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", default=str(ROOT / "tests" / "data"))
    ap.add_argument("--goals", type=int, default=3)
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    report = []
    for name, scene, scen in maps(a.maps):
        labels = label_regions(scene)
        goals, many = goals_of(scene, scen, a.goals, a.queries)
        entry = {"map": name, "shape": list(scene.shape),
                 "free_cells": int(np.count_nonzero(scene.kind == 0)), "goals": goals,
                 "fields": contenders(scene, goals, labels, a.repeats)}
        t0 = time.perf_counter()
        solve_many(scene, many)
        seconds = time.perf_counter() - t0
        entry["solve_many"] = {"goals": len(many), "seconds": seconds,
                               "goals_per_second": len(many) / seconds}
        if scen is not None:
            entry["scenarios"] = {}
            for c in CONTROLLERS:
                t0 = time.perf_counter()
                _, s = run_scenarios(scene, scen, limit=a.queries, controller=c)
                entry["scenarios"][c] = {"queries": s["queries"], "reached_percent": s["reached_percent"],
                                         "median_ratio": s["median_ratio"], "p90_ratio": s["p90_ratio"],
                                         "wall_seconds": time.perf_counter() - t0}
        entry["tolerance"] = tolerance_study(scene, goals[0], labels)
        report.append(entry)
        print(json.dumps(entry, default=float), file=sys.stderr, flush=True)
    out = Path(a.out)
    write_text(out / "realmaps.json", json.dumps(report, indent=1, default=float))
    write_text(out / "realmaps.md", markdown(report, a))
    print(markdown(report, a))


def _f(v, fmt):
    return "-" if v is None else format(v, fmt)


def markdown(report, a):
    lines = ["# Real maps", "",
             f"`python bench/realmaps.py --goals {a.goals} --queries {a.queries} --repeats {a.repeats}`"
             " on this 2-core machine, cpu backend, float64. Medians over the goals and repeats "
             "(round-robin: each repeat runs every contender once per goal); percent valid is the "
             "share of goal-connected free cells whose plain descent reaches the goal (mean, and "
             "min over the goals).", ""]
    for e in report:
        lines += [f"## {e['map']} ({e['shape'][0]}x{e['shape'][1]}, {e['free_cells']} free cells)", "",
                  "| field | iterations | seconds | ns / cell-update | % valid (min) |",
                  "|---|---|---|---|---|"]
        for r in e["fields"]:
            valid = "-" if r["percent_valid"] is None else f"{r['percent_valid']:.1f} ({r['min_percent_valid']:.1f})"
            lines.append(f"| {r['field']} | {_f(r['iterations'], '.0f')} | {r['seconds']:.3f} | "
                         f"{_f(r['ns_per_cell_update'], '.1f')} | {valid} |")
        sm = e["solve_many"]
        lines += ["", f"`solve_many` over the {sm['goals']} distinct goals of the first {a.queries} "
                      f"queries: {sm['seconds']:.2f} s, {sm['goals_per_second']:.1f} goals/s "
                      f"({sm['seconds'] / sm['goals']:.3f} s per goal).", ""]
        if "scenarios" in e:
            lines += ["| controller | queries | reached % | median ratio | p90 ratio | wall s |",
                      "|---|---|---|---|---|---|"]
            for c, s in e["scenarios"].items():
                lines.append(f"| {c} | {s['queries']} | {s['reached_percent']:.1f} | "
                             f"{_f(s['median_ratio'], '.4f')} | {_f(s['p90_ratio'], '.4f')} | "
                             f"{s['wall_seconds']:.1f} |")
            lines.append("")
        lines += [f"Ordered sweeps (log, 4EGSOR unit) against the direct field, goal {tuple(e['goals'][0])}:", "",
                  "| tol | iterations | seconds | % valid | max error of log w | descent length / direct's (median, max) |",
                  "|---|---|---|---|---|---|"]
        for t in e["tolerance"]:
            lines.append(f"| {t['tol']:g} | {t['iterations']} | {t['seconds']:.3f} | {t['percent_valid']:.1f} | "
                         f"{t['max_log_error']:.2e} | {t['median_length_ratio']:.4f}, {t['max_length_ratio']:.4f} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
