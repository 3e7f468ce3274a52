"""A team step's first kernel: every robot ranks its moves, in parallel, and tests whether it
must back away for a swap with a neighbour in a corridor (the swap of LaCAM3: Okumura,
"Engineering LaCAM*", AAMAS 2024)."""

import taichi as ti

from .behaviours import can_move, d_col, d_row, xorshift32
from .rules import STAY, target

#: The longest corridor the swap test walks.
CORRIDOR = 64
#: Steps without coming closer before ``lbbc`` wanders.
STALL = 16
#: The columns of a team's per-robot integer state (``robot[i, POS]`` ...): its cell, the
#: cell it takes next, its goal's field and cell, its candidates' count and how many it
#: tried, its swap partner and whether that swap waits on the partner, PIBT's stack and
#: priority order, its priority level, the robot of each tie-break rank, steps without
#: coming closer, its random state and its arrival step.
COLUMNS = ("POS", "NXT", "GID", "GOAL", "NCAND", "TRIED", "PARTNER", "PENDING", "STACK", "ORDER",
           "LEVEL", "WHO", "IDLE", "RNG", "ARRIVAL")
(POS, NXT, GID, GOAL, NCAND, TRIED, PARTNER, PENDING, STACK, ORDER, LEVEL, WHO, IDLE, RNG,
 ARRIVAL) = range(len(COLUMNS))
#: The columns of its float state: octile length walked, cost so far, cost at arrival, and
#: the best descent key it has reached.
FLOAT_COLUMNS = ("LENGTH", "RUN_COST", "COST_AT", "BEST")
LENGTH, RUN_COST, COST_AT, BEST = range(len(FLOAT_COLUMNS))

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)
nd3 = ti.types.ndarray(ndim=3)


@ti.func
def _uniform(robot: ti.template(), i):
    """A number in [0, 1) from robot ``i``'s random state (xorshift32), which it advances."""
    return ti.cast(_advance(robot, i) >> 8, ti.f32) / 16777216.0


@ti.func
def _advance(robot: ti.template(), i):
    """Robot ``i``'s random state one step on (:func:`.behaviours.xorshift32`), as ``u32``."""
    x = xorshift32(robot[i, RNG])
    robot[i, RNG] = ti.cast(x, ti.i32)
    return x


@ti.func
def _rank(cost: ti.template(), moves: ti.template(), robot: ti.template(), cand: ti.template(),
          near: ti.template(), g, r, c, i, wander, jitter):
    """Robot ``i``'s candidates at ``(r, c)``: stay and its legal moves, coldest first (a
    stable insertion on their keys, stay first among equals), or in a random order, stay
    last; ``near[i, d]``: the key of the cell in direction ``d`` (``STAY``: its own).  The
    order is made in local arrays (registers) and written once.

    ``jitter > 0``: the coldest still comes first (a lone robot walks as the descent does),
    but the others, which count only where it is taken or the robot is pushed, are ordered
    by their keys plus a random ``[0, jitter)`` drawn anew each step: moves nearly as good
    are taken in turn, so that two robots cannot push each other back and forth along the
    same line for ever (PIBT's livelock; LaCAM3 breaks ties at random likewise)."""
    bits = ti.cast(moves[r, c], ti.i32)
    h, w = moves.shape[0], moves.shape[1]
    # every read first, side by side (an illegal neighbour's, clamped to the grid, unused)
    around = ti.Vector([0.0] * 8)
    for d in ti.static(range(8)):
        around[d] = cost[g, ti.min(ti.max(r + d_row(d), 0), h - 1),
                         ti.min(ti.max(c + d_col(d), 0), w - 1)]
    order = ti.Vector([STAY] * 9, dt=ti.i32)
    keys = ti.Vector([0.0] * 9)
    keys[0] = cost[g, r, c]
    near[i, STAY] = keys[0]
    coldest, coldest_key = STAY, keys[0]
    if jitter > 0:
        keys[0] += jitter * _uniform(robot, i)
    n = 1
    for d in ti.static(range(8)):
        if (bits >> d) & 1 == 1:
            v = around[d]
            near[i, d] = v
            if v < coldest_key:
                coldest, coldest_key = d, v
            if jitter > 0:
                v += jitter * _uniform(robot, i)
            k = n
            if wander:
                x = _advance(robot, i)
                k = ti.cast((x >> 8) % ti.cast(n + 1, ti.u32), ti.i32)  # Fisher-Yates, inside out
                order[n] = order[k]
            else:
                while k > 0:                    # (Taichi's "and" does not short-circuit)
                    if v < keys[k - 1]:
                        order[k] = order[k - 1]
                        keys[k] = keys[k - 1]
                        k -= 1
                    else:
                        break
                keys[k] = v
            order[k] = d
            n += 1
    if wander:                                  # staying goes last
        for k in range(n):
            if order[k] == STAY:
                order[k] = order[n - 1]
                order[n - 1] = STAY
    elif jitter > 0:                            # the coldest first, the rest as drawn
        at = 0
        for k in range(n):
            if order[k] == coldest:
                at = k
        for k in range(n):
            j = at - k
            if j > 0:
                order[j] = order[j - 1]
        order[0] = coldest
    for k in range(n):
        cand[i, k] = order[k]
    robot[i, NCAND] = n


