"""A team step's second stage: PIBT, priority inheritance with backtracking (Okumura,
Machida, Défago and Tamura, AI Journal 2022), on the ranked candidates, one robot after
another in priority order on one device thread, with an explicit stack.  Off the CPU the
serial loops run in launches of a bounded number of passes, and every step is checked on
the device (a device may end a launch's loops early: lavapipe after 65,535 passes).

Optionally (:data:`UNCONTENDED_FIRST`), every robot that contends with none takes its best
cell first, in parallel: a cell that is empty now (or that a robot decided in an earlier
round leaves, not for this robot's cell), that no other undecided robot has among its
candidates, whose diagonal (if it is one) no other candidate crosses, and no swap partner
involved.  The serial resolution would give it that cell whatever the order -- first come,
or pushed there by a robot that wants its cell, which it then finds being left -- so the
plans are the same, and only the robots that contend wait for the one thread."""

import taichi as ti

from .. import backend
from ..errors import LbbcError
from .rules import STAY, block, free_to_enter, target
from .team_rank import (LEVEL, NCAND, NXT, ORDER, PARTNER, PENDING, POS, STACK, TRIED, WHO,
                        _reverse, nd1, nd2)


@ti.func
def _take(onext: ti.template(), bnext: ti.template(), p, d, u, stamp, w):
    """Mark cell ``u`` held next, and the block a diagonal ``d`` from ``p`` crosses."""
    onext[u] = stamp
    if d != STAY and d % 2 == 1:
        bnext[block(p, d, w)] = stamp


#: Robots that contend with none move in parallel passes before the serial resolution.  Off
#: by default: on this 2-core CPU a step took 12.6 ms with it against 5.4 ms without (10^4
#: robots on random512-20-0; 101 against 56 ms at 10^5), and on Vulkan (lavapipe) 66
#: against 48 ms, with 31 % of the robots in contention at 10^4 and 74-97 % at 10^5: the
#: serial resolution of an uncontended robot costs about what its parallel test does.
UNCONTENDED_FIRST = False
#: Parallel rounds: a robot decided in one round claims no other cell in the next, which
#: can leave a neighbour alone on its best cell.
ROUNDS = 3


@ti.func
def _claim(claims: ti.template(), row: ti.template(), at, i, mark: ti.template(), stamp):
    """Claim ``claims[row, at]`` for robot ``i`` (the last robot to write it), or
    (``mark``) mark it ``stamp`` in ``claims[row + 2]`` where another robot claimed it too."""
    if ti.static(mark):
        if claims[row, at] != i:
            claims[row + 2, at] = stamp
    else:
        claims[row, at] = i


@ti.func
def _claims(claims: ti.template(), cand: ti.template(), robot: ti.template(), i, w,
            mark: ti.template(), stamp):
    """:func:`_claim` the cells robot ``i``'s moves enter (row 0) and the blocks its
    diagonals cross (row 1)."""
    p = robot[i, POS]
    for k in range(robot[i, NCAND]):
        d = cand[i, k]
        if d != STAY:
            _claim(claims, 0, target(p, d, w), i, mark, stamp)
            if d % 2 == 1:
                _claim(claims, 1, block(p, d, w), i, mark, stamp)


@ti.func
def _uncontended(occ: ti.template(), onext: ti.template(), bnext: ti.template(),
                 cand: ti.template(), robot: ti.template(), claims: ti.template(),
                 state: ti.template(), counts: ti.template(), stamp, w):
    """The robots that contend with none take their best cells, in ``ROUNDS`` parallel
    rounds (see the module's note); ``counts[2]``: how many.  ``state[i]``: 1 a swap's
    partner (never alone), ``2 + r`` decided in round ``r`` (``2 + ROUNDS``: beforehand,
    its cell fixed), else 0.  A robot's best cell may hold a robot that an earlier round
    decided away (not into the cell it leaves: that would be a swap)."""
    n = robot.shape[0]
    for i in range(n):
        state[i] = ti.select(robot[i, NXT] >= 0, 2 + ROUNDS, 0)
    for i in range(n):
        if robot[i, PARTNER] >= 0:
            state[i] = 1
            state[robot[i, PARTNER]] = 1
    for r in ti.static(range(ROUNDS)):
        mark = stamp * ROUNDS + r
        for i in range(n):                          # every undecided robot claims
            if state[i] < 2:
                _claims(claims, cand, robot, i, w, False, mark)
        for i in range(n):
            if state[i] < 2:
                _claims(claims, cand, robot, i, w, True, mark)
        for i in range(n):
            d = cand[i, 0]
            if state[i] == 0 and d != STAY:
                p = robot[i, POS]
                u = target(p, d, w)
                j = occ[u]
                alone = claims[2, u] != mark and onext[u] != stamp
                if j >= 0:
                    settled = state[j] >= 2 and (state[j] < 2 + r or state[j] == 2 + ROUNDS)
                    alone = alone and settled and robot[j, NXT] != p
                if d % 2 == 1:
                    b = block(p, d, w)
                    alone = alone and claims[3, b] != mark and bnext[b] != stamp
                if alone:
                    _take(onext, bnext, p, d, u, stamp, w)
                    robot[i, NXT] = u
                    robot[i, TRIED] = 1
                    state[i] = 2 + r
                    counts[2] += 1


