"""A team step's second kernel: PIBT, priority inheritance with backtracking (Okumura,
Machida, Défago and Tamura, AI Journal 2022), on the ranked candidates, one robot after
another in priority order on one device thread, with an explicit stack."""

import taichi as ti

from .behaviours import d_col, d_row
from .team_rank import STAY, _block, _reverse, _target, nd1, nd2


@ti.func
def _take(onext: ti.template(), bnext: ti.template(), p, d, u, stamp, w):
    """Mark cell ``u`` held next, and the block a diagonal ``d`` from ``p`` crosses."""
    onext[u] = stamp
    if d != STAY and d % 2 == 1:
        bnext[_block(p, d, w)] = stamp


@ti.func
def _free_to_enter(pos: ti.template(), occ: ti.template(), onext: ti.template(),
                   bnext: ti.template(), nxt: ti.template(), i, d, u, stamp, w):
    """Whether robot ``i`` may take ``u`` (direction ``d``): no robot holds it next, it
    would swap with none, and a diagonal crosses no other diagonal."""
    ok = onext[u] != stamp
    j = occ[u]
    if j >= 0 and j != i:                 # (Taichi's "and" does not short-circuit)
        if nxt[j] == pos[i]:
            ok = False
    if d != STAY and d % 2 == 1:
        if bnext[_block(pos[i], d, w)] == stamp:
            ok = False
    return ok


@ti.kernel
def _pibt(moves: nd2, pos: nd1, occ: nd1, onext: nd1, bnext: nd1, nxt: nd1, cand: nd2,
          ncand: nd1, tried: nd1, partner: nd1, pending: nd1, stack: nd1, order: nd1,
          level: nd1, who: nd1, hist: nd1, stamp: ti.i32):
    """PIBT on the ranked candidates, one robot after another in priority order (most steps
    since its goal first, ties by rank): a robot takes its best candidate that no robot
    holds next and that makes no swap; a robot on it is pushed (it must move, recursively,
    with an explicit stack) and, failing that, the next candidate is tried.  A robot that
    backs away for a swap pulls its partner into its cell."""
    w = moves.shape[1]
    n = pos.shape[0]
    top_level = hist.shape[0] - 1
    ti.loop_config(serialize=True)
    for k in range(top_level + 1):
        hist[k] = 0
    ti.loop_config(serialize=True)
    for i in range(n):
        nxt[i] = -1
        hist[top_level - ti.min(level[i], top_level)] += 1
    ti.loop_config(serialize=True)
    for k in range(1, top_level + 1):
        hist[k] += hist[k - 1]
    ti.loop_config(serialize=True)
    for k in range(n):                              # counting sort, stable in rank order
        i = who[n - 1 - k]
        b = top_level - ti.min(level[i], top_level)
        hist[b] -= 1
        order[hist[b]] = i
    ti.loop_config(serialize=True)
    for o in range(n):
        root = order[o]
        if nxt[root] < 0:
            top = 0
            stack[0] = root
            tried[root] = 0
            ret = -1                                # -1 fresh, 0 child failed, 1 child moved
            while top >= 0:
                i = stack[top]
                if ret == -1 and pending[i] == 1:   # the one to pass has decided: no swap
                    pending[i] = 0
                    if nxt[partner[i]] >= 0:
                        _reverse(cand, i, ncand[i])
                        partner[i] = -1
                done = ret == 1
                pushed_child = False
                while not done and not pushed_child and tried[i] < ncand[i]:
                    d = cand[i, tried[i]]
                    tried[i] += 1
                    u = pos[i]
                    if d != STAY:
                        u = _target(pos[i], d, w)
                    if _free_to_enter(pos, occ, onext, bnext, nxt, i, d, u, stamp, w):
                        _take(onext, bnext, pos[i], d, u, stamp, w)
                        nxt[i] = u
                        j = occ[u]
                        push = False
                        if j >= 0 and u != pos[i]:
                            push = nxt[j] < 0
                        if push:
                            top += 1
                            stack[top] = j
                            tried[j] = 0
                            pushed_child = True
                        else:
                            done = True
                if pushed_child:
                    ret = -1
                elif done:
                    q = partner[i]                  # the swap's pull
                    pull = False
                    if tried[i] == 1 and q >= 0:
                        pull = nxt[q] < 0 and onext[pos[i]] != stamp and nxt[i] != pos[q]
                    if pull:
                        dq = _direction(pos[q], pos[i], w)
                        crossed = False
                        if dq % 2 == 1:
                            crossed = bnext[_block(pos[q], dq, w)] == stamp
                        if not crossed:
                            _take(onext, bnext, pos[q], dq, pos[i], stamp, w)
                            nxt[q] = pos[i]
                    ret = 1
                    top -= 1
                else:                               # nothing left: stay, and say so
                    nxt[i] = pos[i]
                    onext[pos[i]] = stamp
                    ret = 0
                    top -= 1
                    if top >= 0:                    # free the parent's crossing, if any
                        p = stack[top]
                        dl = cand[p, tried[p] - 1]
                        if dl % 2 == 1 and dl != STAY:
                            bnext[_block(pos[p], dl, w)] = 0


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
