"""LBBC's behaviours (paper section III) and the plain-descent step, as ``@ti.func``s.

An agent is stored as row ``i`` of ``st`` (int32 columns below) and ``fs`` (length,
clearance, lowest cost reached); a kernel loads it into a local :data:`Agent64`, which
the behaviours change in place (so its state stays in registers across steps).  A
*descending slope* means ground colder than any the agent has stood on: after wandering
off a spurious minimum (a flat the solver left a few ulps uneven) the agent is not
pulled back into it.  Headings are 0..7 clockwise from north (N, NE, E, SE, S, SW, W,
NW).  ``cost`` is lower toward the goal (the field's descent key).
"""

from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..errors import LbbcError
from ..scene import GOAL, WALL
from ..validation import count

# int32 state columns
ROW, COL, HEAD, BEHAVIOUR, COUNT, SIDE, ALT, STATUS, STEPS, TURNS, RNG, LAST = range(12)
N_INT = 12
LENGTH, CLEAR, BEST = range(3)
N_FLOAT = 3

#: One agent's state, held in registers while it steps.
def _agent_type(fdt):
    return ti.types.struct(row=ti.i32, col=ti.i32, head=ti.i32, behaviour=ti.i32, count=ti.i32,
                           side=ti.i32, alt=ti.i32, status=ti.i32, steps=ti.i32, turns=ti.i32,
                           rng=ti.i32, last=ti.i32, length=fdt, clear=fdt, best=fdt)


#: One agent's state, held in registers while it steps (``last``: the last step's direction,
#: -1 before the first), with float64 or float32 floats.
Agent64, Agent32 = _agent_type(ti.f64), _agent_type(ti.f32)

MOVING, REACHED, STUCK, TIMEOUT, UNREACHABLE = range(5)
STATUS_NAMES = ("moving", "reached", "stuck", "timeout", "unreachable")
# behaviours
KEEP_FORWARD, FOLLOW_WALL, FIND_SLOPE, AVOID_OBSTACLE = range(4)


@ti.func
def load_agent(st: ti.template(), fs: ti.template(), i, f64: ti.template()):
    """Agent ``i`` of the state arrays, an :data:`Agent64` (or ``Agent32``)."""
    if ti.static(f64):
        return Agent64(row=st[i, ROW], col=st[i, COL], head=st[i, HEAD], behaviour=st[i, BEHAVIOUR],
                       count=st[i, COUNT], side=st[i, SIDE], alt=st[i, ALT], status=st[i, STATUS],
                       steps=st[i, STEPS], turns=st[i, TURNS], rng=st[i, RNG], last=st[i, LAST],
                       length=fs[i, LENGTH], clear=fs[i, CLEAR], best=fs[i, BEST])
    else:
        return Agent32(row=st[i, ROW], col=st[i, COL], head=st[i, HEAD], behaviour=st[i, BEHAVIOUR],
                       count=st[i, COUNT], side=st[i, SIDE], alt=st[i, ALT], status=st[i, STATUS],
                       steps=st[i, STEPS], turns=st[i, TURNS], rng=st[i, RNG], last=st[i, LAST],
                       length=fs[i, LENGTH], clear=fs[i, CLEAR], best=fs[i, BEST])


@ti.func
def store_agent(st: ti.template(), fs: ti.template(), i, a: ti.template()):
    """Write agent ``a`` back as agent ``i``."""
    st[i, ROW] = a.row
    st[i, COL] = a.col
    st[i, HEAD] = a.head
    st[i, BEHAVIOUR] = a.behaviour
    st[i, COUNT] = a.count
    st[i, SIDE] = a.side
    st[i, ALT] = a.alt
    st[i, STATUS] = a.status
    st[i, STEPS] = a.steps
    st[i, TURNS] = a.turns
    st[i, RNG] = a.rng
    st[i, LAST] = a.last
    fs[i, LENGTH] = a.length
    fs[i, CLEAR] = a.clear
    fs[i, BEST] = a.best


@ti.func
def d_row(d):
    return ti.select(d == 7 or d <= 1, -1, ti.select(d == 2 or d == 6, 0, 1))


@ti.func
def d_col(d):
    return -d_row((d + 6) % 8)


@ti.func
def is_open(kind: ti.template(), r, c):
    return 0 <= r < kind.shape[0] and 0 <= c < kind.shape[1] and kind[r, c] != WALL


@ti.func
def _legal(kind: ti.template(), r, c, d):
    """An 8-neighbour step that enters no wall and cuts no corner."""
    dr, dc = d_row(d), d_col(d)
    ok = is_open(kind, r + dr, c + dc)
    if d % 2 == 1:
        ok = ok and is_open(kind, r + dr, c) and is_open(kind, r, c + dc)
    return ok


#: The bits of the directions up, right, down and left (0, 2, 4, 6) in a cell's legal moves
#: (:func:`legal_moves`): the 4-connected model's.
ORTHOGONAL = 0b01010101


