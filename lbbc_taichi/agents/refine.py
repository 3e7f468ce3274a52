"""Lower a team plan's sum of costs while time remains: large-neighbourhood search.

Li, Chen, Harabor, Stuckey and Koenig, "Anytime multi-agent path finding via large
neighborhood search" (IJCAI 2021): from a plan that brings every robot home, take out a
*neighbourhood* of a few robots, replan them one after the other (in a random order) on the
cheapest path through space and time that meets none of the others, and keep the new paths
when their sum of costs is lower; otherwise put the old ones back.  The cost never rises.
A neighbourhood is either the robot with the most delay (picked at random in proportion
to it) with robots that stand on its path's cells at some step, or robots picked at
random, in turn.

The cheapest path (:func:`_cheapest`, one Taichi launch a robot) is a dynamic programme
over the time-expanded grid: ``cost[t, v]`` is the least cost of standing on ``v`` at step
``t``, from ``cost[t - 1]`` by a wait or one of the team's legal moves (no corner cutting)
that meets no other robot: none on ``v`` at ``t``, none coming the other way (a swap), no
diagonal across the same 2 x 2 block (a crossing).  The robot arrives at the first step from
which nobody else stands on its goal; its cost is that step's.  States that cannot beat
the budget left (their cost plus the cell's cost to the goal alone, Dijkstra's) are dropped.
Delays are counted from each robot's cost alone.

Costs are the team's: 1 for a wait or an orthogonal move, sqrt 2 for a diagonal, up to the
step from which the robot stays on its goal.  Cells are codes ``r * w + c``.
"""

import math
import time

import numpy as np
import taichi as ti

from .rules import D_COL, D_ROW, clear_of_others

#: Robots a neighbourhood takes out (Li et al.'s default).
NEIGHBOURHOOD = 8
#: A cost no path reaches (Taichi's fast math has no infinity).
UNREACHED = 1e30
#: The wait's entry in ``pred``.
WAIT = 8

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


@ti.func
def _box(t, sr, sc, gr, gc, budget, h, w):
    """The rows and columns a robot can stand on at step ``t``: within ``t`` steps of its
    start and within the budget's steps of its goal (a step moves one cell at most)."""
    k = ti.cast(ti.floor(budget - t), ti.i32)
    return (ti.max(0, sr - t, gr - k), ti.min(h - 1, sr + t, gr + k),
            ti.max(0, sc - t, gc - k), ti.min(w - 1, sc + t, gc + k))


