"""LBBC's behaviours (paper section III) and the plain-descent step, as ``@ti.func``s.

An agent is row ``i`` of ``st`` (int32 columns below) and ``fs`` (length,
clearance, lowest cost reached).  A *descending slope* means ground colder than
any the agent has stood on: after wandering off a spurious minimum (a flat the
solver left a few ulps uneven) the agent is not pulled back into it.  Headings are 0..7 clockwise from north (N, NE, E, SE, S, SW, W, NW).
``cost`` is lower toward the goal (the temperature ``u`` itself).
"""

import taichi as ti

from ..scene import GOAL, WALL

# int32 state columns
ROW, COL, HEAD, BEHAVIOUR, COUNT, SIDE, ALT, STATUS, STEPS, TURNS, RNG = range(11)
N_INT = 11
LENGTH, CLEAR, BEST = range(3)
N_FLOAT = 3

MOVING, REACHED, STUCK, TIMEOUT, UNREACHABLE = range(5)
STATUS_NAMES = ("moving", "reached", "stuck", "timeout", "unreachable")
# behaviours
KEEP_FORWARD, FOLLOW_WALL, FIND_SLOPE, AVOID_OBSTACLE = range(4)
BEHAVIOUR_NAMES = ("keep-forward", "follow-wall", "find-slope", "avoid-obstacle")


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
def can_move(kind: ti.template(), r, c, d):
    """An 8-neighbour step that enters no wall and cuts no corner."""
    dr, dc = d_row(d), d_col(d)
    ok = is_open(kind, r + dr, c + dc)
    if d % 2 == 1:
        ok = ok and is_open(kind, r + dr, c) and is_open(kind, r, c + dc)
    return ok


@ti.func
def coldest(kind: ti.template(), cost: ti.template(), r, c):
    """Direction of the coldest legal neighbour (-1 if none) and its cost."""
    best = -1
    best_v = 0.0
    for d in range(8):
        if can_move(kind, r, c, d):
            v = cost[r + d_row(d), c + d_col(d)]
            if best < 0 or v < best_v:
                best, best_v = d, v
    return best, best_v


@ti.func
def rand(st: ti.template(), i):
    """xorshift32 on the agent's own state; a float in [0, 1)."""
    x = ti.cast(st[i, RNG], ti.u32)
    x ^= x << 13
    x ^= x >> 17
    x ^= x << 5
    st[i, RNG] = ti.cast(x, ti.i32)
    return ti.cast(x >> 8, ti.f32) / 16777216.0


@ti.func
def move(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
         clear: ti.template(), paths: ti.template(), i, d):
    """Step agent ``i`` in direction ``d`` (already checked legal); record the cell."""
    if st[i, STEPS] > 0 and d != st[i, HEAD]:
        st[i, TURNS] += 1
    st[i, HEAD] = d
    st[i, ROW] += d_row(d)
    st[i, COL] += d_col(d)
    st[i, STEPS] += 1
    fs[i, LENGTH] += ti.select(d % 2 == 1, ti.sqrt(2.0), 1.0)
    fs[i, CLEAR] = ti.min(fs[i, CLEAR], clear[st[i, ROW], st[i, COL]])
    fs[i, BEST] = ti.min(fs[i, BEST], cost[st[i, ROW], st[i, COL]])
    if st[i, STEPS] < paths.shape[1]:
        paths[i, st[i, STEPS]] = st[i, ROW] * kind.shape[1] + st[i, COL]
    if kind[st[i, ROW], st[i, COL]] == GOAL:
        st[i, STATUS] = REACHED


@ti.func
def descent_step(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
                 clear: ti.template(), paths: ti.template(), i):
    """The paper's earlier planner: to the coldest neighbour; stuck when none is strictly colder."""
    r, c = st[i, ROW], st[i, COL]
    d, v = coldest(kind, cost, r, c)
    if d >= 0 and v < cost[r, c]:
        move(kind, cost, st, fs, clear, paths, i, d)
    else:
        st[i, STATUS] = STUCK


