"""The exact any-angle shortest path of a point robot on a grid map: the yardstick for curves.

Independent of the package's kernels: integers, numpy and (when it is installed) numba.  The
walls are the union of their squares, the outside of the grid included (cell ``(r, c)`` is
``[r - 1/2, r + 1/2] x [c - 1/2, c + 1/2]``): a path may not enter the union's inside, run
along a *seam* (a face two wall squares share) or pass through a *closed* vertex (three or
four wall squares around it) or a *pinch* (two diagonal ones); it may graze a lone corner
or a face with free space on its other side.

A shortest path is a polyline that turns only at *convex corners* (grid vertices with
exactly one wall square of the four around them), and only *tautly*: the corner's square
lies inside the turn; and between two of its turns it runs along a line tangent to both
corners' squares.  So A* over the *reduced* visibility graph -- the convex corners, an edge
wherever two see each other along such a line -- with the start and the goal, the Euclidean
distance to the goal as its heuristic and taut turns only, is exact.
:func:`visibility_graph` makes that graph once a map (every pair of corners tested:
maze512's 95,899 edges in 14 s with numba), and each query then follows its edges (0.015 s a
query there, against 24 s for a search that tested every corner at each step).  Sight is
decided exactly in integers: the segment is walked from cell to cell in doubled coordinates
(cell centres odd, vertices even), each cell entered must be free, each vertex passed open,
each face run along not a seam.

    python bench/anyangle.py [--queries 200] [--big-queries 200] [--out bench/results]

:func:`shortest` answers one query; :func:`brute_force` builds the whole visibility graph
(every pair of nodes tested) and runs scipy's Dijkstra on it, for the tests to hold the
search against.
"""

import heapq
import math

import numpy as np

try:                                       # compiled where numba is installed; plain otherwise
    from numba import njit
except ImportError:                        # pragma: no cover - CI may lack numba
    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


def padded(walls):
    """``walls`` (bool ``(H, W)``) in a ring of wall: the outside of the grid is wall."""
    return np.pad(np.asarray(walls, dtype=bool), 1, constant_values=True)


@njit(cache=True)
def _wall(pad, r, c):
    return pad[r + 1, c + 1]


@njit(cache=True)
def _closed(pad, i, j):
    """Whether vertex ``(i, j)`` (the top-left corner of cell ``(i, j)``) is closed: three or
    four wall squares around it, or two diagonal ones (a pinch)."""
    a, b = _wall(pad, i - 1, j - 1), _wall(pad, i - 1, j)
    c, d = _wall(pad, i, j - 1), _wall(pad, i, j)
    n = int(a) + int(b) + int(c) + int(d)
    return n >= 3 or (n == 2 and a == d)


@njit(cache=True)
def sees(pad, py, px, qy, qx):
    """Whether the segment between the doubled points ``(py, px)`` and ``(qy, qx)`` (cell
    ``(r, c)``'s centre is ``(2r + 1, 2c + 1)``, vertex ``(i, j)`` is ``(2i, 2j)``; each end a
    centre or a vertex) keeps out of the walls' union and its closed vertices."""
    dy, dx = qy - py, qx - px
    sy = 1 if dy > 0 else (-1 if dy < 0 else 0)
    sx = 1 if dx > 0 else (-1 if dx < 0 else 0)
    ay, ax = abs(dy), abs(dx)
    if ay == 0 and ax == 0:
        return True
    if ay == 0 or ax == 0:                          # along a row or a column
        if ay == 0:                                 # swap the axes: walk along y
            return _sees_straight(pad, px, py, qx, True)
        return _sees_straight(pad, py, px, qy, False)
    # the cell whose open inside the segment starts in
    if py % 2 == 1:
        r, ey = (py - 1) // 2, 1
    else:
        r, ey = py // 2 - (1 if sy < 0 else 0), 2
    if px % 2 == 1:
        c, ex = (px - 1) // 2, 1
    else:
        c, ex = px // 2 - (1 if sx < 0 else 0), 2
    if _wall(pad, r, c):
        return False
    # ex, ey: the distance along each axis to the next grid line; crossings in t-order
    while ex < ax or ey < ay:
        cx, cy = ex * ay, ey * ax                   # t of each crossing, times ax * ay
        if cx == cy:                                # through a vertex
            i, j = (py + sy * ey) // 2, (px + sx * ex) // 2
            if _closed(pad, i, j):
                return False
            r += sy
            c += sx
            ex += 2
            ey += 2
        elif cx < cy:
            c += sx
            ex += 2
        else:
            r += sy
            ey += 2
        if _wall(pad, r, c):
            return False
    return True


