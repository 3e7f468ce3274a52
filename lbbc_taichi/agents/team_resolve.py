"""A team step's second kernel: PIBT, priority inheritance with backtracking (Okumura,
Machida, Défago and Tamura, AI Journal 2022), on the ranked candidates, one robot after
another in priority order on one device thread, with an explicit stack."""

import taichi as ti

from .behaviours import d_col, d_row
from .team_rank import (LEVEL, NCAND, NXT, ORDER, PARTNER, PENDING, POS, STACK, STAY, TRIED,
                        WHO, _block, _reverse, _target, nd1, nd2)


@ti.func
def _take(onext: ti.template(), bnext: ti.template(), p, d, u, stamp, w):
    """Mark cell ``u`` held next, and the block a diagonal ``d`` from ``p`` crosses."""
    onext[u] = stamp
    if d != STAY and d % 2 == 1:
        bnext[_block(p, d, w)] = stamp


@ti.func
def _free_to_enter(robot: ti.template(), occ: ti.template(), onext: ti.template(),
                   bnext: ti.template(), i, d, u, stamp, w):
    """Whether robot ``i`` may take ``u`` (direction ``d``): no robot holds it next, it
    would swap with none, and a diagonal crosses no other diagonal."""
    ok = onext[u] != stamp
    j = occ[u]
    if j >= 0 and j != i:                 # (Taichi's "and" does not short-circuit)
        if robot[j, NXT] == robot[i, POS]:
            ok = False
    if d != STAY and d % 2 == 1:
        if bnext[_block(robot[i, POS], d, w)] == stamp:
            ok = False
    return ok


@ti.kernel
def _pibt(moves: nd2, occ: nd1, onext: nd1, bnext: nd1, cand: nd2, robot: nd2, hist: nd1,
          fixed: nd1, stamp: ti.i32):
    """PIBT on the ranked candidates, one robot after another in priority order (most steps
    since its goal first, ties by rank): a robot takes its best candidate that no robot
    holds next and that makes no swap; a robot on it is pushed (it must move, recursively,
    with an explicit stack) and, failing that, the next candidate is tried.  A robot that
    backs away for a swap pulls its partner into its cell.  A robot with ``fixed[i] >= 0``
    (LaCAM's constraints, :mod:`.lacam`) takes that cell first, whatever it costs the
    others: the caller checks the step."""
    w = moves.shape[1]
    n = robot.shape[0]
    top_level = hist.shape[0] - 1
    ti.loop_config(serialize=True)
    for k in range(top_level + 1):
        hist[k] = 0
    ti.loop_config(serialize=True)
    for i in range(n):
        robot[i, NXT] = -1
        hist[top_level - ti.min(robot[i, LEVEL], top_level)] += 1
    ti.loop_config(serialize=True)
    for i in range(n):
        if fixed[i] >= 0:
            d = STAY
            if fixed[i] != robot[i, POS]:
                d = _direction(robot[i, POS], fixed[i], w)
            _take(onext, bnext, robot[i, POS], d, fixed[i], stamp, w)
            robot[i, NXT] = fixed[i]
    ti.loop_config(serialize=True)
    for k in range(1, top_level + 1):
        hist[k] += hist[k - 1]
    ti.loop_config(serialize=True)
    for k in range(n):                              # counting sort, stable in rank order
        i = robot[n - 1 - k, WHO]
        b = top_level - ti.min(robot[i, LEVEL], top_level)
        hist[b] -= 1
        robot[hist[b], ORDER] = i
    ti.loop_config(serialize=True)
    for o in range(n):
        root = robot[o, ORDER]
        if robot[root, NXT] < 0:
            top = 0
            robot[0, STACK] = root
            robot[root, TRIED] = 0
            ret = -1                                # -1 fresh, 0 child failed, 1 child moved
            while top >= 0:
                i = robot[top, STACK]
                if ret == -1 and robot[i, PENDING] == 1:   # the one to pass has decided: no swap
                    robot[i, PENDING] = 0
                    if robot[robot[i, PARTNER], NXT] >= 0:
                        _reverse(cand, i, robot[i, NCAND])
                        robot[i, PARTNER] = -1
                done = ret == 1
                pushed_child = False
                while not done and not pushed_child and robot[i, TRIED] < robot[i, NCAND]:
                    d = cand[i, robot[i, TRIED]]
                    robot[i, TRIED] += 1
                    u = robot[i, POS]
                    if d != STAY:
                        u = _target(robot[i, POS], d, w)
                    if _free_to_enter(robot, occ, onext, bnext, i, d, u, stamp, w):
                        _take(onext, bnext, robot[i, POS], d, u, stamp, w)
                        robot[i, NXT] = u
                        j = occ[u]
                        push = False
                        if j >= 0 and u != robot[i, POS]:
                            push = robot[j, NXT] < 0
                        if push:
                            top += 1
                            robot[top, STACK] = j
                            robot[j, TRIED] = 0
                            pushed_child = True
                        else:
                            done = True
                if pushed_child:
                    ret = -1
                elif done:
                    q = robot[i, PARTNER]                  # the swap's pull
                    pull = False
                    if robot[i, TRIED] == 1 and q >= 0:
                        pull = robot[q, NXT] < 0 and onext[robot[i, POS]] != stamp and robot[i, NXT] != robot[q, POS]
                    if pull:
                        dq = _direction(robot[q, POS], robot[i, POS], w)
                        crossed = False
                        if dq % 2 == 1:
                            crossed = bnext[_block(robot[q, POS], dq, w)] == stamp
                        if not crossed:
                            _take(onext, bnext, robot[q, POS], dq, robot[i, POS], stamp, w)
                            robot[q, NXT] = robot[i, POS]
                    ret = 1
                    top -= 1
                else:                               # nothing left: stay, and say so
                    robot[i, NXT] = robot[i, POS]
                    onext[robot[i, POS]] = stamp
                    ret = 0
                    top -= 1
                    if top >= 0:                    # free the parent's crossing, if any
                        p = robot[top, STACK]
                        dl = cand[p, robot[p, TRIED] - 1]
                        if dl % 2 == 1 and dl != STAY:
                            bnext[_block(robot[p, POS], dl, w)] = 0


@ti.func
def _direction(a, b, w):
    """The direction of the step from cell ``a`` to its neighbour ``b``."""
    dr = b // w - a // w
    dc = b % w - a % w
    d = 0
    for k in range(8):
        if d_row(k) == dr and d_col(k) == dc:
            d = k
    return d