@ti.kernel
def legal_moves(kind: ti.types.ndarray(ndim=2), moves: ti.types.ndarray(ndim=2)):
    """``moves[r, c]`` has bit ``d`` set when the step from ``(r, c)`` in direction ``d``
    is legal: worked out once per map, so a step tests one bit instead of three cells."""
    for r, c in kind:
        bits = 0
        for d in range(8):
            if _legal(kind, r, c, d):
                bits |= 1 << d
        moves[r, c] = ti.cast(bits, ti.u8)


def moves_of(kind, model=8):
    """Every cell's legal moves' bits (:func:`legal_moves`) on the model ``model``, a new
    ``u8`` device array the shape of ``kind`` (a device array): 8, or 4 (the orthogonal bits,
    :data:`ORTHOGONAL`, only)."""
    moves = ti.ndarray(ti.u8, shape=kind.shape)
    legal_moves(kind, moves)
    if model == 4:
        moves.from_numpy(moves.to_numpy() & ORTHOGONAL)
    return moves


@ti.func
def can_move(moves: ti.template(), r, c, d):
    """Whether the step from ``(r, c)`` in direction ``d`` is legal (see :func:`legal_moves`)."""
    return (ti.cast(moves[r, c], ti.i32) >> d) & 1 == 1


@ti.func
def coldest(moves: ti.template(), cost: ti.template(), r, c):
    """Direction of the coldest legal neighbour (-1 if none) and its cost."""
    best = -1
    best_v = 0.0
    for d in range(8):
        if can_move(moves, r, c, d):
            v = cost[r + d_row(d), c + d_col(d)]
            if best < 0 or v < best_v:
                best, best_v = d, v
    return best, best_v


@ti.func
def xorshift32(state):
    """The next state of a xorshift32 generator (an ``i32`` random state, never 0), as
    ``u32``; stored back with ``ti.cast(x, ti.i32)``."""
    x = ti.cast(state, ti.u32)
    x ^= x << 13
    x ^= x >> 17
    x ^= x << 5
    return x


@ti.func
def rand(a: ti.template()):
    """xorshift32 on the agent's own state; a float in [0, 1)."""
    x = xorshift32(a.rng)
    a.rng = ti.cast(x, ti.i32)
    return ti.cast(x >> 8, ti.f32) / 16777216.0


@ti.func
def move(kind: ti.template(), cost: ti.template(), a: ti.template(), clear: ti.template(),
         paths: ti.template(), i, d):
    """Step agent ``i`` in direction ``d`` (already checked legal); record the cell.  A turn is
    a step in another direction than the last step's (as :func:`.metrics.turns` counts)."""
    if a.last >= 0 and d != a.last:
        a.turns += 1
    a.last = d
    a.head = d
    a.row += d_row(d)
    a.col += d_col(d)
    a.steps += 1
    a.length += ti.select(d % 2 == 1, ti.sqrt(2.0), 1.0)
    a.clear = ti.min(a.clear, clear[a.row, a.col])
    a.best = ti.min(a.best, cost[a.row, a.col])
    if a.steps < paths.shape[1]:
        paths[i, a.steps] = a.row * kind.shape[1] + a.col
    if kind[a.row, a.col] == GOAL:
        a.status = REACHED


@ti.func
def descent_step(kind: ti.template(), moves: ti.template(), cost: ti.template(), a: ti.template(),
                 clear: ti.template(), paths: ti.template(), i):
    """The paper's earlier planner: to the coldest neighbour; stuck when none is strictly colder."""
    r, c = a.row, a.col
    d, v = coldest(moves, cost, r, c)
    if d >= 0 and v < cost[r, c]:
        move(kind, cost, a, clear, paths, i, d)
    else:
        a.status = STUCK


@ti.func
def avoid_obstacle(kind: ti.template(), moves: ti.template(), cost: ti.template(), a: ti.template(),
                   clear: ti.template(), paths: ti.template(), i, follow_steps):
    """The way ahead is a wall: back up, turn 90 degrees left and right alternately, follow the wall."""
    h = a.head
    back = (h + 4) % 8
    r, c = a.row, a.col
    if can_move(moves, r, c, back):
        move(kind, cost, a, clear, paths, i, back)
    turn = ti.select(a.alt == 0, 6, 2)             # left (-90) or right (+90)
    a.alt = 1 - a.alt
    a.head = (h + turn) % 8
    a.side = ti.select(turn == 6, 2, 6)           # the wall is on the side we turned from
    a.behaviour = FOLLOW_WALL
    a.count = follow_steps


@ti.func
def follow_wall(kind: ti.template(), moves: ti.template(), cost: ti.template(), a: ti.template(),
                clear: ti.template(), paths: ti.template(), i):
    """Turn gradually (45 degrees) until the heading runs along the wall, and move along it."""
    r, c = a.row, a.col
    side = a.side
    h = a.head
    # hug the wall: first try 45 degrees toward the wall side, then turn away 45 degrees at a time
    start = ti.select(side == 2, (h + 1) % 8, (h + 7) % 8)
    step = ti.select(side == 2, 7, 1)
    d = start
    found = -1
    for k in range(8):
        if found < 0 and can_move(moves, r, c, d):
            found = d
        d = (d + step) % 8
    if found >= 0:
        move(kind, cost, a, clear, paths, i, found)
    a.count -= 1
    if a.count <= 0:
        a.behaviour = FIND_SLOPE


