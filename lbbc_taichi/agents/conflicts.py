"""An independent check of synchronous multi-robot paths, in numpy (no Taichi).

``paths`` is an int array ``(T+1, n, 2)``: robot ``i`` stands on ``paths[t, i]`` at step
``t``.  The conflicts a MAPF benchmark counts, plus the one that 8-connected moves add:

- *vertex*: two robots on one cell at one step;
- *swap*: two robots exchanging their cells in one step;
- *cross*: two diagonal moves across one 2x2 block in one step (their paths cross).
"""

import numpy as np

from ..errors import LbbcError
from ..scene import WALL

KINDS = ("vertex", "swap", "cross")


def _codes(cells, width):
    return cells[..., 0].astype(np.int64) * width + cells[..., 1]


def team_conflicts(paths):
    """``{kind: [(t, i, j), ...]}`` for each kind of :data:`KINDS`: at step ``t`` (the step
    a move starts from, for swaps and crossings) robots ``i < j`` conflict."""
    p = np.asarray(paths, dtype=np.int64)
    if p.ndim != 3 or p.shape[2] != 2:
        raise ValueError(f"paths: expected shape (T+1, n, 2), got {p.shape}")
    steps, n = p.shape[:2]
    width = int(p[..., 1].max(initial=0)) + 2
    cells = int(p[..., 0].max(initial=0) + 2) * width
    code = _codes(p, width)                                        # (T+1, n)
    out = {k: [] for k in KINDS}
    t_all = np.broadcast_to(np.arange(steps)[:, None], code.shape)
    key = (t_all * cells + code).ravel()
    order = np.argsort(key, kind="stable")
    ordered = key[order]
    for k in np.flatnonzero(ordered[1:] == ordered[:-1]) + 1:
        first = order[np.searchsorted(ordered, ordered[k])]     # each later robot on a cell
        i, j = sorted((int(first % n), int(order[k] % n)))      # pairs with the first one
        out["vertex"].append((int(order[k] // n), i, j))
    if steps < 2:
        return out
    src, dst = code[:-1], code[1:]
    t_mv = np.broadcast_to(np.arange(steps - 1)[:, None], src.shape)
    moved = src != dst
    edge = (t_mv * cells + src) * cells + dst
    rev = (t_mv * cells + dst) * cells + src
    out["swap"] = _pairs(edge, rev, moved, n)
    dr = p[1:, :, 0] - p[:-1, :, 0]
    dc = p[1:, :, 1] - p[:-1, :, 1]
    diag = (np.abs(dr) == 1) & (np.abs(dc) == 1)
    # the move (r, c) -> (r+dr, c+dc) crosses the other diagonal of its 2x2 block in either
    # direction: (r, c+dc) -> (r+dr, c) or (r+dr, c) -> (r, c+dc)
    a = _codes(np.stack([p[:-1, :, 0], p[:-1, :, 1] + dc], axis=-1), width)
    b = _codes(np.stack([p[:-1, :, 0] + dr, p[:-1, :, 1]], axis=-1), width)
    out["cross"] = sorted(set(_pairs(edge, (t_mv * cells + a) * cells + b, diag, n))
                          | set(_pairs(edge, (t_mv * cells + b) * cells + a, diag, n)))
    return out


def _pairs(edge, partner, mask, n):
    """``(t, i, j)`` with ``i < j`` where robot ``j``'s edge is robot ``i``'s partner edge."""
    idx = np.flatnonzero(mask.ravel())
    e, q = edge.ravel()[idx], partner.ravel()[idx]
    order = np.argsort(e)
    at = np.searchsorted(e[order], q)
    hit = np.flatnonzero(e[order][np.minimum(at, len(e) - 1)] == q) if len(e) else at
    pairs = {(int(idx[k] // n), *sorted((int(idx[k] % n), int(idx[order[at[k]]] % n))))
             for k in hit}
    return sorted(pairs)


def count_conflicts(paths):
    """``{kind: count}`` of :func:`team_conflicts`."""
    return {k: len(v) for k, v in team_conflicts(paths).items()}


#: The team models: 8 (every step to one of 8 neighbours, no corner cut) or 4 (the MAPF
#: field's own: up, down, left, right or wait).
MOVES = (4, 8)


def check_moves(moves):
    """``moves`` checked: one of :data:`MOVES`, else a one-line error."""
    if isinstance(moves, bool) or moves not in MOVES:
        raise LbbcError(f"moves: expected 4 (up, down, left, right) or 8 (and the diagonals), "
                        f"got {moves!r}")
    return int(moves)


def illegal_moves(scene, paths, moves=8):
    """``[(t, i, why), ...]``: robot ``i`` outside the grid or on a wall at step ``t``, or
    its move from step ``t`` longer than one cell, cutting a wall's corner, or (``moves``
    4) diagonal at all."""
    p = np.asarray(paths, dtype=np.int64)
    h, w = scene.shape
    bad = []
    inside = (p[..., 0] >= 0) & (p[..., 0] < h) & (p[..., 1] >= 0) & (p[..., 1] < w)
    for t, i in zip(*np.nonzero(~inside)):
        bad.append((int(t), int(i), "outside the grid"))
    wall = np.zeros(p.shape[:2], dtype=bool)
    r, c = np.clip(p[..., 0], 0, h - 1), np.clip(p[..., 1], 0, w - 1)
    wall[inside] = scene.kind[r[inside], c[inside]] == WALL
    for t, i in zip(*np.nonzero(wall)):
        bad.append((int(t), int(i), "on a wall"))
    dr, dc = np.diff(r, axis=0), np.diff(c, axis=0)
    for t, i in zip(*np.nonzero((np.abs(dr) > 1) | (np.abs(dc) > 1))):
        bad.append((int(t), int(i), "a jump of more than one cell"))
    diag = (np.abs(dr) == 1) & (np.abs(dc) == 1)
    cut = diag & ((scene.kind[r[:-1] + dr * diag, c[:-1]] == WALL)
                  | (scene.kind[r[:-1], c[:-1] + dc * diag] == WALL))
    for t, i in zip(*np.nonzero(cut)):
        bad.append((int(t), int(i), "a diagonal that cuts a wall's corner"))
    if check_moves(moves) == 4:
        for t, i in zip(*np.nonzero(diag & ~cut)):
            bad.append((int(t), int(i), "a diagonal step on the 4-connected model"))
    return sorted(bad)


def grid_graph(scene, moves=8):
    """``(graph, index)``: the free cells' moves on the model ``moves`` as a sparse matrix
    of their costs (scipy; 4: a step costs 1, up, down, left or right; 8: and diagonals of
    sqrt 2 that cut no wall's corner), and each cell's node (-1 on a wall)."""
    from scipy.sparse import coo_matrix

    free = scene.kind != WALL
    h, w = free.shape
    index = np.full(free.shape, -1, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, cost = [], [], []
    steps = [(1, 0), (0, 1)] + ([(1, 1), (1, -1)] if check_moves(moves) == 8 else [])
    for dr, dc in steps:
        r, c = np.nonzero(free)
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        r, c, rr, cc = r[ok], c[ok], rr[ok], cc[ok]
        ok = free[rr, cc]
        if dr and dc:                                     # no corner cut
            ok &= free[rr, c] & free[r, cc]
        rows.append(index[r[ok], c[ok]])
        cols.append(index[rr[ok], cc[ok]])
        cost.append(np.full(int(ok.sum()), np.sqrt(2.0) if dr and dc else 1.0))
    n = int(free.sum())
    graph = coo_matrix((np.concatenate(cost), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsr()
    return graph, index


def shortest_costs(scene, starts, goals, moves=8):
    """Each robot's cost alone from its start to its goal on the model ``moves``
    (:func:`grid_graph`): scipy's Dijkstra from each distinct goal; inf where there is no
    path."""
    from scipy.sparse.csgraph import dijkstra

    graph, index = grid_graph(scene, moves)
    starts, goals = np.asarray(starts).reshape(-1, 2), np.asarray(goals).reshape(-1, 2)
    distinct, which = np.unique(index[goals[:, 0], goals[:, 1]], return_inverse=True)
    far = dijkstra(graph, directed=False, indices=distinct)
    return far[which.ravel(), index[starts[:, 0], starts[:, 1]]]


def shortest_grid_paths(scene, starts, goals, moves=8, graph=None):
    """Each robot's cheapest path from its start to its goal on the model ``moves``
    (:func:`grid_graph`; one Dijkstra tree per distinct goal, walked back from every start at
    once), or on ``graph``: a ``(graph, index)`` pair as :func:`grid_graph` returns, or a
    ``(graph, index, points)`` triple whose nodes are the ``points`` (``(n, 2)``; ``index``
    each cell's node).  A list of ``(k, 2)`` int ``(row, col)`` cells (or ``points``) from the
    start to the goal, ``None`` where there is no path."""
    from scipy.sparse.csgraph import dijkstra

    graph, index, *points = grid_graph(scene, moves) if graph is None else graph
    cells = points[0] if points else np.argwhere(index >= 0)
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    goals = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
    node, goal = index[starts[:, 0], starts[:, 1]], index[goals[:, 0], goals[:, 1]]
    if not len(node) or (goal < 0).all():
        return [None] * len(node)
    distinct, tree = np.unique(np.maximum(goal, 0), return_inverse=True)
    _, pred = dijkstra(graph, directed=False, indices=distinct, return_predecessors=True)
    pred = pred.reshape(len(distinct), -1)
    tree = tree.ravel()
    ok = (goal >= 0) & ((node == goal) | ((node >= 0) & (pred[tree, np.maximum(node, 0)] >= 0)))
    walk = [np.where(ok, node, goal)]
    while (walk[-1] != goal).any():                    # every start one step on, together
        now = walk[-1]
        walk.append(np.where(now == goal, goal, pred[tree, now]))
    steps = np.stack(walk)                             # (T, n) nodes, each goal at the end
    return [cells[steps[:int(np.argmax(steps[:, i] == goal[i])) + 1, i]] if ok[i] else None
            for i in range(len(node))]