@ti.func
def avoid_obstacle(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
                   clear: ti.template(), paths: ti.template(), i, follow_steps):
    """The way ahead is a wall: back up, turn 90 degrees left and right alternately, follow the wall."""
    h = st[i, HEAD]
    back = (h + 4) % 8
    r, c = st[i, ROW], st[i, COL]
    if can_move(kind, r, c, back):
        move(kind, cost, st, fs, clear, paths, i, back)
    turn = ti.select(st[i, ALT] == 0, 6, 2)             # left (-90) or right (+90)
    st[i, ALT] = 1 - st[i, ALT]
    st[i, HEAD] = (h + turn) % 8
    st[i, SIDE] = ti.select(turn == 6, 2, 6)           # the wall is on the side we turned from
    st[i, BEHAVIOUR] = FOLLOW_WALL
    st[i, COUNT] = follow_steps


@ti.func
def follow_wall(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
                clear: ti.template(), paths: ti.template(), i):
    """Turn gradually (45 degrees) until the heading runs along the wall, and move along it."""
    r, c = st[i, ROW], st[i, COL]
    side = st[i, SIDE]
    h = st[i, HEAD]
    # hug the wall: first try 45 degrees toward the wall side, then turn away 45 degrees at a time
    start = ti.select(side == 2, (h + 1) % 8, (h + 7) % 8)
    step = ti.select(side == 2, 7, 1)
    d = start
    found = -1
    for k in range(8):
        if found < 0 and can_move(kind, r, c, d):
            found = d
        d = (d + step) % 8
    if found >= 0:
        move(kind, cost, st, fs, clear, paths, i, found)
    st[i, COUNT] -= 1
    if st[i, COUNT] <= 0:
        st[i, BEHAVIOUR] = FIND_SLOPE


@ti.func
def find_slope(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
               clear: ti.template(), paths: ti.template(), i, turn_prob, d, slope):
    """Turn toward a colder neighbour if there is one (``slope``: the coldest neighbour ``d``
    is colder than here and than any ground reached); else wander, hoping to meet a slope."""
    r, c = st[i, ROW], st[i, COL]
    if slope:
        move(kind, cost, st, fs, clear, paths, i, d)
        st[i, BEHAVIOUR] = KEEP_FORWARD
    else:
        h = st[i, HEAD]
        x = rand(st, i)
        if x < turn_prob:
            h = (h + ti.select(x < turn_prob / 2, 1, 7)) % 8
        if can_move(kind, r, c, h):
            move(kind, cost, st, fs, clear, paths, i, h)
        else:
            st[i, HEAD] = h


@ti.func
def colder_ahead(cost: ti.template(), st: ti.template(), fs: ti.template(), i, r, c, h):
    """Whether the (legal) cell ahead is colder than here and than any ground reached."""
    return cost[r + d_row(h), c + d_col(h)] < ti.min(cost[r, c], fs[i, BEST])


@ti.func
def lbbc_step(kind: ti.template(), cost: ti.template(), st: ti.template(), fs: ti.template(),
              clear: ti.template(), paths: ti.template(), i, follow_steps, turn_prob):
    """The arbiter: one behaviour per step, highest priority first (DESIGN section 4).

    A wall ahead hands over to avoid-obstacle only when no neighbour leads to colder
    ground; otherwise find-slope simply turns toward that neighbour.
    """
    if st[i, BEHAVIOUR] == FOLLOW_WALL:
        follow_wall(kind, cost, st, fs, clear, paths, i)
    else:
        r, c = st[i, ROW], st[i, COL]
        h = st[i, HEAD]
        blocked = not can_move(kind, r, c, h)
        d, v = coldest(kind, cost, r, c)
        slope = d >= 0 and v < ti.min(cost[r, c], fs[i, BEST])
        if blocked and not slope:
            avoid_obstacle(kind, cost, st, fs, clear, paths, i, follow_steps)
        elif not blocked and colder_ahead(cost, st, fs, i, r, c, h):
            move(kind, cost, st, fs, clear, paths, i, h)              # keep-forward
            st[i, BEHAVIOUR] = KEEP_FORWARD
        else:
            find_slope(kind, cost, st, fs, clear, paths, i, turn_prob, d, slope)