@ti.func
def _degree(moves: ti.template(), v, w):
    bits = ti.cast(moves[v // w, v % w], ti.i32)
    n = 0
    for d in range(8):
        n += (bits >> d) & 1
    return n


@ti.func
def _dist(cost: ti.template(), g, v, w):
    return cost[g, v // w, v % w]


@ti.func
def _corridor_next(moves: ti.template(), occ: ti.template(), robot: ti.template(), vp, vq, w):
    """From ``vq`` (entered from ``vp``): its neighbours that could make room, less the way
    back and dead ends a robot holds as its goal (LaCAM3's count), and one of them."""
    n = 0
    nxt = -1
    r, c = vq // w, vq % w
    for d in range(8):
        if can_move(moves, r, c, d):
            u = target(vq, d, w)
            a = occ[u]
            held = False                          # a dead end that a robot holds as its goal
            if a >= 0:                            # (Taichi's "and" does not short-circuit)
                if robot[a, GOAL] == u:
                    held = _degree(moves, u, w) == 1
            if u != vp and not held:
                n += 1
                nxt = u
    return n, nxt


@ti.func
def _swap_required(cost: ti.template(), moves: ti.template(), occ: ti.template(),
                   robot: ti.template(), pusher, puller, vp0, vq0, w):
    """Whether ``pusher`` (on ``vp0``) and ``puller`` (on ``vq0``) face each other in a
    corridor that neither can leave by going on: Okumura's swap test (LaCAM3), with each
    robot's field for its distances."""
    gp, gq = robot[pusher, GID], robot[puller, GID]
    vp, vq = vp0, vq0
    hops = 0
    while _dist(cost, gp, vq, w) < _dist(cost, gp, vp, w) and hops < CORRIDOR:
        n, nxt = _corridor_next(moves, occ, robot, vp, vq, w)
        hops += 1
        if n >= 2:                                    # room to pass each other here
            hops = CORRIDOR + 1
        elif n <= 0:
            hops = CORRIDOR
        else:
            vp, vq = vq, nxt
    ok = False
    if hops <= CORRIDOR:
        ok = _dist(cost, gq, vp, w) < _dist(cost, gq, vq, w) and (
            vp == robot[pusher, GOAL] or _dist(cost, gp, vq, w) < _dist(cost, gp, vp, w))
    return ok


@ti.func
def _swap_possible(moves: ti.template(), occ: ti.template(), robot: ti.template(), vp0, vq0, w):
    """Whether walking on from ``vq0`` (away from ``vp0``) reaches room to pass."""
    vp, vq = vp0, vq0
    hops = 0
    ok = False
    while vq != vp0 and hops < CORRIDOR:
        n, nxt = _corridor_next(moves, occ, robot, vp, vq, w)
        hops += 1
        if n >= 2:
            ok = True
            hops = CORRIDOR
        elif n <= 0:
            hops = CORRIDOR
        else:
            vp, vq = vq, nxt
    return ok


@ti.func
def _reverse(cand: ti.template(), i, m):
    """Robot ``i``'s first ``m`` candidates in the reverse order."""
    for k in range(m // 2):
        x = cand[i, k]
        cand[i, k] = cand[i, m - 1 - k]
        cand[i, m - 1 - k] = x


# arguments: launched every team step (and every LaCAM node); an argpack costs a CPU
# launch more than plain arguments (bench/results/argpack-cpu.md).
@ti.kernel
def _rank_all(cost: nd3, moves: nd2, roomy: nd2, occ: nd1, cand: nd2, near: nd2, robot: nd2,
              stalled: ti.i32, jitter: ti.f32):
    """Every robot's candidates for this step, in parallel (``robot``: each robot's state,
    by the columns of :data:`COLUMNS`).  A robot that must swap places with a neighbour in
    a corridor reverses them, to back away and pull the other after it until there is room
    to pass (Okumura's swap, LaCAM3); column ``PARTNER`` is that neighbour, and
    ``PENDING`` 1 where the swap is off once the neighbour has decided its move.
    ``roomy``: each cell's neighbours that are no dead end; three or more leave room to
    pass whoever stands where, so the walk is skipped.  ``near``: the keys around each robot
    (:func:`_rank`)."""
    w = moves.shape[1]
    for i in range(robot.shape[0]):
        p = robot[i, POS]
        wander = stalled != 0 and robot[i, IDLE] >= STALL and p != robot[i, GOAL]
        _rank(cost, moves, robot, cand, near, robot[i, GID], p // w, p % w, i, wander, jitter)
        best = cand[i, 0]
        robot[i, PARTNER] = -1
        robot[i, PENDING] = 0
        v = target(p, best, w)
        room = 2
        if best != STAY and not wander:
            if roomy[v // w, v % w] < 3:
                room, _u = _corridor_next(moves, occ, robot, p, v, w)
        if room < 2:                    # else both tests fail at once: room to pass at v
            j = occ[v]
            if j >= 0:
                if _swap_required(cost, moves, occ, robot, i, j, p, v, w):
                    if _swap_possible(moves, occ, robot, v, p, w):
                        robot[i, PARTNER] = j
                        robot[i, PENDING] = 1              # only while j is undecided
            if robot[i, PARTNER] < 0:
                for d in range(8):
                    if robot[i, PARTNER] < 0 and can_move(moves, p // w, p % w, d):
                        u = target(p, d, w)
                        k = occ[u]
                        if k >= 0 and u != v:
                            if _swap_required(cost, moves, occ, robot, k, i, p, v, w):
                                if _swap_possible(moves, occ, robot, v, p, w):
                                    robot[i, PARTNER] = k
            if robot[i, PARTNER] >= 0:
                _reverse(cand, i, robot[i, NCAND])


@ti.kernel
def _roomy(moves: nd2, out: nd2):
    """Per cell, its legal neighbours that are no dead end (two or more legal moves)."""
    w = moves.shape[1]
    for r, c in moves:
        n = 0
        for d in range(8):
            if can_move(moves, r, c, d):
                if _degree(moves, target(r * w + c, d, w), w) >= 2:
                    n += 1
        out[r, c] = ti.cast(n, ti.u8)
