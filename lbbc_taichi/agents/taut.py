"""Any-angle shortening: curves pulled taut by exact line of sight, every curve at once.

Each curve is pulled in rounds on the device (one thread per curve, as the streamlines):

1. *pull*: from each kept point, the farthest later point of the polyline in sight --
   every candidate segment tested exactly against the walls, keeping ``radius``
   from them (the rule of :mod:`.sight`) -- found by doubling then bisecting, and kept;
2. *densify*: points added every ``SPACING`` cells along the pulled polyline, so that its
   vertices can slide toward the corners that hold it;

then pull again, every other round from the curve's far end back (a forward pull leaves each
vertex where the chord from the one before it leaves the corner, past the corner; a pull the
other way draws it back onto the corner), until two rounds in a row, one each way, shorten
it by less than ``TOL`` (relative), or after ``ROUNDS``.  Each chord replaces the stretch it
spans, so a round never lengthens the curve, and every chord is clear, so the result keeps
``radius`` from the walls (its ends excepted, as the curve's own).  A chord may skip a
stretch that goes around an obstacle the chord passes on the other side; it is then a
different (shorter, clear) path.

A pulled vertex lies near the corner that holds it, not on it, and where a curve wraps a
square's two corners the pull may hold it off both; the *corner pass* (:func:`corner_pass`)
puts each vertex's nearby convex corners beside it and takes the shortest clear path through
those candidates, so the curve turns at the corners themselves.

A curve of length ``L`` and ``k`` points never needs more than ``ceil(L / SPACING) + k``
points after a densification (the pulled polyline is no longer than ``L``), so each curve
gets that room in two buffers, ping-ponged between the rounds.  Each curve's progress is
state on the device (its phase, its place in it), so that off the CPU the rounds run in
launches of bounded loop passes (a device may end an invocation's loops early) and give the
CPU's curves, bit for bit; on the CPU one launch runs them all.
"""

import numpy as np
import taichi as ti

from .. import backend
from ..backend import THREAD_STRIDE
from .corners import ARC_POINTS, convex_corners, corner_point, into_square
from .sight import _blocked, wall_mask

#: Rounds of densify-then-pull at most, the spacing (cells) of the points a densification
#: adds, and the relative shortening below which a round counts as idle (two idle rounds in
#: a row, one each way, end it).
ROUNDS, SPACING, TOL = 4, 0.25, 1e-6

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


@ti.func
def _dist(buf: ti.template(), i, j):
    dy, dx = buf[j, 0] - buf[i, 0], buf[j, 1] - buf[i, 1]
    return ti.sqrt(dy * dy + dx * dx)


@ti.func
def _segment_passes(y0, x0, y1, x1, radius):
    """About the loop passes one segment test takes: 3 a row of its long axis."""
    return 3 * ti.cast(ti.max(ti.abs(y1 - y0), ti.abs(x1 - x0)) + 2 * radius + 3.0, ti.i32)


@ti.func
def _probe(src: ti.template(), base, i, j, walls: ti.template(), radius):
    """Whether points ``i`` and ``j`` of the curve at ``base`` see each other, and the loop
    passes that took."""
    y0, x0, y1, x1 = src[base + i, 0], src[base + i, 1], src[base + j, 0], src[base + j, 1]
    return not _blocked(walls, y0, x0, y1, x1, radius), 1 + _segment_passes(y0, x0, y1, x1,
                                                                            radius)


@ti.func
def _pull_one(src: ti.template(), dst: ti.template(), base, n, i, kept, walls: ti.template(),
              radius):
    """One step of the greedy pull over ``src[base : base + n]``: from kept point ``i``, the
    farthest later point in sight (doubling, then bisection), written to ``dst[base +
    kept]``.  Returns that point's index, the chord's length and the loop passes spent."""
    lo, step, work = i + 1, 1, 0            # lo is in sight: a segment of the polyline
    grow = True
    while grow:
        j = lo + step
        grow = False
        if j < n:
            seen, spent = _probe(src, base, i, j, walls, radius)
            work += spent
            if seen:
                lo, step, grow = j, 2 * step, True
    hi = ti.min(lo + step, n)               # known (or assumed) out of sight
    while hi - lo > 1:
        mid = (lo + hi) // 2
        seen, spent = _probe(src, base, i, mid, walls, radius)
        work += spent
        if seen:
            lo = mid
        else:
            hi = mid
    dst[base + kept, 0], dst[base + kept, 1] = src[base + lo, 0], src[base + lo, 1]
    return lo, _dist(src, base + i, base + lo), work


