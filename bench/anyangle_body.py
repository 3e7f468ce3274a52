"""The exact shortest path of a round body on a grid map: the yardstick for curves with a radius.

A body of radius ``r`` (cells) keeps its centre at least ``r`` from every wall square, the
outside of the grid included (cell ``(row, col)`` is the square of side 1 about
``(row, col)``): its centre moves in the free space that the walls grown by ``r`` leave.
That space's boundary is made of straight pieces (the faces, moved out by ``r``) and, where
the walls have a *convex corner* (a grid vertex with exactly one wall square of the four
around it; :func:`anyangle.corners`), a quarter circle of radius ``r`` about the corner,
on the side away from its square.  A shortest path is made of straight segments tangent to
those quarter circles and arcs along them: it leaves a circle where it arrived, turning
the same way round it, and never bends anywhere else.  So A* over the *tangent graph* is
exact: nodes are the points where a common tangent of two corners' circles (two outer and
two crossing ones a pair) touches them, edges are the clear tangent segments and the arcs
between a circle's arrival and departure points; the start and the goal join it by their
tangents to each circle, and by the straight segment between them when that is clear.

Clearance is decided exactly, in floating point with a tolerance of 1e-9 cells: a segment
is clear when its distance to every wall square near it (cells within ``r + 3/4`` of points
spaced half a cell along it) is at least ``r``; an arc when its distance to each wall square
near its corner is, found at the arc's ends, where it crosses a square's edge lines and
where it points at a square's corner (between them the distance is monotone).  Independent
of the package's kernels, numpy and (when it is installed) numba.

    python bench/anyangle_body.py [--queries 200] [--radius 0.5 1] [--out bench/results]

:func:`tangent_graph` makes a map's graph for a radius once (every pair of convex corners
tested), :func:`shortest_path` answers a query in it, :func:`approximate` finds the same
length by Dijkstra over a fine polygon about each quarter circle (for the tests).
"""

import heapq
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from anyangle import corners, njit  # noqa: E402

TOL = 1e-9          # cells: a distance at least r - TOL keeps r
HALF_PI = 0.5 * math.pi


@njit(cache=True)
def _wall(walls, i, j):
    h, w = walls.shape
    return i < 0 or j < 0 or i >= h or j >= w or walls[i, j]


@njit(cache=True)
def _point_box(px, py, i, j):
    """The distance from ``(px, py)`` (x the column, y the row) to cell ``(i, j)``'s square."""
    dx = max(j - 0.5 - px, 0.0, px - j - 0.5)
    dy = max(i - 0.5 - py, 0.0, py - i - 0.5)
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _segment_point(ax, ay, bx, by, px, py):
    ux, uy = bx - ax, by - ay
    n = ux * ux + uy * uy
    t = 0.0 if n == 0.0 else min(1.0, max(0.0, ((px - ax) * ux + (py - ay) * uy) / n))
    return math.hypot(ax + t * ux - px, ay + t * uy - py)


@njit(cache=True)
def _segment_box(ax, ay, bx, by, i, j):
    """The distance from segment ``a b`` to cell ``(i, j)``'s square: 0 where they meet
    (Liang-Barsky), else the least of the ends' distances to the square and the square's
    corners' distances to the segment."""
    x0, x1, y0, y1 = j - 0.5, j + 0.5, i - 0.5, i + 0.5
    t0, t1 = 0.0, 1.0
    meets = True
    for p, q in ((-(bx - ax), ax - x0), (bx - ax, x1 - ax),
                 (-(by - ay), ay - y0), (by - ay, y1 - ay)):
        if p == 0.0:
            if q < 0.0:
                meets = False
        else:
            t = q / p
            if p < 0.0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    if meets and t0 <= t1:
        return 0.0
    d = min(_point_box(ax, ay, i, j), _point_box(bx, by, i, j))
    for cx in (x0, x1):
        for cy in (y0, y1):
            d = min(d, _segment_point(ax, ay, bx, by, cx, cy))
    return d


