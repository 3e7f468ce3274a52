"""LaCAM's completeness (plan_together(complete=True)) against an independent search: a
breadth-first search over every joint configuration of a small team, in plain Python."""

import itertools
from collections import deque

import numpy as np
import pytest
from conftest import MAPS
from test_team import ascii_scene, check_team

import lbbc_taichi as lt
from lbbc_taichi import WALL, LbbcError
from lbbc_taichi.agents import illegal_moves


def _moves(scene, cell, moves=8):
    """Staying and every 8-neighbour step that enters no wall and cuts no corner (``moves``
    4: the four orthogonal ones only)."""
    h, w = scene.shape
    free = scene.kind != WALL
    r, c = cell
    out = [cell]
    for dr, dc in itertools.product((-1, 0, 1), repeat=2):
        if (dr, dc) == (0, 0) or (moves == 4 and dr and dc):
            continue
        rr, cc = r + dr, c + dc
        if not (0 <= rr < h and 0 <= cc < w and free[rr, cc]):
            continue
        if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
            continue
        out.append((rr, cc))
    return out


def _legal(a, b):
    """A joint step from ``a`` to ``b``: no shared cell, no swap, no two diagonals across one
    2x2 block."""
    if len(set(b)) != len(b):
        return False
    blocks = set()
    for i, (p, q) in enumerate(zip(a, b)):
        for j in range(i):
            if p != q and b[j] == p and a[j] == q:
                return False
        if abs(p[0] - q[0]) == 1 and abs(p[1] - q[1]) == 1:
            block = (min(p[0], q[0]), min(p[1], q[1]))
            if block in blocks:
                return False
            blocks.add(block)
    return True


def shortest_makespan(scene, starts, goals, moves=8):
    """The fewest joint steps from ``starts`` to ``goals`` (None: no plan exists), on the
    model ``moves``."""
    start, goal = tuple(map(tuple, starts)), tuple(map(tuple, goals))
    seen, frontier = {start: 0}, deque([start])
    while frontier:
        a = frontier.popleft()
        if a == goal:
            return seen[a]
        for b in itertools.product(*(_moves(scene, p, moves) for p in a)):
            if b not in seen and _legal(a, b):
                seen[b] = seen[a] + 1
                frontier.append(b)
    return None


# Small teams that PIBT alone leaves short of home (found by a seeded random search over
# 4x5-cell maps), each solvable by the independent search.
SOLVABLE = [
    (["######",
      "#...##",
      "###..#",
      "#.#.##",
      "######"], [(1, 1), (2, 3)], [(2, 3), (1, 2)]),
    (["######",
      "##..##",
      "###..#",
      "##..##",
      "######"], [(3, 3), (3, 2), (1, 2)], [(2, 4), (2, 3), (3, 3)]),
]
# ... and teams that no plan brings home: they must pass each other on a path.
UNSOLVABLE = [
    (["######",
      "#..#.#",
      "##..##",
      "#.####",
      "######"], [(2, 2), (1, 1), (1, 2)], [(1, 2), (2, 2), (2, 3)]),
    (["####",
      "#..#",
      "####"], [(1, 1), (1, 2)], [(1, 2), (1, 1)]),
]


@pytest.mark.parametrize("rows, starts, goals", SOLVABLE)
def test_lacam_brings_home_a_team_that_pibt_alone_does_not(rows, starts, goals):
    scene = ascii_scene(rows)
    assert shortest_makespan(scene, starts, goals) is not None
    # jitter=0: PIBT's fallbacks by their keys alone, the PIBT these teams were found for
    alone = lt.plan_together(scene, starts, goals, complete=False, jitter=0)
    assert not alone.success
    r = lt.plan_together(scene, starts, goals, jitter=0)       # complete=True: the default
    check_team(scene, r, starts, goals)
    assert r.success


# Teams whose plan is known: the independent search's optimum is the only sensible one (a
# ring that rotates at once; two robots that pass in a corridor with one bay, one stepping
# aside): the planner's makespan must be that optimum, not merely at least it.
KNOWN = [
    (["...",
      ".#.",
      "..."], [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0)],
     [(0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0), (0, 0)]),
    (["##.##",
      ".....",
      "##.##"], [(1, 0), (1, 4)], [(1, 4), (1, 0)]),
]


@pytest.mark.parametrize("rows, starts, goals", KNOWN)
def test_a_team_whose_plan_is_known_gets_the_optimum(rows, starts, goals):
    scene = ascii_scene(rows)
    best = shortest_makespan(scene, starts, goals)
    r = lt.plan_together(scene, starts, goals)
    check_team(scene, r, starts, goals)
    assert r.success and r.makespan == best, (r.makespan, best)


@pytest.mark.parametrize("rows, starts, goals", UNSOLVABLE)
def test_lacam_proves_a_team_unsolvable(rows, starts, goals):
    scene = ascii_scene(rows)
    assert shortest_makespan(scene, starts, goals) is None
    r = lt.plan_together(scene, starts, goals)
    check_team(scene, r, starts, goals)
    assert not r.success and "unsolvable" in r.status
    assert set(r.status) <= {"unsolvable", "reached"}