@ti.func
def _densify_one(src: ti.template(), dst: ti.template(), base, n, k, m, room):
    """Segment ``k`` of ``src[base : base + n]`` cut into pieces of at most ``SPACING``
    (fewer near the end if ``room`` runs short), their ends into ``dst`` from ``base + m``.
    Returns the new ``m`` and the passes spent."""
    a, b = base + k, base + k + 1
    parts = ti.max(1, ti.cast(ti.ceil(_dist(src, a, b) / SPACING), ti.i32))
    parts = ti.max(1, ti.min(parts, room - m - (n - 2 - k)))
    for p in range(1, parts + 1):
        t = ti.cast(p, ti.f64) / parts
        dst[base + m, 0] = src[a, 0] + t * (src[b, 0] - src[a, 0])
        dst[base + m, 1] = src[a, 1] + t * (src[b, 1] - src[a, 1])
        m += 1
    return m, parts + 1


@ti.func
def _turned(buf: ti.template(), base, n, state: ti.template(), i):
    """One step of reversing ``buf[base : base + n]``: points ``k`` and ``n - 1 - k``
    exchanged, ``k = state[i, K]``, which moves on; whether the reversal was already done."""
    k = state[i, K]
    done = k >= n // 2
    if not done:
        a, b = base + k, base + n - 1 - k
        y, x = buf[a, 0], buf[a, 1]
        buf[a, 0], buf[a, 1] = buf[b, 0], buf[b, 1]
        buf[b, 0], buf[b, 1] = y, x
        state[i, K] = k + 1
    return done


#: The phases of a curve's shortening (``state[i, PHASE]``): a pull from ``a`` into ``b``
#: (the first over the curve, then one a round), ``b`` turned back after a pull from the far
#: end, the densification of ``b`` into ``a``, ``a`` reversed before a pull from the far end,
#: and done.
PULL, TURN_B, DENSIFY, TURN_A, FINISHED = range(5)
#: The columns of a curve's integer state: its phase, the points its pull has kept, the
#: index it pulls from, the pull's input points, the points of the last round's result
#: (``n``), the points a densification has written (``m``), the rounds done (-1 during the
#: first pull), the idle rounds in a row, and the index a densification or a reversal has
#: reached.
PHASE, KEPT, AT, INPUT, N, M, ROUND, IDLE, K = range(9)


@ti.func
def _next_round(a: ti.template(), b: ti.template(), base, state: ti.template(), i):
    """After a round (or the first pull): another -- its densification begun -- while fewer
    than ``ROUNDS`` are done, fewer than two idle in a row, and the curve has a vertex to
    move; else done."""
    if state[i, ROUND] < ROUNDS and state[i, IDLE] < 2 and state[i, N] > 2:
        state[i, PHASE], state[i, K], state[i, M] = DENSIFY, 0, 1
        a[base, 0], a[base, 1] = b[base, 0], b[base, 1]
    else:
        state[i, PHASE] = FINISHED


@ti.func
def _end_round(a: ti.template(), b: ti.template(), base, state: ti.template(),
               lengths: ti.template(), i):
    """A round's pull (turned back if from the far end) taken as the curve: idle if it
    shortened by less than ``TOL``."""
    idle = state[i, IDLE]
    state[i, IDLE] = ti.select(lengths[i, 0] >= lengths[i, 1] * (1.0 - TOL), idle + 1, 0)
    state[i, N], lengths[i, 1] = state[i, KEPT], lengths[i, 0]
    state[i, ROUND] += 1
    _next_round(a, b, base, state, i)


#: The pull's curves: the two buffers a round ping-pongs between (curve ``i`` from
#: ``first[i]``, ``room[i]`` points of room), each curve's state and lengths, the wall squares
#: and the radius to keep from them.
Pulled = ti.types.argpack(a=nd2, b=nd2, first=nd1, room=nd1, state=nd2, lengths=nd2, walls=nd2,
                          radius=ti.f64)


