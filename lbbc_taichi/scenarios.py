"""Moving AI scenario batches: one field per distinct goal, every query planned on it."""

import time
from collections import defaultdict

import numpy as np

from .agents import label_regions, plan
from .representation import DEFAULT
from .scene import load_scenarios
from .solvers import solve_many


def run_scenarios(scene, scen_path, *, limit=None, controller="lbbc", method=None, seed=0,
                  progress=None, representation=DEFAULT):
    """Plan every query of ``scen_path`` on ``scene``.

    The fields of the queries' distinct goals come from one :func:`solve_many`.  Returns
    ``(queries, summary)``: per query ``{start, goal, optimal, status, length, ratio,
    turns, clearance}`` (clearance: the smallest distance to a wall along the walk) and
    the totals (reached %, unreachable reported correctly, median / p90 length ratio).
    """
    queries = load_scenarios(scen_path, shape=scene.shape)[:limit]
    labels = label_regions(scene)
    by_goal = defaultdict(list)
    for k, q in enumerate(queries):
        by_goal[q.goal].append(k)
    out = [None] * len(queries)
    t0 = time.perf_counter()
    fields = solve_many(scene, list(by_goal), method, representation=representation)
    solve_seconds = sum(f.seconds for f in fields)
    for done, ((goal, ks), field) in enumerate(zip(by_goal.items(), fields), start=1):
        g = scene.with_goal(goal)
        r = plan(g, field, starts=[queries[k].start for k in ks], controller=controller,
                 seed=seed, regions=labels, record_paths=False)
        for j, k in enumerate(ks):
            q = queries[k]
            length = float(r.lengths[j])
            ratio = length / q.optimal_length if (r.status[j] == "reached" and q.optimal_length > 0) else None
            out[k] = {"start": list(q.start), "goal": list(q.goal), "optimal": q.optimal_length,
                      "status": r.status[j], "length": length, "ratio": ratio,
                      "turns": int(r.turns[j]), "clearance": float(r.clearance[j])}
        if progress:
            progress(done, len(by_goal))
    solvable = [o for o in out if not (o["optimal"] == 0 and o["start"] != o["goal"])]
    impossible = [o for o in out if o["optimal"] == 0 and o["start"] != o["goal"]]
    ratios = np.array([o["ratio"] for o in out if o["ratio"] is not None])
    summary = {
        "queries": len(out), "goals": len(by_goal), "controller": controller,
        "representation": representation,
        "reached_percent": 100.0 * sum(o["status"] == "reached" for o in solvable) / max(len(solvable), 1),
        "unreachable_queries": len(impossible),
        "unreachable_reported": sum(o["status"] == "unreachable" for o in impossible),
        "median_ratio": float(np.median(ratios)) if ratios.size else None,
        "p90_ratio": float(np.percentile(ratios, 90)) if ratios.size else None,
        "seconds": time.perf_counter() - t0, "solve_seconds": solve_seconds,
    }
    return out, summary
