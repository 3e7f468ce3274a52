"""Moving AI scenario batches: one field per distinct goal, every query planned on it."""

import time
from collections import defaultdict

import numpy as np

from .agents import label_regions, plan
from .errors import LbbcError
from .representation import DEFAULT
from .scene import scenarios_for
from .solvers import solve_many
from .validation import positive


def select_queries(queries, *, limit=None, sample=None, seed=0, buckets=None, index=None):
    """Indices (0-based, into ``queries``) of the chosen queries.

    ``index`` ``(first, stop)`` keeps queries ``first <= i < stop``; ``buckets``
    ``(low, high)`` those whose bucket is in ``[low, high]``; then ``limit`` takes the first
    K of what is left (a ``.scen`` lists its shortest queries first) or ``sample`` K of
    them at random (drawn with ``seed``).
    """
    chosen = np.arange(len(queries))
    if index is not None:
        first, stop = index
        if not 0 <= first < stop:
            raise LbbcError(f"index: expected 0 <= first < stop, got {first}:{stop}")
        chosen = chosen[first:stop]
    if buckets is not None:
        low, high = buckets
        if low > high:
            raise LbbcError(f"buckets: expected low <= high, got {low}:{high}")
        b = np.array([queries[k].bucket for k in chosen], dtype=np.int64)
        chosen = chosen[(b >= low) & (b <= high)]
    if limit is not None and sample is not None:
        raise LbbcError("limit, sample: expected one of them, not both")
    for key, value in (("limit", limit), ("sample", sample)):
        if value is not None:
            positive(value, key, "number of queries")
    if limit is not None:
        chosen = chosen[:limit]
    if sample is not None:
        pick = np.random.default_rng(seed).choice(len(chosen), size=min(sample, len(chosen)),
                                                  replace=False)
        chosen = chosen[np.sort(pick)]
    if not len(chosen):
        raise LbbcError("queries: the selection is empty; expected at least one query")
    return chosen


def run_scenarios(scene, scen_path, *, limit=None, sample=None, buckets=None, index=None,
                  controller="lbbc", method=None, seed=0, progress=None, representation=DEFAULT,
                  smooth=False, shorten=False):
    """Plan the chosen queries of ``scen_path`` on ``scene`` (see :func:`select_queries`).

    The fields of the queries' distinct goals come from one :func:`solve_many`.  Returns
    ``(queries, summary)``: per query (in file order) its index in the file (``query``)
    and ``{start, goal, optimal, status, length, ratio, steps, turns, clearance,
    solve_seconds}`` (clearance: the smallest distance to a wall along the walk;
    solve_seconds: its goal's field), and the totals (reached %, unreachable reported
    correctly, median / p90 length ratio); ``smooth`` (and ``shorten``) adds each query's
    curve (see :func:`.agents.plan`) and its ``smooth_ratio``, and the summary's
    ``smooth_median_ratio``.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> m = "tests/data/movingai/rmtst01.map"                      # from the repository root
    >>> rows, summary = lt.run_scenarios(lt.load_scene(m), m + ".scen", limit=5)
    >>> len(rows), summary["reached_percent"]
    (5, 100.0)
    """
    every = scenarios_for(scene, scen_path)
    if not every:
        raise LbbcError(f"{scen_path}: the file holds no queries; expected at least one")
    picked = select_queries(every, limit=limit, sample=sample, seed=seed, buckets=buckets,
                            index=index)
    queries = [every[k] for k in picked]
    groups = by_goal(picked, queries)
    t0 = time.perf_counter()
    out = sorted(plan_groups(scene, groups, controller=controller, method=method, seed=seed,
                             representation=representation, progress=progress, smooth=smooth,
                             shorten=shorten),
                 key=lambda row: row["query"])
    summary = summarise(out) | {"goals": len(groups), "controller": controller,
                                "representation": representation,
                                "seconds": time.perf_counter() - t0}
    return out, summary