@ti.kernel
def _shorten(c: Pulled, budget: ti.i32):
    """Each curve's shortening (in ``a[first[i] :]``; its state in ``state[i]``, and in
    ``lengths[i]`` its pull's length so far and the last round's) carried on until about
    ``budget`` loop passes are spent, at least one step's worth: a device may end an
    invocation's loops early (lavapipe after 65,535 passes in all).  The taut curve ends in
    ``b`` from ``first[i]``, ``state[i, N]`` points, once every phase is ``FINISHED``."""
    for q in range(c.first.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            base, work, phase = c.first[i], 0, c.state[i, PHASE]
            while phase != FINISHED and (work < budget or work == 0):
                if phase == PULL:
                    if c.state[i, KEPT] == 0:
                        c.b[base, 0], c.b[base, 1] = c.a[base, 0], c.a[base, 1]
                        c.state[i, KEPT], c.lengths[i, 0] = 1, 0.0
                    at = c.state[i, AT]
                    if at < c.state[i, INPUT] - 1:
                        at, chord, spent = _pull_one(c.a, c.b, base, c.state[i, INPUT], at,
                                                     c.state[i, KEPT], c.walls, c.radius)
                        c.lengths[i, 0] += chord
                        c.state[i, AT], c.state[i, KEPT] = at, c.state[i, KEPT] + 1
                        work += spent
                    elif c.state[i, ROUND] < 0:              # the first pull: the curve
                        c.state[i, N], c.state[i, ROUND] = c.state[i, KEPT], 0
                        c.lengths[i, 1] = c.lengths[i, 0]
                        _next_round(c.a, c.b, base, c.state, i)
                    elif c.state[i, ROUND] % 2 == 0:           # from the far end: turn it back
                        c.state[i, PHASE], c.state[i, K] = TURN_B, 0
                    else:
                        _end_round(c.a, c.b, base, c.state, c.lengths, i)
                elif phase == TURN_B:
                    if _turned(c.b, base, c.state[i, KEPT], c.state, i):
                        _end_round(c.a, c.b, base, c.state, c.lengths, i)
                    work += 1
                elif phase == DENSIFY:
                    k = c.state[i, K]
                    if k < c.state[i, N] - 1:
                        m, spent = _densify_one(c.b, c.a, base, c.state[i, N], k, c.state[i, M], c.room[i])
                        c.state[i, M], c.state[i, K] = m, k + 1
                        work += spent
                    else:                                    # every other round from the end
                        c.state[i, INPUT], c.state[i, K] = c.state[i, M], 0
                        c.state[i, KEPT], c.state[i, AT] = 0, 0
                        c.state[i, PHASE] = ti.select(c.state[i, ROUND] % 2 == 0, TURN_A, PULL)
                else:                                        # TURN_A
                    if _turned(c.a, base, c.state[i, M], c.state, i):
                        c.state[i, PHASE] = PULL
                    work += 1
                phase = c.state[i, PHASE]


def shorten_all(scene, curves):
    """``curves`` (a list of ``(k, 2)`` arrays in cell units) pulled taut, keeping the
    scene's ``meta["radius"]`` from the walls it was made from (``meta["walls"]``, else its
    own): a list of arrays, each from the same start to the same end.  Off the CPU the
    shortening runs in launches of about ``PULL_PASSES`` loop passes a curve."""
    if not curves:
        return []
    pts = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in curves]
    counts = np.array([len(c) for c in pts], dtype=np.int64)
    lengths = np.array([np.hypot(*np.diff(c, axis=0).T).sum() if len(c) > 1 else 0.0
                        for c in pts])
    room = np.maximum(counts, np.ceil(lengths / SPACING).astype(np.int64) + counts + 2)
    first = np.concatenate([[0], np.cumsum(room)[:-1]])
    total = int(room.sum())
    if total >= 2**31:
        raise ValueError(f"shorten: {total:,} points of room exceed a 32-bit index")
    host = np.zeros((total, 2))
    for f, c in zip(first, pts):
        host[f:f + len(c)] = c
    state = np.zeros((len(pts), 9), dtype=np.int32)
    state[:, PHASE], state[:, INPUT], state[:, ROUND] = PULL, counts, -1
    a = backend.to_device(host, ti.f64)
    b = ti.ndarray(ti.f64, shape=(total, 2))
    state_d = backend.to_device(state, ti.i32)
    lengths_d = backend.to_device(np.zeros((len(pts), 2)), ti.f64)
    pulled = Pulled(a=a, b=b, first=backend.to_device(first.astype(np.int32), ti.i32),
                    room=backend.to_device(room.astype(np.int32), ti.i32), state=state_d,
                    lengths=lengths_d, walls=backend.to_device(wall_mask(scene), ti.u8),
                    radius=float(scene.meta.get("radius", 0.0)))
    budget = 2**31 - 1 if backend.current()[0] == "cpu" else PULL_PASSES
    before = state
    while True:                      # until every curve is done, or a launch moves none on
        _shorten(pulled, budget)     # (a step past the device's loop limit: those curves
        now = state_d.to_numpy()     # come back unfinished, and _checked says so)
        if (now[:, PHASE] == FINISHED).all() or np.array_equal(now, before):
            break
        before = now
    flat, n = b.to_numpy(), now[:, N]
    pulled = [flat[f:f + k].copy() if 2 <= k <= r else (c if len(c) < 2 else np.zeros((0, 2)))
              for f, k, r, c in zip(first, n, room, pts)]      # a point is taut as it is
    return _checked(scene, pts, pulled)


