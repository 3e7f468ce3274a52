"""The shortest curve :func:`.plan` can certify: the streamline's class and the corner
graph's, each made taut, the shorter kept where every segment is clear."""

import numpy as np

from .classes import centre_graph, corner_graph
from .conflicts import shortest_grid_paths
from .sight import blocked
from .taut import corner_pass, shorten_all, taut_curves

#: A taut streamline longer than this times the corner graph's class is not given a corner
#: pass: the pass shortens by the pull's slack, far less.
SLACK = 1.1


def shortest_certified(scene, curves, status):
    """The shortest curve :func:`plan` can certify for each streamline of ``curves``: the
    streamline made taut (:func:`taut_curves`) and, where it reached its end, the cheapest
    path between the same ends on the corner graph (:mod:`.classes`; one Dijkstra tree per
    goal cell, :func:`.conflicts.shortest_grid_paths`) made taut too, which goes round each
    obstacle on the shortest path's side where the flow and the shortest path part; the
    latter is kept where it is shorter and every one of its segments is clear
    (:func:`.sight.blocked`, keeping the scene's radius).  So no curve is longer than its
    taut streamline.  (The 8-connected grid's class as a third added nothing on the three
    small shared maps, 100 queries each, at 1.3-1.5 times the time.)"""
    best = shorten_all(scene, curves)           # the corner pass where this class may win
    ends = [k for k, (c, s) in enumerate(zip(curves, status)) if s == "reached" and len(c) > 1]
    body = scene.meta.get("radius", 0.0) > 0    # a body turns round corners, not at them
    paths = shortest_grid_paths(scene, [np.rint(curves[k][0]) for k in ends],
                                [np.rint(curves[k][-1]) for k in ends],
                                graph=(centre_graph if body else corner_graph)(scene))
    picks, grid = [], []
    for k, p in zip(ends, paths):
        if p is not None and len(p) > 1 and np.allclose(p[0], curves[k][0]) \
                and np.allclose(p[-1], curves[k][-1]):
            picks.append(k)
            grid.append(p.astype(np.float64))
    won = {}                                   # curve -> the corner graph's class, clear
    if picks:
        other = taut_curves(scene, grid)
        a = np.concatenate([c[:-1] for c in other])
        b = np.concatenate([c[1:] for c in other])
        bad = blocked(scene, a, b)
        first = np.concatenate([[0], np.cumsum([len(c) - 1 for c in other])])
        won = {k: c for k, c, lo, hi in zip(picks, other, first[:-1], first[1:])
               if not bad[lo:hi].any()}
    # the streamline's class gets its corner pass where the other does not beat it outright
    # (the pass only shortens, and by the pull's slack, a few per cent at most: within 10 %)
    again = [k for k in range(len(best))
             if k not in won or _length(best[k]) < SLACK * _length(won[k])]
    for k, c in zip(again, corner_pass(scene, [best[k] for k in again])):
        best[k] = c
    for k, c in won.items():
        if _length(c) < _length(best[k]) - 1e-12:
            best[k] = c
    return best


def _length(c):
    return float(np.hypot(*np.diff(c, axis=0).T).sum()) if len(c) > 1 else 0.0