# arguments: launched for every robot of every neighbourhood the refinement tries, a
# serial sweep each; an argpack costs a CPU launch more (bench/results/argpack-cpu.md).
@ti.kernel
def _cheapest(occ: nd2, moves: nd1, togo: nd1, start: int, goal: int, horizon: int, budget: float,
              h: int, w: int, now: nd2, arrive: nd1, pred: nd2):
    """The least cost of each cell at each step ``t <= horizon`` among the robots of ``occ``
    (``occ[t, v]``: who stands on ``v`` at ``t``, -1 nobody): ``arrive[t]``, the goal's,
    and ``pred[t, v]``, the move that reached ``v`` (its direction, ``WAIT``, -1 none).
    ``togo``: each cell's cost to the goal alone (what a state needs at the least).
    ``now``: steps ``t`` and ``t - 1`` (each step writes its box, having cleared the box
    of two steps before: everything else holds ``UNREACHED``)."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        gr, gc, sr, sc = goal // w, goal % w, start // w, start % w
        for v in range(h * w):
            now[0, v] = UNREACHED
            now[1, v] = UNREACHED
        now[0, start] = 0.0
        arrive[0] = now[0, goal]
        for t in range(1, horizon + 1):
            cur, prev = t % 2, 1 - t % 2
            if t >= 2:
                a0, a1, b0, b1 = _box(t - 2, sr, sc, gr, gc, budget, h, w)
                for r in range(a0, a1 + 1):
                    for c in range(b0, b1 + 1):
                        now[cur, r * w + c] = UNREACHED
            r0, r1, c0, c1 = _box(t, sr, sc, gr, gc, budget, h, w)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    v = r * w + c
                    best, how = UNREACHED, -1
                    ahead = togo[v]
                    # a cost is at least its steps: skip what cannot reach the goal in budget
                    if occ[t, v] < 0 and t + ahead < budget:
                        if now[prev, v] + 1.0 + ahead < budget:
                            best, how = now[prev, v] + 1.0, WAIT
                        j = occ[t - 1, v]                              # a robot leaving v now
                        # a move is legal both ways: v's own bits, reversed (reading u's in the
                        # unrolled loop below crashed Taichi 1.7.4's optimised CPU code)
                        back = ti.cast(moves[v], ti.i32)
                        for d in ti.static(range(8)):
                            u = v - D_ROW[d] * w - D_COL[d]
                            diagonal = ti.static(D_ROW[d] != 0 and D_COL[d] != 0)
                            step = ti.static(math.sqrt(2.0) if diagonal else 1.0)
                            if u >= 0 and u < h * w:
                                came = now[prev, u] + step
                                fits = came < best
                                legal = (back >> ti.static((d + 4) % 8)) & 1
                                if came + ahead >= budget or legal == 0:
                                    fits = False
                                if fits:
                                    fits = clear_of_others(occ, t, u, d, w, j)
                                if fits:
                                    best, how = came, d
                    now[cur, v] = best
                    pred[t, v] = ti.cast(how, ti.i8)
            arrive[t] = now[cur, goal]


def plan_costs(paths, goals, w):
    """``(arrival, cost, length)`` of every robot of ``paths`` (``(T+1, n)`` codes): the step
    from which it stays on its goal (-1 if it does not end there), its cost up to then (every
    step if it never arrives), and the octile length of its moves."""
    src, dst = paths[:-1], paths[1:]
    diag = (np.abs(dst // w - src // w) == 1) & (np.abs(dst % w - src % w) == 1)
    step_cost = np.where(diag, math.sqrt(2.0), 1.0)
    home = paths == goals[None, :]
    stays = np.flip(np.logical_and.accumulate(np.flip(home, 0), axis=0), 0)
    arrival = np.where(stays[-1], np.argmax(stays, axis=0), -1)
    until = np.where(arrival >= 0, arrival, len(paths) - 1)
    before = np.arange(len(src))[:, None] < until[None, :]
    cost = (step_cost * before).sum(axis=0)
    length = (np.where(src != dst, step_cost, 0.0)).sum(axis=0)
    return arrival, cost, length


#: Bytes of cost-to-go maps a refinement keeps (the robots' goals, computed as needed).
TOGO_MEMORY = 256 << 20


def move_graph(moves, w):
    """The map's legal moves as a sparse matrix of their costs (scipy), the same both ways."""
    import scipy.sparse as sp

    src, dst, val = [], [], []
    for d in range(8):
        go = np.flatnonzero(moves >> d & 1)
        src.append(go)
        dst.append(go + D_ROW[d] * w + D_COL[d])
        val.append(np.full(go.size, math.sqrt(2.0) if D_ROW[d] and D_COL[d] else 1.0))
    return sp.csr_matrix((np.concatenate(val), (np.concatenate(src), np.concatenate(dst))),
                         shape=(moves.size, moves.size))


def cost_to_go(graph, goals):
    """Each cell's cost to each of ``goals`` for a robot alone (Dijkstra over ``graph``),
    ``UNREACHED`` where it cannot get there."""
    from scipy.sparse.csgraph import dijkstra

    out = dijkstra(graph, indices=np.asarray(goals))
    return np.where(np.isfinite(out), out, UNREACHED)


class _Plan:
    """The paths being refined, padded to ``horizon + 1`` steps (each robot on its goal at
    the end), and who stands where at each step."""

    def __init__(self, paths, goals, h, w, horizon):
        steps, n = paths.shape
        cells, self.h = h * w, h
        self.paths = np.concatenate([paths, np.repeat(paths[-1:], horizon + 1 - steps, axis=0)])
        self.goals, self.w = goals, w
        self.occ = np.full((horizon + 1, cells), -1, dtype=np.int32)
        self.t = np.arange(horizon + 1)
        self.occ[self.t[:, None], self.paths] = np.arange(n)
        self.cost = plan_costs(self.paths, goals, w)[1]

    def take(self, i):
        self.occ[self.t, self.paths[:, i]] = -1

    def put(self, i, path, cost):
        self.paths[:, i] = path
        self.cost[i] = cost
        self.occ[self.t, path] = i