def _checked(scene, curves, pulled):
    """``pulled`` where each runs from its curve's start to its curve's end along clear
    segments (:func:`.sight.blocked`), else the curve itself, with a ``RuntimeWarning``: a
    device may end an invocation's loops early (lavapipe after 65,535 passes in all: 48 of
    100 curves on random512 came back cut short there), and a cut pull is not a curve."""
    import warnings

    from .sight import blocked

    ok = np.array([(len(p) >= 2 or len(p) == len(c) == 1) and np.array_equal(p[0], c[0])
                   and np.array_equal(p[-1], c[-1]) for c, p in zip(curves, pulled)])
    segs = [p if good else p[:0] for p, good in zip(pulled, ok)]
    a = np.concatenate([p[:-1] for p in segs if len(p)] or [np.zeros((0, 2))])
    b = np.concatenate([p[1:] for p in segs if len(p)] or [np.zeros((0, 2))])
    bad = blocked(scene, a, b)
    at = 0
    for k, p in enumerate(segs):
        if len(p):
            ok[k] = not bad[at:at + len(p) - 1].any()
            at += len(p) - 1
    if not ok.all():
        warnings.warn(f"shorten: {int((~ok).sum())} of {len(ok)} curves came back from the "
                      "device unfinished or through a wall (its loops were cut short); those "
                      "are returned as they were, not shortened", RuntimeWarning, stacklevel=3)
    return [p if good else c for c, p, good in zip(curves, pulled, ok)]


#: A corner pass's candidates: the convex corners within ``REACH`` cells of each of a
#: curve's vertices (and the vertex itself); a segment may join candidates of vertices up
#: to ``SKIP`` apart along the curve.
REACH, SKIP = 1.5, 3
#: The lattice points of a window around a vertex: ``-WINDOW .. WINDOW`` from its nearest.
WINDOW = 2
#: At most this many candidates a vertex: itself and the window's corners (for a body,
#: ``ARC_POINTS`` a corner, as many corners as fit).
PER_VERTEX = 1 + (2 * WINDOW + 1) ** 2
#: Off the CPU a launch of the pull spends about this many loop passes a curve (the
#: lavapipe limit, 65,535 in all, less one step's worth: up to about 2 log2(k) segment tests).
PULL_PASSES = 16384
#: Off the CPU a launch of the corner pass's relaxation spends about this many loop passes
#: a curve: lavapipe ends a shader invocation's loops after 65,535 passes in all (a curve
#: of 12 vertices for a body, 64 nodes, was cut short in one launch).
RELAX_PASSES = 16384


#: The corner pass's chains: the taut curves' points (``a``, curve ``i`` from ``first[i]``,
#: ``count[i]`` of them) and their chains of candidate nodes (``node``: y, x, layer), each
#: node's distance from the curve's start and parent, from ``nfirst[i]`` (``size[i]`` of them).
Chains = ti.types.argpack(a=nd2, first=nd1, count=nd1, node=nd2, dist=nd1, parent=nd1,
                          nfirst=nd1, size=nd1)