@njit(cache=True)
def _crosses_wall(walls, ax, ay, bx, by):
    """Whether the segment enters a wall cell (a grid walk, Amanatides-Woo): a quick test
    that only rejects segments no body could follow."""
    i, j = int(math.floor(ay + 0.5)), int(math.floor(ax + 0.5))
    i1, j1 = int(math.floor(by + 0.5)), int(math.floor(bx + 0.5))
    dx, dy = bx - ax, by - ay
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    tdx = abs(1.0 / dx) if dx != 0.0 else math.inf
    tdy = abs(1.0 / dy) if dy != 0.0 else math.inf
    tx = ((j + 0.5 * sx) - ax) / dx if dx != 0.0 else math.inf
    ty = ((i + 0.5 * sy) - ay) / dy if dy != 0.0 else math.inf
    for _ in range(abs(i1 - i) + abs(j1 - j) + 2):
        if _wall(walls, i, j):
            return True
        if i == i1 and j == j1:
            return False
        if tx < ty:
            j += sx
            tx += tdx
        else:
            i += sy
            ty += tdy
    return False


@njit(cache=True)
def segment_clear(walls, far, r, ax, ay, bx, by):
    """Whether the segment ``a b`` keeps at least ``r`` from every wall square.  ``far``:
    cells with no wall square within ``r + 1.25`` (Chebyshev) of them, where no check is
    needed."""
    if _crosses_wall(walls, ax, ay, bx, by):
        return False
    length = math.hypot(bx - ax, by - ay)
    n = int(math.ceil(length / 0.5))
    reach = r + 0.75
    h, w = walls.shape
    for k in range(n + 1):
        t = k / n if n > 0 else 0.0
        sx, sy = ax + t * (bx - ax), ay + t * (by - ay)
        ci, cj = int(math.floor(sy + 0.5)), int(math.floor(sx + 0.5))
        if 0 <= ci < h and 0 <= cj < w and far[ci, cj]:
            continue
        for i in range(int(math.ceil(sy - reach)), int(math.floor(sy + reach)) + 1):
            for j in range(int(math.ceil(sx - reach)), int(math.floor(sx + reach)) + 1):
                if _wall(walls, i, j) and _segment_box(ax, ay, bx, by, i, j) < r - TOL:
                    return False
    return True


@njit(cache=True)
def _arc_point(cx, cy, qx, qy, r, s):
    """The point at local angle ``s`` in [0, pi/2] of the quarter circle about corner
    ``(cx, cy)`` whose square lies in direction ``(qx, qy)``: ``s = 0`` along ``-qx``."""
    return cx - qx * r * math.cos(s), cy - qy * r * math.sin(s)


@njit(cache=True)
def arc_clear(walls, r, cx, cy, qx, qy, lo, hi):
    """Whether the quarter circle's arc between local angles ``lo <= hi`` keeps at least
    ``r`` from every wall square near the corner (the corner's own square is at ``r``)."""
    span = 2.0 * r + 1.0
    for i in range(int(math.ceil(cy - span)), int(math.floor(cy + span)) + 1):
        for j in range(int(math.ceil(cx - span)), int(math.floor(cx + span)) + 1):
            if not _wall(walls, i, j):
                continue
            cand = [lo, hi]
            for x in (j - 0.5, j + 0.5):                   # crossings of the edge lines
                c = (cx - x) / (qx * r)                    # cos s = (cx - x) / (qx r)
                if -1.0 <= c <= 1.0:
                    cand.append(math.acos(c))
            for y in (i - 0.5, i + 0.5):
                c = (cy - y) / (qy * r)
                if -1.0 <= c <= 1.0:
                    cand.append(math.asin(c))
            for x in (j - 0.5, j + 0.5):                   # pointing at a corner
                for y in (i - 0.5, i + 0.5):
                    cand.append(math.atan2(-qy * (y - cy), -qx * (x - cx)))
            for s in cand:
                if lo <= s <= hi:
                    px, py = _arc_point(cx, cy, qx, qy, r, s)
                    if _point_box(px, py, i, j) < r - TOL:
                        return False
    return True


@njit(cache=True)
def _local(cx, cy, qx, qy, px, py):
    """The local angle of point ``p`` on the corner's quarter circle, or -1 where ``p`` is
    off its quarter (on the corner's square's side)."""
    vx, vy = (px - cx) * -qx, (py - cy) * -qy
    if vx < -TOL or vy < -TOL:
        return -1.0
    return math.atan2(max(vy, 0.0), max(vx, 0.0))