@njit(cache=True)
def _sees_straight(pad, p, fixed, q, transposed):
    """A segment along one axis: ``p -> q`` on it, the other coordinate ``fixed`` (doubled);
    ``transposed``: the axis is the columns (then cells are ``(fixed cell, k)``)."""
    s = 1 if q > p else -1
    if fixed % 2 == 1:                              # through the cells' insides
        f = (fixed - 1) // 2
        k0 = (p - 1) // 2 if p % 2 == 1 else p // 2 - (1 if s < 0 else 0)
        k1 = (q - 1) // 2 if q % 2 == 1 else q // 2 - (1 if s > 0 else 0)
        k = k0
        while True:
            if (_wall(pad, f, k) if transposed else _wall(pad, k, f)):
                return False
            if k == k1:
                return True
            k += s
    f = fixed // 2                                  # along a grid line: faces and vertices
    k = p
    while k != q:
        k += s
        if k % 2 == 1:                              # a face: a seam if both sides are wall
            m = (k - 1) // 2
            if transposed:
                if _wall(pad, f - 1, m) and _wall(pad, f, m):
                    return False
            elif _wall(pad, m, f - 1) and _wall(pad, m, f):
                return False
        elif k != q:                                # a vertex strictly inside
            if (_closed(pad, f, k // 2) if transposed else _closed(pad, k // 2, f)):
                return False
    return True


def corners(walls):
    """The convex corners, ``(k, 4)`` int: doubled ``(y, x)`` and the direction ``(qy, qx)``
    from the corner into its one wall square."""
    pad = padded(walls)
    h, w = np.asarray(walls).shape
    a, b = pad[:h + 1, :w + 1], pad[:h + 1, 1:w + 2]       # around vertex (i, j): up-left, up-right
    c, d = pad[1:h + 2, :w + 1], pad[1:h + 2, 1:w + 2]     # down-left, down-right
    one = (a.astype(int) + b + c + d) == 1
    i, j = np.nonzero(one)
    qy = np.where(a[i, j] | b[i, j], -1, 1)
    qx = np.where(a[i, j] | c[i, j], -1, 1)
    return np.stack([2 * i, 2 * j, qy, qx], axis=1).astype(np.int64)


@njit(cache=True)
def _taut(ay, ax, qy, qx, by, bx):
    """Whether the wedge of direction ``(qy, qx)`` lies inside the turn between the rays
    ``a`` (back to the parent) and ``b`` (on to the next node): a taut turn."""
    cab = ay * bx - ax * by
    if cab == 0:
        return False
    return (ay * qx - ax * qy) * cab > 0 and (qy * bx - qx * by) * cab > 0


@njit(cache=True)
def _tangent(dy, dx, qy, qx):
    """Whether the line through a convex corner in direction ``(dy, dx)`` keeps out of the
    corner's square (direction ``(qy, qx)`` into it) on both sides of the corner."""
    return dy * dx * qy * qx <= 0


@njit(cache=True)
def _bitangent_edges(pad, nodes):
    """The reduced visibility graph of the convex corners, as CSR ``(indptr, indices)``:
    ``i - j`` wherever the two see each other along a line tangent to both corners' squares
    (a shortest path uses no other edge between two corners it turns at)."""
    n = nodes.shape[0]
    count = np.zeros(n, dtype=np.int64)
    pairs = [(0, 0)]
    pairs.pop()
    for i in range(n):
        iy, ix, iqy, iqx = nodes[i, 0], nodes[i, 1], nodes[i, 2], nodes[i, 3]
        for j in range(i + 1, n):
            dy, dx = nodes[j, 0] - iy, nodes[j, 1] - ix
            if not (_tangent(dy, dx, iqy, iqx) and _tangent(dy, dx, nodes[j, 2], nodes[j, 3])):
                continue
            if sees(pad, iy, ix, nodes[j, 0], nodes[j, 1]):
                pairs.append((i, j))
                count[i] += 1
                count[j] += 1
    indptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        indptr[i + 1] = indptr[i] + count[i]
    indices = np.empty(indptr[n], dtype=np.int64)
    fill = indptr[:-1].copy()
    for i, j in pairs:
        indices[fill[i]] = j
        fill[i] += 1
        indices[fill[j]] = i
        fill[j] += 1
    return indptr, indices


def visibility_graph(walls, nodes=None):
    """``(nodes, indptr, indices)``: the convex corners (:func:`corners`) and their reduced
    visibility graph (:func:`_bitangent_edges`), made once a map for :func:`shortest_path`
    to search many queries in (every pair of corners tested: a minute or so on a 512^2 map
    with numba, far more in plain Python)."""
    nodes = corners(walls) if nodes is None else nodes
    indptr, indices = _bitangent_edges(padded(walls), nodes)
    return nodes, indptr, indices


@njit(cache=True)
def _search(pad, nodes, indptr, indices, sy, sx, gy, gx):
    """A* from the doubled start to the doubled goal over the corners ``nodes``
    (:func:`corners`) and their reduced visibility graph ``(indptr, indices)``
    (:func:`_bitangent_edges`): the start's successors are the corners it sees along a line
    tangent to their squares, a corner's are its edges' other ends, each taken where the
    turn is taut and it improves on that corner's cost.  The length in doubled units
    (``inf`` where the goal cannot be reached), the corners the path turns at (indices, from
    the start on) and the nodes expanded."""
    n = nodes.shape[0]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    if sees(pad, sy, sx, gy, gx):
        return math.hypot(gy - sy, gx - sx), np.zeros(0, dtype=np.int64), 0
    heap = [(math.hypot(gy - sy, gx - sx), -1)]
    heap.pop()
    for k in range(n):
        dy, dx = nodes[k, 0] - sy, nodes[k, 1] - sx
        if _tangent(dy, dx, nodes[k, 2], nodes[k, 3]) and sees(pad, sy, sx, nodes[k, 0],
                                                               nodes[k, 1]):
            g[k] = math.hypot(dy, dx)
            heapq.heappush(heap, (g[k] + math.hypot(gy - nodes[k, 0], gx - nodes[k, 1]), k))
    best, last, expanded = np.inf, -1, 0
    while len(heap) > 0:
        f, u = heapq.heappop(heap)
        if f >= best:
            break
        if done[u]:
            continue
        done[u] = True
        expanded += 1
        uy, ux, gu, qy, qx = nodes[u, 0], nodes[u, 1], g[u], nodes[u, 2], nodes[u, 3]
        p = parent[u]
        py, px = (sy, sx) if p < 0 else (nodes[p, 0], nodes[p, 1])
        ay, ax = py - uy, px - ux
        to_goal = gu + math.hypot(gy - uy, gx - ux)
        if to_goal < best and _taut(ay, ax, qy, qx, gy - uy, gx - ux) \
                and sees(pad, uy, ux, gy, gx):
            best, last = to_goal, u
        for e in range(indptr[u], indptr[u + 1]):
            k = indices[e]
            if done[k]:
                continue
            dy, dx = nodes[k, 0] - uy, nodes[k, 1] - ux
            d = math.hypot(dy, dx)
            if gu + d >= g[k] or not _taut(ay, ax, qy, qx, dy, dx):
                continue
            g[k] = gu + d
            parent[k] = u
            heapq.heappush(heap, (g[k] + math.hypot(gy - nodes[k, 0], gx - nodes[k, 1]), k))
    turns = []
    while last >= 0:
        turns.append(last)
        last = parent[last]
    return best, np.array(turns[::-1], dtype=np.int64), expanded


def shortest_path(walls, start, goal, graph=None):
    """``(length, points)``: the exact any-angle length (cells) from cell ``start``'s centre
    to ``goal``'s and the path, ``(k, 2)`` float ``(row, col)`` from the start through each
    corner it turns at to the goal; ``(inf, None)`` where there is none.  ``graph``: the
    map's :func:`visibility_graph`, made here when not given (pass it for many queries)."""
    pad = padded(walls)
    nodes, indptr, indices = visibility_graph(walls) if graph is None else graph
    (r0, c0), (r1, c1) = (int(v) for v in start), (int(v) for v in goal)
    if pad[r0 + 1, c0 + 1] or pad[r1 + 1, c1 + 1]:
        raise ValueError(f"start {start} or goal {goal} is on a wall")
    length, turns, _ = _search(pad, nodes, indptr, indices,
                               2 * r0 + 1, 2 * c0 + 1, 2 * r1 + 1, 2 * c1 + 1)
    if not math.isfinite(length):
        return math.inf, None
    corner = nodes[turns, :2] / 2.0 - 0.5                      # doubled vertex -> (row, col)
    return length / 2.0, np.vstack([[r0, c0], corner.reshape(-1, 2), [r1, c1]]).astype(float)


def shortest(walls, start, goal, graph=None):
    """The exact any-angle length (cells) of :func:`shortest_path`."""
    return shortest_path(walls, start, goal, graph)[0]


def brute_force(walls, start, goal):
    """The same length by the whole visibility graph (every pair of the start, the goal and
    the convex corners tested, no taut pruning) and scipy's Dijkstra: slow, for tests."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    pad = padded(walls)
    pts = [(2 * start[0] + 1, 2 * start[1] + 1), (2 * goal[0] + 1, 2 * goal[1] + 1)]
    pts += [(int(y), int(x)) for y, x, _, _ in corners(walls)]
    rows, cols, vals = [], [], []
    for a in range(len(pts)):
        for b in range(a + 1, len(pts)):
            if sees(pad, *pts[a], *pts[b]):
                rows.append(a)
                cols.append(b)
                vals.append(math.hypot(pts[a][0] - pts[b][0], pts[a][1] - pts[b][1]) / 2.0)
    graph = coo_matrix((vals, (rows, cols)), shape=(len(pts), len(pts))).tocsr()
    return float(dijkstra(graph, directed=False, indices=0)[1])


MAPS = [("maze-128-128-10", "maze-128-128-10-even-2.scen"),
        ("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-even-3.scen"),
        ("rmtst01", "rmtst01.map.scen"), ("random512-20-0", "random512-20-0.map.scen"),
        ("maze512-1-1", "maze512-1-1.map.scen")]


def ratios(key, values):
    """``{key}_median``, ``{key}_p95`` and ``{key}_max`` of ``values`` (none if empty)."""
    if not len(values):
        return {}
    return {f"{key}_median": float(np.median(values)),
            f"{key}_p95": float(np.percentile(values, 95)), f"{key}_max": float(max(values))}


def ratio_cell(row, key):
    """A table's "median / p95 / max" of :func:`ratios` in ``row``."""
    return f"{row[key + '_median']:.4f} / {row[key + '_p95']:.4f} / {row[key + '_max']:.4f}"


def spread(queries, k):
    """``k`` of ``queries`` spread evenly over the file (its buckets run short to long)."""
    if k >= len(queries):
        return list(queries)
    return [queries[int(i)] for i in np.linspace(0, len(queries) - 1, k).round()]


def main():
    """The yardstick: per shared map, queries spread over its ``.scen``; the exact length
    beside the octile optimum, the streamline's (``plan(smooth=True)``) and the taut
    curve's (``shorten=True``), medians and 95th percentiles of the ratios."""
    import argparse
    import json
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root))
    import lbbc_taichi as lt
    from lbbc_taichi.agents import curves as cv
    from lbbc_taichi.files import write_text
    from lbbc_taichi.scenarios import by_goal

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=200, help="per map of under 10^5 cells")
    ap.add_argument("--big-queries", type=int, default=200, help="per 512^2 map")
    ap.add_argument("--out", default=str(root / "bench" / "results"))
    a = ap.parse_args()
    lt.init("cpu")
    data, rows = root / "tests" / "data" / "movingai", []
    tiny = np.zeros((3, 3), dtype=bool)                        # numba compiles here, untimed
    shortest(tiny, (0, 0), (2, 2))
    for name, scen in MAPS:
        scene = lt.load_scene(data / f"{name}.map")
        walls = scene.kind == lt.WALL
        every = [q for q in lt.load_scenarios(data / scen) if q.optimal_length > 0]
        queries = spread(every, a.big_queries if walls.size >= 10**5 else a.queries)
        if not queries:
            continue
        t0 = time.perf_counter()
        graph = visibility_graph(walls)
        t_graph = time.perf_counter() - t0
        nodes = graph[0]
        groups = by_goal(range(len(queries)), queries)
        fields = lt.solve_many(scene, [g for g, _ in groups])
        ratio = {"octile": [], "curve": [], "taut": []}
        t_exact = 0.0
        for (goal, members), field in zip(groups, fields):
            taut = lt.plan(scene.with_goal(goal), field, starts=[q.start for _, q in members],
                           smooth=True, shorten=True)
            curve = lt.plan(scene.with_goal(goal), field, starts=[q.start for _, q in members],
                            smooth=True)
            for k, (_, q) in enumerate(members):
                t0 = time.perf_counter()
                exact = shortest(walls, q.start, q.goal, graph=graph)
                t_exact += time.perf_counter() - t0
                ratio["octile"].append(q.optimal_length / exact)
                for key, r in (("curve", curve), ("taut", taut)):
                    if r.curve_status[k] == "reached":
                        ratio[key].append(cv.length(r.curves[k]) / exact)
        row = {"map": name, "queries": len(queries), "corners": len(nodes),
               "graph_edges": len(graph[2]) // 2, "graph_seconds": t_graph,
               "exact_seconds_per_query": t_exact / len(queries)}
        for key, v in ratio.items():
            row |= {f"{key}_reached": len(v)} | ratios(key, v)
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = Path(a.out)
    write_text(out / "anyangle.json", json.dumps(rows, indent=1) + "\n")
    lines = ["# Curves against the exact any-angle optimum", "",
             f"`python bench/anyangle.py --queries {a.queries} --big-queries {a.big_queries}` "
             "(cpu; the default log field by direct). Per shared map, queries spread evenly "
             "over its .scen (short to long); the exact length by A* over the reduced "
             "visibility graph of the convex corners (bitangent edges, made once a map), "
             "taut turns only (this file, independent of the kernels; the union-of-squares "
             "wall rule; numba). Ratios to it, median / p95 / max:", "",
             "| map | queries | corners | bitangent edges (s to make) | octile | streamline | taut "
             "| exact s / query |", "|---|---:|---:|---:|---|---|---|---:|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['queries']} | {r['corners']:,} | {r['graph_edges']:,} "
                     f"({r['graph_seconds']:.1f}) | {ratio_cell(r, 'octile')} | "
                     f"{ratio_cell(r, 'curve')} ({r['curve_reached']}) | {ratio_cell(r, 'taut')} "
                     f"({r['taut_reached']}) | {r['exact_seconds_per_query']:.3f} |")
    write_text(out / "anyangle.md", "\n".join(lines) + "\n")
    print(f"wrote {out / 'anyangle.md'}")


if __name__ == "__main__":
    main()