@ti.func
def find_slope(kind: ti.template(), moves: ti.template(), cost: ti.template(), a: ti.template(),
               clear: ti.template(), paths: ti.template(), i, turn_prob, d, slope):
    """Turn toward a colder neighbour if there is one (``slope``: the coldest neighbour ``d``
    is colder than here and than any ground reached); else wander, hoping to meet a slope."""
    r, c = a.row, a.col
    if slope:
        move(kind, cost, a, clear, paths, i, d)
        a.behaviour = KEEP_FORWARD
    else:
        h = a.head
        x = rand(a)
        if x < turn_prob:
            h = (h + ti.select(x < turn_prob / 2, 1, 7)) % 8
        if can_move(moves, r, c, h):
            move(kind, cost, a, clear, paths, i, h)
        else:
            a.head = h


@ti.func
def colder_ahead(cost: ti.template(), a: ti.template(), r, c, h):
    """Whether the (legal) cell ahead is colder than here and than any ground reached."""
    return cost[r + d_row(h), c + d_col(h)] < ti.min(cost[r, c], a.best)


@ti.func
def lbbc_step(kind: ti.template(), moves: ti.template(), cost: ti.template(), a: ti.template(),
              clear: ti.template(), paths: ti.template(), i, follow_steps, turn_prob,
              paper: ti.template()):
    """The arbiter: one behaviour per step, highest priority first (DESIGN section 4).

    A wall ahead hands over to avoid-obstacle only when no neighbour leads to colder
    ground; otherwise find-slope simply turns toward that neighbour.

    ``paper`` (static) is the paper's arbitration: keep-forward moves ahead whenever the
    cell ahead is colder, and follow-wall runs its course.  Otherwise (``lbbc``) a
    descending slope comes first: where a neighbour is colder than here and than any
    ground reached, the agent steps to the coldest, as plain descent does; keep-forward
    decides the ties (the cell ahead as cold as the coldest), and the behaviours take
    over where the field gives no slope (flats, spurious minima).
    """
    r, c = a.row, a.col
    h = a.head
    d, v = coldest(moves, cost, r, c)
    slope = d >= 0 and v < ti.min(cost[r, c], a.best)
    if ti.static(not paper) and slope:
        if can_move(moves, r, c, h) and cost[r + d_row(h), c + d_col(h)] == v:
            d = h                                                # keep-forward on a tie
        move(kind, cost, a, clear, paths, i, d)
        a.behaviour = KEEP_FORWARD
    elif a.behaviour == FOLLOW_WALL:
        follow_wall(kind, moves, cost, a, clear, paths, i)
    else:
        blocked = not can_move(moves, r, c, h)
        if blocked and not slope:
            avoid_obstacle(kind, moves, cost, a, clear, paths, i, follow_steps)
        elif not blocked and colder_ahead(cost, a, r, c, h):
            move(kind, cost, a, clear, paths, i, h)              # keep-forward
            a.behaviour = KEEP_FORWARD
        else:
            find_slope(kind, moves, cost, a, clear, paths, i, turn_prob, d, slope)


@dataclass(frozen=True)
class Params:
    """LBBC's parameters (defaults scale with the grid: ``None`` means "from the scene").

    Attributes
    ----------
    max_steps : int
        Steps before an agent times out (default ``8 * (H + W)``).
    follow_steps : int
        Steps of follow-wall after avoid-obstacle (default ``max(H, W)``).
    turn_prob : float
        Chance per wandering step (find-slope on a flat) to turn 45 degrees.
    """

    max_steps: int = None
    follow_steps: int = None
    turn_prob: float = 0.2

    def resolved(self, shape):
        """These parameters with the scene's defaults filled in, checked."""
        h, w = shape
        if isinstance(self.turn_prob, bool) or not isinstance(self.turn_prob, (int, float)) \
                or not 0.0 <= self.turn_prob <= 1.0:
            raise LbbcError(f"turn_prob: expected a probability in [0, 1], got {self.turn_prob!r}")
        steps = 8 * (h + w) if self.max_steps is None else count(self.max_steps, "max_steps", 1)
        follow = max(h, w) if self.follow_steps is None else count(self.follow_steps, "follow_steps", 1)
        return Params(max_steps=steps, follow_steps=follow, turn_prob=float(self.turn_prob))


def seed_states(n, seed):
    """Per-agent xorshift states from ``(seed, index)`` (SplitMix-style), never zero."""
    with np.errstate(over="ignore"):
        return _splitmix(n, seed)


def _splitmix(n, seed):
    x = (np.arange(n, dtype=np.uint64) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
         + np.uint64(0x632BE59BD9B4E019))
    x ^= x >> np.uint64(30)
    x *= np.uint64(0xBF58476D1CE4E5B9)
    x ^= x >> np.uint64(27)
    x *= np.uint64(0x94D049BB133111EB)
    x ^= x >> np.uint64(31)
    s = (x & np.uint64(0xFFFFFFFF)).astype(np.uint32)
    s[s == 0] = 1
    return s.view(np.int32)