@ti.kernel
def _prepare(moves: nd2, onext: nd1, bnext: nd1, robot: nd2, hist: nd1, fixed: nd1,
             stamp: ti.i32, serial: ti.template()):
    """Every robot's next cell cleared, those with ``fixed[i] >= 0`` (LaCAM's constraints,
    :mod:`.lacam`) take that cell first, and ``hist``: where each priority level's robots
    start in the order (levels of most steps since the goal first).  ``serial``: the loops
    on one thread (the CPU: a parallel loop costs more to start than these take)."""
    w = moves.shape[1]
    n = robot.shape[0]
    top_level = hist.shape[0] - 1
    ti.loop_config(serialize=serial)
    for k in range(top_level + 1):
        hist[k] = 0
    ti.loop_config(serialize=serial)
    for i in range(n):
        robot[i, NXT] = -1
        hist[top_level - ti.min(robot[i, LEVEL], top_level)] += 1
    ti.loop_config(serialize=serial)
    for i in range(n):
        if fixed[i] >= 0:
            d = STAY
            if fixed[i] != robot[i, POS]:
                d = _direction(robot[i, POS], fixed[i], w)
            _take(onext, bnext, robot[i, POS], d, fixed[i], stamp, w)
            robot[i, NXT] = fixed[i]
    ti.loop_config(serialize=True)
    for _ in range(1):
        acc = 0
        for k in range(top_level + 1):
            acc += hist[k]
            hist[k] = acc


@ti.kernel
def _order(robot: nd2, hist: nd1, lo: ti.i32, hi: ti.i32):
    """Positions ``lo .. hi - 1`` of a counting sort of the robots by priority level into
    column ``ORDER``, stable in rank order (column ``WHO``, taken from the last)."""
    n = robot.shape[0]
    top_level = hist.shape[0] - 1
    ti.loop_config(serialize=True)
    for k in range(lo, hi):
        i = robot[n - 1 - k, WHO]
        b = top_level - ti.min(robot[i, LEVEL], top_level)
        hist[b] -= 1
        robot[hist[b], ORDER] = i


# arguments: launched every team step (bench/results/argpack-cpu.md: an argpack costs a
# CPU launch more).
@ti.kernel
def _uncontended_pass(moves: nd2, occ: nd1, onext: nd1, bnext: nd1, cand: nd2, robot: nd2,
                      claims: nd2, state: nd1, counts: nd1, stamp: ti.i32):
    """:func:`_uncontended` in a launch of its own."""
    _uncontended(occ, onext, bnext, cand, robot, claims, state, counts, stamp, moves.shape[1])


# arguments: launched every team step (bench/results/argpack-cpu.md: an argpack costs a
# CPU launch more).
# long: PIBT's explicit stack on one device thread: push, pop and the swap share the
# robot's state in registers across the loop.
@ti.kernel
def _pibt(moves: nd2, occ: nd1, onext: nd1, bnext: nd1, cand: nd2, robot: nd2, stamp: ti.i32,
          lo: ti.i32, budget: ti.i32, progress: nd1):
    """PIBT on the ranked candidates for the roots of the priority order from ``lo``, one
    after another, until the loops have run ``budget`` passes (``progress[0]``: the next
    root; the roots after it wait for the next launch): a robot takes its best candidate
    that no robot holds next and that makes no swap; a robot on it is pushed (it must move,
    recursively, with an explicit stack) and, failing that, the next candidate is tried.  A
    robot that backs away for a swap pulls its partner into its cell.  A fixed robot took
    its cell first, whatever it costs the others: the caller checks the step."""
    w = moves.shape[1]
    n = robot.shape[0]
    ti.loop_config(serialize=True)
    for _ in range(1):
        o = lo
        passes = 0
        while o < n and passes < budget:
            root = robot[o, ORDER]
            o += 1
            passes += 1
            if robot[root, NXT] < 0:
                top = 0
                robot[0, STACK] = root
                robot[root, TRIED] = 0
                ret = -1                                # -1 fresh, 0 child failed, 1 child moved
                while top >= 0:
                    passes += 1
                    i = robot[top, STACK]
                    if ret == -1 and robot[i, PENDING] == 1:   # the one to pass has decided: no swap
                        robot[i, PENDING] = 0
                        if robot[robot[i, PARTNER], NXT] >= 0:
                            _reverse(cand, i, robot[i, NCAND])
                            robot[i, PARTNER] = -1
                    done = ret == 1
                    pushed_child = False
                    while not done and not pushed_child and robot[i, TRIED] < robot[i, NCAND]:
                        passes += 1
                        d = cand[i, robot[i, TRIED]]
                        robot[i, TRIED] += 1
                        u = robot[i, POS]
                        if d != STAY:
                            u = target(robot[i, POS], d, w)
                        j = occ[u]
                        its_next = -1
                        if j >= 0 and j != i:        # (Taichi's "and" does not short-circuit)
                            its_next = robot[j, NXT]
                        if free_to_enter(onext, bnext, robot[i, POS], d, u, its_next, stamp, w):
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
                                crossed = bnext[block(robot[q, POS], dq, w)] == stamp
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
                                bnext[block(robot[p, POS], dl, w)] = 0


        progress[0] = o