@njit(cache=True)
def _turn(qx, qy, sense):
    """+1 where going round the corner with ``sense`` (+1: the circle on the left, the
    angle growing) raises the local angle, else -1."""
    return sense * qx * qy


@njit(cache=True)
def _point_tangent(px, py, cx, cy, r, sense, towards):
    """The tangent point on the circle about ``c`` of the line from ``p`` (``towards``) or
    to ``p`` (not ``towards``) that goes round it with ``sense``; ``(nan, nan, 0)`` where
    ``p`` is inside the circle.  Returns the point and the segment's length."""
    dx, dy = cx - px, cy - py
    d = math.hypot(dx, dy)
    if d < r:
        return math.nan, math.nan, 0.0
    length = math.sqrt(max(d * d - r * r, 0.0))
    a = math.asin(min(r / d, 1.0)) * (-sense if towards else sense)
    ux, uy = dx / d, dy / d                 # the travel's direction t: u turned by a,
    tx, ty = ux * math.cos(a) - uy * math.sin(a), ux * math.sin(a) + uy * math.cos(a)
    if not towards:                         # and reversed when the segment leaves c
        tx, ty = -tx, -ty
    return cx + sense * r * ty, cy - sense * r * tx, length   # c - sense r perp(t)


@njit(cache=True)
def _pair_tangent(ax, ay, bx, by, r, sa, sb):
    """The common tangent from the circle about ``a`` (left round with ``sa``) to the one
    about ``b`` (``sb``): its two touching points and length; nan where there is none."""
    dx, dy = bx - ax, by - ay
    d = math.hypot(dx, dy)
    ux, uy = dx / d, dy / d
    if sa == sb:
        tx, ty, length = ux, uy, d
    else:
        if d < 2.0 * r:
            return math.nan, math.nan, math.nan, math.nan, 0.0
        length = math.sqrt(max(d * d - 4.0 * r * r, 0.0))
        c, s = length / d, 2.0 * r / d * sa
        tx, ty = ux * c - uy * s, ux * s + uy * c
    nx, ny = -ty, tx
    return ax - sa * r * nx, ay - sa * r * ny, bx - sb * r * nx, by - sb * r * ny, length


def far_cells(walls, r):
    """``far`` of :func:`segment_clear`: no wall square (the outside included) within
    Chebyshev ``ceil(r + 1.25)`` cells."""
    from scipy.ndimage import binary_dilation

    k = int(math.ceil(r + 1.25))
    pad = np.pad(np.asarray(walls, dtype=bool), k, constant_values=True)
    near = binary_dilation(pad, structure=np.ones((2 * k + 1, 2 * k + 1), dtype=bool))
    return ~near[k:-k, k:-k]


@njit(cache=True)
def _edges(walls, far, r, cx, cy, qx, qy):
    """Every clear tangent segment between two corners' quarter circles, both ways:
    ``(from, sense_from, local_from, to, sense_to, local_to, length)`` rows."""
    n = cx.shape[0]
    out = [(0, 0, 0.0, 0, 0, 0.0, 0.0)]
    out.pop()
    for a in range(n):
        for b in range(a + 1, n):
            for sa in (-1, 1):
                for sb in (-1, 1):
                    pax, pay, pbx, pby, length = _pair_tangent(cx[a], cy[a], cx[b], cy[b], r,
                                                               sa, sb)
                    if math.isnan(pax):                  # crossing circles that overlap
                        continue
                    la = _local(cx[a], cy[a], qx[a], qy[a], pax, pay)
                    if la < 0.0:
                        continue
                    lb = _local(cx[b], cy[b], qx[b], qy[b], pbx, pby)
                    if lb < 0.0:
                        continue
                    if not segment_clear(walls, far, r, pax, pay, pbx, pby):
                        continue
                    out.append((a, sa, la, b, sb, lb, length))
                    out.append((b, -sb, lb, a, -sa, la, length))     # the way back
    return out