def test_a_ring_rotates_and_a_full_grid_of_fifteen_gets_home():
    ring = ascii_scene(["...", ".#.", "..."])
    cells = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0)]
    goals = cells[1:] + cells[:1]                           # each one cell on: all at once
    assert shortest_makespan(ring, cells, goals) == 1
    r = lt.plan_together(ring, cells, goals)
    check_team(ring, r, cells, goals)
    assert r.success
    grid = ascii_scene(["....", "....", "....", "...."])
    rng = np.random.default_rng(3)
    every = [(i, j) for i in range(4) for j in range(4)]
    starts = [every[k] for k in rng.permutation(16)[:15]]
    goals = [every[k] for k in rng.permutation(16)[:15]]
    r = lt.plan_together(grid, starts, goals)
    check_team(grid, r, starts, goals)
    assert r.success


def test_the_search_stops_at_its_time_limit_and_bad_limits_are_one_line():
    scene = ascii_scene(UNSOLVABLE[0][0])
    with pytest.raises(LbbcError, match="time_limit") as e:
        lt.plan_together(scene, [(1, 1)], [(1, 2)], time_limit=0)
    assert "\n" not in str(e.value)
    # a corridor too long to exhaust in a millisecond: timeout, never a wrong answer
    corridor = ascii_scene(["." * 40])
    r = lt.plan_together(corridor, [(0, 0), (0, 39)], [(0, 39), (0, 0)], time_limit=1e-3)
    check_team(corridor, r, [(0, 0), (0, 39)], [(0, 39), (0, 0)])
    assert set(r.status) <= {"timeout", "unsolvable"} and not r.success


def test_cli_team_time_limit_and_incomplete(capsys):
    from conftest import MAPS

    from lbbc_taichi.cli import main

    m, s = MAPS["random"]
    assert main(["team", str(m), str(s), "--agents", "3", "--time-limit", "0", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "time_limit" in err
    assert main(["team", str(m), str(s), "--agents", "3", "--incomplete", "--json"]) == 0


# The MAPF field's model: up, down, left, right or wait.  Every small team above, and a
# few that only the 4-connected model makes hard, against the same independent search.
FOUR = SOLVABLE + UNSOLVABLE + KNOWN + [
    (["#.##",
      "....",
      "#.##"], [(1, 0), (1, 3)], [(1, 3), (1, 0)]),
    (["....",
      ".##.",
      "...."], [(0, 0), (0, 3), (2, 0)], [(2, 3), (2, 0), (0, 3)]),
]


@pytest.mark.parametrize("rows, starts, goals", FOUR)
def test_the_four_connected_model_against_the_joint_search(rows, starts, goals):
    """``moves=4``: a plan whenever the breadth-first search over joint configurations
    finds one (never a diagonal, never a vertex or swap conflict), no shorter than its
    optimum, and ``unsolvable`` exactly where it finds none."""
    scene = ascii_scene(rows)
    best = shortest_makespan(scene, starts, goals, moves=4)
    r = lt.plan_together(scene, starts, goals, moves=4)
    assert r.moves == 4 and illegal_moves(scene, r.paths, moves=4) == []
    assert not np.any((np.abs(np.diff(r.paths, axis=0)) == 1).all(axis=2))   # no diagonal
    check_team(scene, r, starts, goals)
    if best is None:
        assert not r.success and "unsolvable" in r.status
    else:
        assert r.success and r.makespan >= best
        assert r.sum_of_costs == r.cost.sum() and set(np.unique(r.cost % 1)) <= {0.0}


def test_the_jitter_breaks_livelocks_and_keeps_a_lone_robots_descent():
    """The fallbacks' random order (``jitter``, on by default) lets PIBT alone bring home, for
    some seeds, the first team above that PIBT with its fallbacks by their keys alone
    (``jitter=0``) never does; each seed's plan is the same on a rerun; a lone robot still
    walks its field's descent (its coldest move is never jittered); a jitter that is no
    finite number >= 0 is one line."""
    rows, starts, goals = SOLVABLE[0]
    scene = ascii_scene(rows)
    plain = [lt.plan_together(scene, starts, goals, complete=False, seed=k, jitter=0).success
             for k in range(10)]
    jittered = [lt.plan_together(scene, starts, goals, complete=False, seed=k)
                for k in range(10)]
    assert not any(plain) and any(r.success for r in jittered)
    for k in (0, 1):
        again = lt.plan_together(scene, starts, goals, complete=False, seed=k)
        assert np.array_equal(again.paths, jittered[k].paths)
    m, s = MAPS["random"]
    big = lt.load_scene(m)
    for q in lt.load_scenarios(s)[:5]:
        goal = big.with_goal(q.goal)
        walk = lt.plan(goal, lt.solve(goal), starts=[q.start], controller="descent", moves=4)
        team = lt.plan_together(big, [q.start], [q.goal], moves=4, jitter=5.0, seed=3)
        assert np.array_equal(team.paths[:, 0], walk.paths[0]), q
    for bad in (-0.1, float("nan"), float("inf"), "0.3", True):
        with pytest.raises(LbbcError, match="jitter: expected a finite number >= 0"):
            lt.plan_together(scene, starts, goals, jitter=bad)