#: Off the CPU the serial loops run in launches of at most this many passes (robots of the
#: sort, loop passes of PIBT, which stops at a root's end once past it): lavapipe ends a
#: shader invocation's loops after 65,535 passes in all, and a serial resolution of 6,000
#: robots in one launch was cut short there (measured: 18,525 collisions in 60 steps).
SERIAL_PASSES = 8192


@ti.kernel
def _check(robot: nd2, occ: nd1, owners: nd2, moves: nd2, out: nd1):
    """``out[0]``: robots whose next cell is missing, or is another robot's next cell, or
    makes a swap, or whose diagonal crosses another's (``owners``: scratch, each cell's and
    block's last claimant).  Zero for every step the serial resolution ran to its end."""
    w = moves.shape[1]
    cells = moves.shape[0] * w
    for i in range(robot.shape[0]):
        q = robot[i, NXT]
        if 0 <= q < cells:
            owners[0, q] = i
            if q != robot[i, POS]:
                d = _direction(robot[i, POS], q, w)
                if d % 2 == 1:
                    owners[1, block(robot[i, POS], d, w)] = i
    for i in range(robot.shape[0]):
        p, q = robot[i, POS], robot[i, NXT]
        bad = not (0 <= q < cells)
        if not bad:
            bad = owners[0, q] != i
            j = occ[q]
            if j >= 0 and j != i:
                if robot[j, NXT] == p:
                    bad = True
            if q != p:
                d = _direction(p, q, w)
                if d % 2 == 1:
                    if owners[1, block(p, d, w)] != i:
                        bad = True
        if bad:
            out[0] += 1


def resolve(team, stamp):
    """Every robot's next cell (column ``NXT``) for the step stamped ``stamp``: the fixed
    first, then (``UNCONTENDED_FIRST``) those that contend with none in parallel, then PIBT
    in priority order; ``team`` holds the arrays (:class:`.team._State`)."""
    n = team.robot.shape[0]
    serial = team.serial
    _prepare(team.moves, team.onext, team.bnext, team.robot, team.hist, team.fixed, stamp, serial)
    if UNCONTENDED_FIRST:
        _uncontended_pass(team.moves, team.occ, team.onext, team.bnext, team.cand, team.robot,
                          team.claims, team.settled, team.counts, stamp)
    chunk = max(n, 1) if serial else SERIAL_PASSES
    for lo in range(0, n, chunk):
        _order(team.robot, team.hist, lo, min(n, lo + chunk))
    lo = 0
    while lo < n:
        _pibt(team.moves, team.occ, team.onext, team.bnext, team.cand, team.robot, stamp, lo,
              2**31 - 1 if serial else SERIAL_PASSES, team.progress)
        lo = n if serial else int(team.progress.to_numpy()[0])
    if not serial:                    # a device may end a launch's loops early: look
        team.checked.fill(0)
        _check(team.robot, team.occ, team.claims, team.moves, team.checked)
        bad = int(team.checked.to_numpy()[0])
        if bad:
            raise LbbcError(f"team: the {backend.current()[0]} backend ended a step's serial "
                            f"resolution early ({bad} of {n:,} robots' moves missing or "
                            "colliding); expected the cpu backend, or fewer robots")


#: The direction of each step ``(dr, dc)``, three bits at ``3 ((dr + 1) 3 + dc + 1)``
#: (the inverse of :func:`.behaviours.d_row`, ``d_col``; a test checks it).
DIRECTIONS = sum(d << 3 * k for k, d in enumerate((7, 0, 1, 6, 0, 2, 5, 4, 3)))


@ti.func
def _direction(a, b, w):
    """The direction of the step from cell ``a`` to its neighbour ``b`` (no loop: a device's
    serial launch counts every loop pass)."""
    k = (b // w - a // w + 1) * 3 + b % w - a % w + 1
    return (DIRECTIONS >> (3 * k)) & 7
