"""Completeness for a team: LaCAM's search over configurations, PIBT its successor generator.

LaCAM (Okumura, "LaCAM: Search-based algorithm for quick multi-agent pathfinding", AAAI
2023) runs a depth-first search whose nodes are *configurations* (every robot's cell).  A
node's successors come from PIBT (:mod:`.team_resolve`, the team's own kernels) under
*constraints* that fix chosen robots' next cells: each node keeps a breadth-first tree of
constraints -- none first, then the first robot in its priority order on each of its
candidate cells, then the second robot under each of those, and so on -- and each visit of
the node takes the next constraint of its tree and asks PIBT for the configuration that
honours it.  A configuration seen before sends the search back to its node; one never
seen becomes a new node.  Every node's tree, exhausted, holds every combination of its
robots' moves, so the search reaches every configuration that can be reached: it finds the
goal configuration whenever one exists, and when every tree is exhausted without it, none
does (``unsolvable``).

Configurations are hashed as their bytes (numpy), steps are checked for collisions in
numpy (a constrained robot may leave another nowhere to go), and the kernels are the
team's: rank, then PIBT with the constraints taken first.  Moves are reversible (a step
from one configuration to another is legal both ways), so the configurations reachable
from any reachable one are those reachable from the start: a search may begin where PIBT
alone stopped, and its proof of ``unsolvable`` holds for the start.
"""

import collections
import time

import numpy as np
import taichi as ti

from .rules import D_COL, D_ROW, legal_step
from .team_rank import LEVEL, NXT, POS, WHO, _rank_all, nd1, nd2

#: Bytes a search node takes besides its configuration and priorities (Python objects,
#: the table's entry): what the node budget of a search's memory counts.
NODE_OVERHEAD = 600


class _Node:
    """A configuration of the search: cells, priority levels, the node it came from, and
    its tree of constraints still to try (``(parent constraint, robot, cell, depth)``)."""

    __slots__ = ("config", "level", "parent", "tree", "order")

    def __init__(self, config, level, parent, order):
        self.config, self.level, self.parent, self.order = config, level, parent, order
        self.tree = collections.deque([(None, -1, -1, 0)])


@ti.kernel
def _load(robot: nd2, occ: nd1, config: nd1, level: nd1):
    """Put every robot on its cell of ``config`` with its priority ``level``."""
    for i in range(robot.shape[0]):
        occ[robot[i, POS]] = -1
    for i in range(robot.shape[0]):
        robot[i, POS] = config[i]
        robot[i, LEVEL] = level[i]
        occ[config[i]] = i


def _candidates(moves, cost, gid, cell, w):
    """The cells a robot on ``cell`` may take next: its own and its legal neighbours,
    coldest first on its field ``cost[gid]``."""
    r, c = divmod(int(cell), w)
    bits = int(moves[r, c])
    out = [cell] + [(r + D_ROW[d]) * w + c + D_COL[d] for d in range(8) if bits >> d & 1]
    return sorted(out, key=lambda u: cost[gid, u // w, u % w])


def search(state, goals, reachable, moves, cost, gid, w, *, stamp, time_limit, node_budget,
           cap):
    """LaCAM from the team's configuration in ``state`` (its ``robot`` table on the device)
    to every ``reachable`` robot on its ``goals`` (cells, as codes; ``moves`` the legal
    moves' bits per cell, ``cost[gid[i]]`` robot ``i``'s field as a descent key, ``w`` the
    grid's width).  Returns ``(status, configs, stamp)``: ``"solved"`` and the
    configurations from the start to the goal's, ``"unsolvable"`` (every constraint tree
    exhausted) or ``"timeout"`` (``time_limit`` seconds, or ``node_budget`` nodes) and the
    configurations to the node closest to the goal (most robots home, then the least total
    cost); ``stamp`` the last of the step stamps it used, from ``stamp`` on."""
    robot = state.robot.to_numpy()
    n = robot.shape[0]
    config = robot[:, POS].astype(np.int32)
    level = robot[:, LEVEL].astype(np.int32)
    flat_cost = cost.reshape(cost.shape[0], -1)
    cfg_dev = ti.ndarray(ti.i32, shape=n)
    lvl_dev = ti.ndarray(ti.i32, shape=n)
    fixed = np.full(n, -1, dtype=np.int32)

    rank = np.empty(n, dtype=np.int64)
    rank[robot[:, WHO]] = np.arange(n)

    def order_of(lvl):                 # PIBT's priority: most steps since its goal first
        return np.lexsort((rank, -lvl))

    def score(node):
        home = int(np.count_nonzero((node.config == goals) & reachable))
        return home, -float(flat_cost[gid, node.config].sum())

    root = _Node(config, level, None, order_of(level))
    explored = {config.tobytes(): root}
    stack, best = [root], root
    deadline = time.perf_counter() + time_limit
    status = "unsolvable"
    while stack:
        if time.perf_counter() > deadline or len(explored) > node_budget:
            status = "timeout"
            break
        node = stack[-1]
        if np.all((node.config == goals)[reachable]):
            best, status = node, "solved"
            break
        if not node.tree:
            stack.pop()
            continue
        constraint = node.tree.popleft()
        _, _, _, depth = constraint
        if depth < n:
            i = int(node.order[depth])
            for u in _candidates(moves, cost, gid[i], node.config[i], w):
                node.tree.append((constraint, i, u, depth + 1))
        stamp += 1
        nxt = _constrained_step(state, node, constraint, fixed, cfg_dev, lvl_dev, stamp)
        if not legal_step(node.config, nxt, w):
            continue
        key = nxt.tobytes()
        if key in explored:
            stack.append(explored[key])
            continue
        lvl = np.where(nxt == goals, 0, np.minimum(node.level + 1, cap)).astype(np.int32)
        child = _Node(nxt, lvl, node, order_of(lvl))
        explored[key] = child
        stack.append(child)
        if score(child) > score(best):
            best = child
    fixed[:] = -1
    state.fixed.from_numpy(fixed)
    configs = []
    node = best
    while node is not None:
        configs.append(node.config)
        node = node.parent
    return status, np.asarray(configs[::-1], dtype=np.int64), stamp


def _constrained_step(state, node, constraint, fixed, cfg_dev, lvl_dev, stamp):
    """The team's next configuration from ``node`` by one PIBT step on the device (step
    ``stamp``), each robot that ``constraint`` (a chain of ``(parent, robot, cell, depth)``)
    names fixed on its cell; ``fixed``, ``cfg_dev`` and ``lvl_dev`` are work arrays."""
    fixed[:] = -1
    c = constraint
    while c is not None and c[1] >= 0:
        fixed[c[1]] = c[2]
        c = c[0]
    cfg_dev.from_numpy(node.config)
    lvl_dev.from_numpy(node.level)
    _load(state.robot, state.occ, cfg_dev, lvl_dev)
    state.fixed.from_numpy(fixed)
    _rank_all(state.cost, state.moves, state.roomy, state.occ, state.cand, state.near,
              state.robot, 0, state.jitter)
    state.resolve(stamp)
    return state.robot.to_numpy()[:, NXT].astype(np.int32)