def tangent_graph(walls, r):
    """The map's tangent graph for radius ``r`` (cells), a dict: the radius, the walls and
    :func:`far_cells`; the corners as float ``(k, 4)`` (x, y, qx, qy); and the directed
    tangent segments (:func:`_edges`) in CSR by the node they leave (node = 2 corner +
    (sense > 0)): ``indptr``, the node each reaches (``to``), the local angles it leaves and
    arrives at and its ``length``."""
    walls = np.ascontiguousarray(walls, dtype=np.bool_)
    c = corners(walls)
    cx, cy = c[:, 1] / 2.0 - 0.5, c[:, 0] / 2.0 - 0.5
    qx, qy = c[:, 3].astype(np.float64), c[:, 2].astype(np.float64)
    far = far_cells(walls, r)
    rows = _edges(walls, far, float(r), cx, cy, qx, qy)
    e = np.array(rows, dtype=np.float64).reshape(-1, 7)
    node = (2 * e[:, 0] + (e[:, 1] > 0)).astype(np.int64)          # circle and sense
    order = np.argsort(node, kind="stable")
    e, node = e[order], node[order]
    indptr = np.searchsorted(node, np.arange(2 * len(cx) + 1)).astype(np.int64)
    return {"r": float(r), "walls": walls, "far": far,
            "corners": np.stack([cx, cy, qx, qy], axis=1), "indptr": indptr,
            "to": (2 * e[:, 3] + (e[:, 4] > 0)).astype(np.int64), "local_from": e[:, 2].copy(),
            "local_to": e[:, 5].copy(), "length": e[:, 6].copy()}


@njit(cache=True)
def _ends(walls, far, r, cor, px, py, towards):
    """The tangents from point ``p`` to (``towards``) or from it to each circle: rows
    ``(node, local, length)`` of the clear ones (node = 2 circle + (sense > 0))."""
    out = [(0, 0.0, 0.0)]
    out.pop()
    for k in range(cor.shape[0]):
        cx, cy, qx, qy = cor[k, 0], cor[k, 1], cor[k, 2], cor[k, 3]
        for sense in (-1, 1):
            tx, ty, length = _point_tangent(px, py, cx, cy, r, sense, towards)
            if math.isnan(tx):
                continue
            lc = _local(cx, cy, qx, qy, tx, ty)
            if lc < 0.0:
                continue
            if towards:
                ok = segment_clear(walls, far, r, px, py, tx, ty)
            else:
                ok = segment_clear(walls, far, r, tx, ty, px, py)
            if ok:
                out.append((2 * k + (1 if sense > 0 else 0), lc, length))
    return out


@njit(cache=True)
def _arc(walls, r, cor, node, lin, lout):
    """The arc's length round ``node``'s circle from local angle ``lin`` to ``lout``, or -1
    where the sense forbids it or a wall square is in its way."""
    k = node // 2
    sense = 1 if node % 2 == 1 else -1
    qx, qy = cor[k, 2], cor[k, 3]
    step = (lout - lin) * _turn(qx, qy, sense)
    if step < -1e-12:
        return -1.0
    lo, hi = min(lin, lout), max(lin, lout)
    if not arc_clear(walls, r, cor[k, 0], cor[k, 1], qx, qy, lo, hi):
        return -1.0
    return r * (hi - lo)