@ti.kernel
def _corner_nodes(c: Chains, corner: nd2, radius: ti.f64):
    """Each curve ``a[first[i] : first[i] + count[i]]`` (taut) as a chain of layers, one a
    vertex: the vertex itself and the convex corners within ``REACH`` of it whose squares
    lie on the side the curve turns toward there (for a body, the ``ARC_POINTS`` round each),
    each layer's nodes in the order they project onto the curve's direction there; into
    ``node`` from ``nfirst[i]`` (``size[i]`` of them), none reached yet but the first."""
    for q in range(c.first.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            base, n, nb = c.first[i], c.count[i], c.nfirst[i]
            m = 0                                    # the nodes: (y, x, layer)
            for v in range(n):
                y, x = c.a[base + v, 0], c.a[base + v, 1]
                c.node[nb + m, 0], c.node[nb + m, 1], c.node[nb + m, 2] = y, x, ti.cast(v, ti.f64)
                start = m
                m += 1
                if 0 < v < n - 1:
                    ty, tx = c.a[base + v + 1, 0] - c.a[base + v - 1, 0], \
                        c.a[base + v + 1, 1] - c.a[base + v - 1, 1]
                    # the side the curve turns toward at v: a corner it turns at has its
                    # square on that side (0: straight on, every side)
                    turn = (y - c.a[base + v - 1, 0]) * (c.a[base + v + 1, 1] - x) \
                        - (x - c.a[base + v - 1, 1]) * (c.a[base + v + 1, 0] - y)
                    ci = ti.cast(ti.floor(y + 0.5 + 0.5), ti.i32)
                    cj = ti.cast(ti.floor(x + 0.5 + 0.5), ti.i32)
                    for di, dj in ti.ndrange((-WINDOW, WINDOW + 1), (-WINDOW, WINDOW + 1)):
                        li, lj = ci + di, cj + dj
                        if 0 <= li < corner.shape[0] and 0 <= lj < corner.shape[1]:
                            code = ti.cast(corner[li, lj], ti.i32)
                            qy, qx = into_square(code)
                            inner = ty * qx - tx * qy
                            points = ti.select(radius > 0.0, ARC_POINTS, 1)
                            take = code > 0 and turn * inner >= 0.0 \
                                and m - start + points <= PER_VERTEX
                            for p in ti.static(range(ARC_POINTS)):
                                py, px = corner_point(code, li, lj, radius, p)
                                if take and p < points \
                                        and (py - y) ** 2 + (px - x) ** 2 <= REACH * REACH:
                                    # insert, keeping the layer's order along (ty, tx)
                                    key = py * ty + px * tx
                                    k = m
                                    while k > start and (c.node[nb + k - 1, 0] * ty
                                                         + c.node[nb + k - 1, 1] * tx) > key:
                                        for e in ti.static(range(3)):
                                            c.node[nb + k, e] = c.node[nb + k - 1, e]
                                        k -= 1
                                    c.node[nb + k, 0], c.node[nb + k, 1] = py, px
                                    c.node[nb + k, 2] = ti.cast(v, ti.f64)
                                    m += 1
            for k in range(m):
                c.dist[nb + k] = 1e300
                c.parent[nb + k] = -1
            c.dist[nb] = 0.0
            c.size[i] = m


@ti.kernel
def _corner_relax(c: Chains, walls: nd2, radius: ti.f64, budget: ti.i32, progress: nd1):
    """Each curve's chain from node ``progress[i]`` on relaxes the nodes after its own:
    every segment that is clear and joins nodes in order at most ``SKIP`` layers apart,
    until about ``budget`` loop passes are spent (at least one node's worth): a device may
    end an invocation's loops early (lavapipe after 65,535 passes in all)."""
    for q in range(c.nfirst.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            nb, m = c.nfirst[i], c.size[i]
            u, work = progress[i], 0
            while u < m and (work < budget or work == 0):
                du = c.dist[nb + u]
                work += 1
                if du < 1e300:
                    lu = c.node[nb + u, 2]
                    uy, ux = c.node[nb + u, 0], c.node[nb + u, 1]
                    w = u + 1
                    while w < m and c.node[nb + w, 2] <= lu + SKIP:
                        dy, dx = c.node[nb + w, 0] - uy, c.node[nb + w, 1] - ux
                        d = du + ti.sqrt(dy * dy + dx * dx)
                        work += 1
                        if d < c.dist[nb + w]:
                            work += _segment_passes(uy, ux, c.node[nb + w, 0], c.node[nb + w, 1],
                                                    radius)
                            if not _blocked(walls, uy, ux, c.node[nb + w, 0], c.node[nb + w, 1],
                                            radius):
                                c.dist[nb + w] = d
                                c.parent[nb + w] = u
                        w += 1
                u += 1
            progress[i] = u


@ti.kernel
def _corner_trace(c: Chains, b: nd2, out: nd1):
    """The shortest path from each chain's first node (the curve's start) to its last (its
    end), into ``b`` from ``nfirst[i]`` (its point count in ``out[i]``).  The vertices
    themselves are a path in that graph, so the result is never longer than the curve."""
    for q in range(c.first.shape[0] * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            i = q // THREAD_STRIDE
            base, n, nb, m = c.first[i], c.count[i], c.nfirst[i], c.size[i]
            # the path back from the last node (the curve's end), written forward; the
            # curve itself where a segment of it is not clear (so no path reached the end)
            k, steps = m - 1, 0
            if c.dist[nb + m - 1] < 1e300:
                while k >= 0:
                    steps += 1
                    k = c.parent[nb + k]
                k = m - 1
                for s in range(steps):
                    b[nb + steps - 1 - s, 0] = c.node[nb + k, 0]
                    b[nb + steps - 1 - s, 1] = c.node[nb + k, 1]
                    k = c.parent[nb + k]
            else:
                steps = n
                for s in range(n):
                    b[nb + s, 0], b[nb + s, 1] = c.a[base + s, 0], c.a[base + s, 1]
            out[i] = steps


def corner_pass(scene, curves):
    """``curves`` (taut, :func:`shorten_all`) turned at the convex corners they pass where
    that is shorter and clear (:func:`_corner_pass`, keeping the scene's radius): a list of
    arrays, each from the same start to the same end and never longer."""
    pts = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in curves]
    if not pts:
        return []
    counts = np.array([len(c) for c in pts], dtype=np.int64)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    nfirst = np.concatenate([[0], np.cumsum(counts * PER_VERTEX)[:-1]])
    nodes = int((counts * PER_VERTEX).sum())
    if nodes >= 2**31:
        raise ValueError(f"shorten: {nodes:,} corner candidates exceed a 32-bit index")
    walls = wall_mask(scene)
    a = backend.to_device(np.concatenate(pts), ti.f64)
    b = ti.ndarray(ti.f64, shape=(nodes, 2))
    node = ti.ndarray(ti.f64, shape=(nodes, 3))
    dist = ti.ndarray(ti.f64, shape=nodes)
    parent = ti.ndarray(ti.i32, shape=nodes)
    out = ti.ndarray(ti.i32, shape=len(pts))
    size = ti.ndarray(ti.i32, shape=len(pts))
    first_d = backend.to_device(first.astype(np.int32), ti.i32)
    counts_d = backend.to_device(counts.astype(np.int32), ti.i32)
    nfirst_d = backend.to_device(nfirst.astype(np.int32), ti.i32)
    radius = float(scene.meta.get("radius", 0.0))
    chains = Chains(a=a, first=first_d, count=counts_d, node=node, dist=dist, parent=parent,
                    nfirst=nfirst_d, size=size)
    _corner_nodes(chains, backend.to_device(convex_corners(walls), ti.u8), radius)
    walls_d = backend.to_device(walls, ti.u8)
    progress = backend.to_device(np.zeros(len(pts), dtype=np.int32), ti.i32)
    budget = 2**31 - 1 if backend.current()[0] == "cpu" else RELAX_PASSES
    sizes, before = size.to_numpy(), np.zeros(len(pts), dtype=np.int32)
    while True:                      # until every chain is relaxed, or a launch moves none on
        _corner_relax(chains, walls_d, radius, budget, progress)
        now = progress.to_numpy()
        if (now >= sizes).all() or np.array_equal(now, before):
            break
        before = now
    _corner_trace(chains, b, out)
    flat, n = b.to_numpy(), out.to_numpy()
    return [flat[f:f + k].copy() for f, k in zip(nfirst, n)]


def taut_curves(scene, curves):
    """``curves`` pulled taut (:func:`shorten_all`), then turned at the convex corners they
    pass (:func:`corner_pass`)."""
    return corner_pass(scene, shorten_all(scene, curves))