def by_goal(indices, queries):
    """``[(goal, [(index, query), ...]), ...]``: the queries grouped by goal, in order."""
    groups = defaultdict(list)
    for k, q in zip(indices, queries):
        groups[q.goal].append((int(k), q))
    return list(groups.items())


def plan_groups(scene, groups, *, controller="lbbc", method=None, seed=0,
                representation=DEFAULT, progress=None, labels=None, smooth=False, shorten=False,
                moves=8):
    """Rows of every query of ``groups`` (see :func:`by_goal`): the goals' fields from one
    :func:`solve_many`, each goal's queries planned together; a row per query, in the
    order of the groups (with ``smooth``, the curve's ``smooth_*`` figures and
    ``smooth_ratio``, its length over the optimal one).  The walks step on the model
    ``moves``: on 8 a row's ``optimal`` is the query's (the ``.scen``'s octile length), on 4
    the 4-connected shortest path's (scipy's Dijkstra, :func:`.shortest_costs`; 0 where
    there is none, as a ``.scen`` marks the impossible); curves are measured against the
    octile length on both."""
    from .agents.conflicts import shortest_costs

    labels = label_regions(scene) if labels is None else labels
    fields = solve_many(scene, [g for g, _ in groups], method, representation=representation)
    queries = [q for _, members in groups for _, q in members]
    optimal = iter([q.optimal_length for q in queries] if moves == 8 else
                   [float(d) if np.isfinite(d) else 0.0 for d in        # one graph, every goal
                    shortest_costs(scene, [q.start for q in queries], [q.goal for q in queries],
                                   moves=4)])
    out = []
    for done, ((goal, members), field) in enumerate(zip(groups, fields), start=1):
        starts = [q.start for _, q in members]
        r = plan(scene.with_goal(goal), field, starts=starts, controller=controller, seed=seed,
                 regions=labels, record_paths=False, smooth=smooth, shorten=shorten,
                 moves=moves)
        for (k, q), row, best in zip(members, r.rows(), optimal):
            solved = row["status"] == "reached" and best > 0
            extra = {}
            if smooth:
                ok = row["smooth_status"] == "reached" and q.optimal_length > 0
                extra["smooth_ratio"] = row["smooth_length"] / q.optimal_length if ok else None
            out.append({"query": k, **row, "goal": list(q.goal), "optimal": best,
                        "ratio": row["length"] / best if solved else None,
                        "solve_seconds": field.seconds} | extra)
        if progress:
            progress(done, len(groups))
    return out


def summarise(rows):
    """Totals of query rows: reached % of the solvable, unreachable ones reported, ratios."""
    solvable = [o for o in rows if not (o["optimal"] == 0 and o["start"] != o["goal"])]
    impossible = [o for o in rows if o["optimal"] == 0 and o["start"] != o["goal"]]
    ratios = np.array([o["ratio"] for o in rows if o["ratio"] is not None])
    smooth = {}
    if rows and "smooth_ratio" in rows[0]:
        sr = np.array([o["smooth_ratio"] for o in rows if o["smooth_ratio"] is not None])
        smooth = {"smooth_reached": sum(o["smooth_status"] == "reached" for o in rows),
                  "smooth_median_ratio": float(np.median(sr)) if sr.size else None,
                  "smooth_p90_ratio": float(np.percentile(sr, 90)) if sr.size else None}
    return smooth | {
        "queries": len(rows),
        "reached_percent": 100.0 * sum(o["status"] == "reached" for o in solvable) / max(len(solvable), 1),
        "unreachable_queries": len(impossible),
        "unreachable_reported": sum(o["status"] == "unreachable" for o in impossible),
        "median_ratio": float(np.median(ratios)) if ratios.size else None,
        "p90_ratio": float(np.percentile(ratios, 90)) if ratios.size else None,
        "solve_seconds": float(sum({tuple(o["goal"]): o["solve_seconds"] for o in rows}.values())),
    }