def _replan(plan, i, start, moves, togo, budget, buffers):
    """Robot ``i``'s cheapest path among the robots in ``plan.occ`` for less than ``budget``,
    and its cost, or ``None`` (``togo``: every cell's cost to its goal alone)."""
    goal, w = int(plan.goals[i]), plan.w
    busy = np.flatnonzero(plan.occ[:, goal] >= 0)
    first = int(busy[-1]) + 1 if busy.size else 0                # from then on nobody is there
    horizon = min(len(plan.t) - 1, int(math.floor(budget)))
    if first > horizon:
        return None
    now, arrive, pred = buffers
    _cheapest(plan.occ, moves, togo, int(start), goal, horizon, float(budget), plan.h, w, now,
              arrive, pred)
    at = arrive[first:horizon + 1]
    if not (at < budget).any():
        return None
    t_arrive = first + int(np.argmin(at))
    path = np.full(len(plan.t), goal, dtype=plan.paths.dtype)
    v = goal
    for t in range(t_arrive, 0, -1):                             # back along the moves
        path[t] = v
        d = int(pred[t, v])
        if d != WAIT:
            v -= D_ROW[d] * w + D_COL[d]
    path[0] = v
    return path, float(arrive[t_arrive])


def horizon_of(paths, goals, w):
    """The steps a refinement plans over: the plan's and its costliest robot's (room to wait)."""
    return len(paths) - 1 + int(math.ceil(plan_costs(paths, goals, w)[1].max(initial=0.0)))


def memory_bytes(paths, goals, w, cells):
    """The bytes :func:`refine` takes for ``paths`` on a map of ``cells`` cells: who stands
    where at each step, the moves that reached each cell, and the cost-to-go maps."""
    steps = horizon_of(paths, goals, w) + 1
    return steps * cells * 5 + min(TOGO_MEMORY, 8 * cells * paths.shape[1])


def refine(paths, goals, moves, w, *, seconds, seed=0, neighbourhood=NEIGHBOURHOOD):
    """Paths of no higher sum of costs than ``paths`` (``(T+1, n)`` codes, every robot home
    at the end, distinct ``goals``), found in about ``seconds``, and the cost over time:
    ``[(seconds, sum of costs), ...]``, the first the plan's own.  ``moves``: the legal
    moves' bits of every cell (:func:`.behaviours.legal_moves`), flat."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = paths.shape[1]
    goals = np.asarray(goals, dtype=paths.dtype)
    horizon = horizon_of(paths, goals, w)
    plan = _Plan(paths, goals, moves.size // w, w, horizon)
    history = [(0.0, float(plan.cost.sum()))]
    starts = paths[0]
    graph = move_graph(moves, w)
    chunk = max(1, TOGO_MEMORY // (8 * moves.size))
    alone = np.concatenate([cost_to_go(graph, goals[k:k + chunk])[np.arange(chunk)[:n - k],
                                                                   starts[k:k + chunk]]
                            for k in range(0, n, chunk)])      # each robot's cost alone
    togo = {}                                      # goals' cost-to-go maps, as they are needed

    def to(i):
        if i not in togo:
            if len(togo) >= chunk:
                togo.clear()
            togo[i] = cost_to_go(graph, [goals[i]])[0]
        return togo[i]

    buffers = (np.empty((2, moves.size)), np.empty(horizon + 1),
               np.empty(plan.occ.shape, dtype=np.int8))
    k = min(neighbourhood, n)
    rounds = 0
    while n > 0 and time.perf_counter() - t0 < seconds:
        delay = np.maximum(plan.cost - alone, 0.0)
        if delay.sum() < 1e-9:                     # every robot on its bound: nothing to gain
            break
        if rounds % 2 == 0:
            worst = int(rng.choice(n, p=delay / delay.sum()))
            near = np.flatnonzero(np.isin(plan.paths, plan.paths[:, worst]).any(axis=0))
            near = near[near != worst]
            chosen = [worst] + list(rng.choice(near, min(k - 1, near.size), replace=False))
        else:
            chosen = list(rng.choice(n, k, replace=False))
        rounds += 1
        chosen = [int(i) for i in rng.permutation(chosen)]
        old = [(plan.paths[:, i].copy(), float(plan.cost[i])) for i in chosen]
        budget = sum(c for _, c in old)
        for i in chosen:
            plan.take(i)
        done, later = [], float(alone[chosen].sum())
        for i in chosen:                   # each within what the rest leave at the least
            later -= alone[i]
            left = budget - sum(c for _, c in done) - later
            got = _replan(plan, i, starts[i], moves, to(i), left - 1e-9, buffers)
            if got is None:
                break
            plan.put(i, *got)
            done.append(got)
        if len(done) == len(chosen) and sum(c for _, c in done) < budget - 1e-9:
            history.append((time.perf_counter() - t0, float(plan.cost.sum())))
            continue
        for i in chosen[:len(done)]:
            plan.take(i)
        for i, (path, c) in zip(chosen, old):
            plan.put(i, path, c)
    arrival = plan_costs(plan.paths, goals, w)[0]
    return plan.paths[:int(arrival.max()) + 1], history