@njit(cache=True)
def _search(walls, far, r, cor, indptr, to, lfrom, lto, elen, sx, sy, gx, gy):
    """A* over the tangent graph from ``s`` to ``g`` (x, y): the length (``inf`` where none),
    the states on the way (edge ids; ids past the graph's are the start's tangents) from the
    start on, each state's node and local angle of arrival, and each node's local angle of
    its tangent to the goal (-1: none)."""
    if segment_clear(walls, far, r, sx, sy, gx, gy):
        return (math.hypot(gx - sx, gy - sy), np.zeros(0, dtype=np.int64),
                np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
    starts = _ends(walls, far, r, cor, sx, sy, True)
    goals = _ends(walls, far, r, cor, gx, gy, False)
    m = to.shape[0]
    ns = len(starts)
    goal_local = np.full(indptr.shape[0], -1.0)
    goal_len = np.zeros(indptr.shape[0])
    for node, lc, length in goals:        # one tangent a node and sense
        goal_local[node] = lc
        goal_len[node] = length
    state_node = np.empty(m + ns, dtype=np.int64)
    state_local = np.empty(m + ns)
    state_x = np.empty(m + ns)
    state_y = np.empty(m + ns)
    state_node[:m] = to
    state_local[:m] = lto
    for k in range(ns):
        state_node[m + k] = starts[k][0]
        state_local[m + k] = starts[k][1]
    for k in range(m + ns):
        c = state_node[k] // 2
        state_x[k], state_y[k] = _arc_point(cor[c, 0], cor[c, 1], cor[c, 2], cor[c, 3], r,
                                            state_local[k])
    g = np.full(m + ns, np.inf)
    parent = np.full(m + ns, -1, dtype=np.int64)
    done = np.zeros(m + ns, dtype=np.bool_)
    heap = [(0.0, 0)]
    heap.pop()
    for k in range(ns):
        g[m + k] = starts[k][2]
        heapq.heappush(heap, (g[m + k] + math.hypot(gx - state_x[m + k], gy - state_y[m + k]),
                              m + k))
    best, last = np.inf, -1
    while len(heap) > 0:
        f, u = heapq.heappop(heap)
        if f >= best:
            break
        if done[u]:
            continue
        done[u] = True
        node, lin = state_node[u], state_local[u]
        if goal_local[node] >= 0.0:
            arc = _arc(walls, r, cor, node, lin, goal_local[node])
            if arc >= 0.0 and g[u] + arc + goal_len[node] < best:
                best, last = g[u] + arc + goal_len[node], u
        for e in range(indptr[node], indptr[node + 1]):
            if done[e]:
                continue
            d = g[u] + elen[e]
            if d >= g[e]:
                continue
            arc = _arc(walls, r, cor, node, lin, lfrom[e])
            if arc < 0.0 or d + arc >= g[e]:
                continue
            g[e] = d + arc
            parent[e] = u
            heapq.heappush(heap, (g[e] + math.hypot(gx - state_x[e], gy - state_y[e]), e))
    way = []
    while last >= 0:
        way.append(last)
        last = parent[last]
    return best, np.array(way[::-1], dtype=np.int64), state_node, state_local, goal_local


def shortest_path(walls, start, goal, r, graph=None, arc_step=0.05):
    """``(length, points)``: the exact length (cells) from cell ``start``'s centre to
    ``goal``'s for a body of radius ``r``, and the path as ``(k, 2)`` float ``(row, col)``
    points with each arc sampled every ``arc_step`` radians; ``(inf, None)`` where there is
    none (or an end the body does not fit at).  ``graph``: the map's :func:`tangent_graph`
    for ``r``, made here when not given (pass it for many queries)."""
    graph = tangent_graph(walls, r) if graph is None else graph
    if graph["r"] != float(r):
        raise ValueError(f"the graph is for radius {graph['r']}, not {r}")
    w, far, cor = graph["walls"], graph["far"], graph["corners"]
    (r0, c0), (r1, c1) = (int(v) for v in start), (int(v) for v in goal)
    for i, j in ((r0, c0), (r1, c1)):
        if not segment_clear(w, far, float(r), float(j), float(i), float(j), float(i)):
            return math.inf, None
    length, way, node, local, goal_local = _search(
        w, far, float(r), cor, graph["indptr"], graph["to"], graph["local_from"],
        graph["local_to"], graph["length"], float(c0), float(r0), float(c1), float(r1))
    if not math.isfinite(length):
        return math.inf, None
    return length, _points(graph, way, node, local, goal_local, (r0, c0), (r1, c1), arc_step)


def _points(graph, way, node, local, goal_local, start, goal, arc_step):
    """The polyline of a path (:func:`_search`'s states ``way``, their ``node`` and arrival
    ``local`` angle, the nodes' ``goal_local``): the start, each circle's arc from its
    arrival to its departure point (sampled), the goal."""
    r, cor = graph["r"], graph["corners"]
    if len(way) == 0:
        return np.array([start, goal], dtype=float)
    pts = [np.array(start, dtype=float)]
    for k, u in enumerate(way):
        lin = local[u]
        lout = graph["local_from"][way[k + 1]] if k + 1 < len(way) else goal_local[node[u]]
        c = node[u] // 2
        n = max(1, int(math.ceil(abs(lout - lin) / arc_step)))
        for s in np.linspace(lin, lout, n + 1):
            x, y = _arc_point(*cor[c], r, s)
            pts.append(np.array([y, x]))
    pts.append(np.array(goal, dtype=float))
    return np.array(pts)


def clearance(walls, points, step=0.01):
    """The least distance (cells) from the polyline ``points`` (row, col) to a wall square
    (the outside included), by sampling every ``step`` cells against the wall squares within
    3 cells of each segment (numpy; independent of :func:`segment_clear`, for the tests):
    at most ``step / 2`` above the true one."""
    walls = np.asarray(walls, dtype=bool)
    h, w = walls.shape
    pad = np.pad(walls, 2, constant_values=True)
    wi, wj = np.nonzero(pad)
    wi, wj = wi - 2.0, wj - 2.0
    best = math.inf
    for (ay, ax), (by, bx) in zip(points[:-1], points[1:]):
        n = max(1, int(math.ceil(math.hypot(by - ay, bx - ax) / step)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        py, px = ay + t * (by - ay), ax + t * (bx - ax)
        near = ((wi >= min(ay, by) - 3) & (wi <= max(ay, by) + 3)          # the squares
                & (wj >= min(ax, bx) - 3) & (wj <= max(ax, bx) + 3))       # that can matter
        if not near.any():
            continue
        dy = np.maximum(np.abs(py - wi[near]) - 0.5, 0.0)
        dx = np.maximum(np.abs(px - wj[near]) - 0.5, 0.0)
        best = min(best, float(np.sqrt(dx * dx + dy * dy).min()))
    return best


def approximate(walls, start, goal, r, sides=16, step=0.01):
    """The length for radius ``r`` by Dijkstra over a visibility graph of the start, the
    goal and, about each convex corner, the vertices of a polygon of ``sides`` sides a turn
    drawn round the circle of radius ``r + step`` over the corner's quarter, every pair joined
    where :func:`clearance` (sampled every ``step``) finds it at least ``r + step / 2``
    from the walls, so truly clear.  Never shorter than the optimum; longer by about
    ``tan(pi/sides) / (pi/sides)`` on the arcs; slow, for tests."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    walls = np.asarray(walls, dtype=bool)
    delta = 2.0 * math.pi / sides
    rad = (r + step) / math.cos(delta / 2.0)      # its sides keep r + step from the corner
    pts = [tuple(map(float, start)), tuple(map(float, goal))]
    for y2, x2, qy, qx in corners(walls):
        cy, cx = y2 / 2.0 - 0.5, x2 / 2.0 - 0.5
        for s in np.linspace(0.0, HALF_PI, int(round(HALF_PI / delta)) + 1):
            pts.append((cy - qy * rad * math.sin(s), cx - qx * rad * math.cos(s)))
    keeps = lambda seg: clearance(walls, np.array(seg), step) >= r + step / 2  # noqa: E731
    ok = [keeps([p, p]) for p in pts]
    rows, cols, vals = [], [], []
    for a in range(len(pts)):
        for b in range(a + 1, len(pts)):
            if ok[a] and ok[b] and keeps([pts[a], pts[b]]):
                rows.append(a)
                cols.append(b)
                vals.append(math.dist(pts[a], pts[b]))
    graph = coo_matrix((vals, (rows, cols)), shape=(len(pts), len(pts))).tocsr()
    return float(dijkstra(graph, directed=False, indices=0)[1]) if ok[0] and ok[1] else math.inf


def main():
    """The yardstick for bodies: per shared map and radius, queries spread over its
    ``.scen`` (those whose ends the body fits at); the exact length beside the streamline's
    (``plan(smooth=True)`` on ``Scene.with_radius``) and the taut curve's (``shorten=True``),
    medians, 95th percentiles and maxima of the ratios, and how many curves came out shorter
    than the optimum (none, unless one of the two is wrong)."""
    import argparse
    import json
    import time

    from anyangle import MAPS, ratio_cell, ratios, spread

    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root))
    import lbbc_taichi as lt
    from lbbc_taichi.agents import curves as cv
    from lbbc_taichi.files import write_text
    from lbbc_taichi.scenarios import by_goal

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=200, help="per map and radius")
    ap.add_argument("--radius", type=float, nargs="+", default=[0.5, 1.0])
    ap.add_argument("--maps", nargs="*", help="only these of the shared maps")
    ap.add_argument("--out", default=str(root / "bench" / "results"))
    a = ap.parse_args()
    lt.init("cpu")
    data, rows = root / "tests" / "data" / "movingai", []
    shortest_path(np.zeros((3, 3), dtype=bool), (0, 0), (2, 2), 0.5)   # numba compiles here
    for name, scen in MAPS:
        if a.maps and name not in a.maps:
            continue
        base = lt.load_scene(data / f"{name}.map")
        walls = base.kind == lt.WALL
        for r in a.radius:
            scene = base.with_radius(r)
            fits = [q for q in lt.load_scenarios(data / scen) if q.optimal_length > 0
                    and scene.kind[q.start] != lt.WALL and scene.kind[q.goal] != lt.WALL]
            queries = spread(fits, a.queries)
            if not queries:
                print(f"{name}: no query whose ends a body of radius {r:g} fits", flush=True)
                continue
            t0 = time.perf_counter()
            graph = tangent_graph(walls, r)
            t_graph = time.perf_counter() - t0
            groups = by_goal(range(len(queries)), queries)
            fields = lt.solve_many(scene, [g for g, _ in groups])
            ratio = {"curve": [], "taut": []}
            below = unreached = 0
            t_exact = 0.0
            for (goal, members), field in zip(groups, fields):
                starts = [q.start for _, q in members]
                curve = lt.plan(scene.with_goal(goal), field, starts=starts, smooth=True)
                taut = lt.plan(scene.with_goal(goal), field, starts=starts, smooth=True,
                               shorten=True)
                for k, (_, q) in enumerate(members):
                    t0 = time.perf_counter()
                    exact, _ = shortest_path(walls, q.start, q.goal, r, graph=graph)
                    t_exact += time.perf_counter() - t0
                    for key, res in (("curve", curve), ("taut", taut)):
                        if res.curve_status[k] != "reached":
                            continue
                        if not math.isfinite(exact):
                            unreached += 1
                            continue
                        got = cv.length(res.curves[k]) / exact
                        below += got < 1.0 - 1e-9
                        ratio[key].append(got)
            row = {"map": name, "radius": r, "queries": len(queries),
                   "corners": len(graph["corners"]), "tangents": len(graph["to"]) // 2,
                   "graph_seconds": t_graph, "exact_seconds_per_query": t_exact / len(queries),
                   "shorter_than_exact": int(below), "reached_but_no_exact": int(unreached)}
            for key, v in ratio.items():
                row |= {f"{key}_reached": len(v)} | ratios(key, v)
            rows.append(row)
            print(json.dumps(row), flush=True)
    out = Path(a.out)
    write_text(out / "anyangle-body.json", json.dumps(rows, indent=1) + "\n")
    lines = ["# Curves with a body against the exact optimum of that body", "",
             f"`python bench/anyangle_body.py --queries {a.queries} --radius "
             f"{' '.join(f'{r:g}' for r in a.radius)}"
             + (f" --maps {' '.join(a.maps)}" if a.maps else "")
             + "` (cpu; the default log field by direct, "
             "on `Scene.with_radius`). Per shared map and radius, queries spread evenly over "
             "its .scen (short to long) among those whose ends the body fits at; the exact "
             "length by A* over the tangent graph of the convex corners' circles (made once a "
             "map and radius; this file, independent of the kernels; clearance exact to "
             "1e-9 cells; numba). Ratios to it, median / p95 / max, and curves shorter than "
             "it (none unless one of the two is wrong):", "",
             "| map | radius | queries | corners | tangents (s to make) | streamline | taut "
             "| shorter | exact s / query |", "|---|---:|---:|---:|---:|---|---|---:|---:|"]
    for r in rows:
        cell = lambda k: (f"{ratio_cell(r, k)} ({r[k + '_reached']})"  # noqa: E731
                          if r[k + "_reached"] else "none reached")
        lines.append(f"| {r['map']} | {r['radius']:g} | {r['queries']} | {r['corners']:,} | "
                     f"{r['tangents']:,} ({r['graph_seconds']:.1f}) | {cell('curve')} | "
                     f"{cell('taut')} | {r['shorter_than_exact']} | "
                     f"{r['exact_seconds_per_query']:.3f} |")
    write_text(out / "anyangle-body.md", "\n".join(lines) + "\n")
    print(f"wrote {out / 'anyangle-body.md'}")


if __name__ == "__main__":
    main()
