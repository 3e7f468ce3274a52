"""The exact any-angle reference of ``bench/anyangle.py`` held against independent truths:
its sight against the polygon test in exact fractions, its A* against the whole visibility
graph (every pair of nodes tested) and Dijkstra, and lengths known in closed form."""

import math
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import polygon

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import anyangle as aa  # noqa: E402


def _cell_units(p):
    """A doubled point as exact ``(row, col)`` cell coordinates (polygon's)."""
    return tuple(Fraction(v, 2) - Fraction(1, 2) for v in p)


def test_sight_is_the_union_of_squares_rule():
    """On 200 random maps, every segment between free cell centres and open vertices is
    seen exactly when the polygon test in fractions finds it unblocked (seams, pinches and
    closed vertices block; a lone corner or a face with free space beside may be grazed)."""
    rng = np.random.default_rng(1)
    checked = blocked = 0
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(3, 9, 2))
        walls = rng.random((h, w)) < rng.uniform(0.1, 0.5)
        pad = aa.padded(walls)
        pts = [(2 * r + 1, 2 * c + 1) for r in range(h) for c in range(w) if not walls[r, c]]
        pts += [(2 * i, 2 * j) for i in range(h + 1) for j in range(w + 1)
                if not aa._closed(pad, i, j) and not pad[i:i + 2, j:j + 2].all()]
        if len(pts) < 2:
            continue
        for _ in range(30):
            a, b = (pts[k] for k in rng.integers(len(pts), size=2))
            truth = not polygon.blocked(walls, _cell_units(a), _cell_units(b))
            assert aa.sees(pad, *a, *b) == truth, (walls.astype(int).tolist(), a, b)
            checked += 1
            blocked += not truth
    assert checked > 5000 and 0.2 < blocked / checked < 0.8


@pytest.mark.parametrize("walls, start, goal, length", [
    # a pinch (two diagonal squares) closes the way between them: around, not through
    (["..#", ".#.", "..."], (0, 1), (1, 2), None),
    # a seam is wall: two squares side by side are one block
    (["....", ".##.", "...."], (1, 0), (1, 3), 2 + math.sqrt(2)),
    # a square in the way: around one of its corners
    (["...", ".#.", "..."], (0, 0), (2, 2), 2 * math.hypot(1.5, 0.5)),
])
def test_known_lengths(walls, start, goal, length):
    grid = np.array([[ch == "#" for ch in row] for row in walls])
    got = aa.shortest(grid, start, goal)
    assert got == pytest.approx(aa.brute_force(grid, start, goal), abs=1e-12)
    if length is not None:
        assert got == pytest.approx(length, abs=1e-12)


def test_a_lone_corner_is_grazed_and_a_diagonal_pair_is_not():
    one = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], dtype=bool)
    assert aa.shortest(one, (0, 0), (2, 2)) > math.hypot(2, 2)      # the square is in the way
    assert aa.shortest(one, (0, 1), (1, 0)) == pytest.approx(math.sqrt(2))   # grazes a corner
    pinch = np.array([[0, 1], [1, 0]], dtype=bool)
    assert aa.shortest(pinch, (0, 0), (1, 1)) == math.inf          # the pinch is closed


def test_the_search_equals_the_whole_visibility_graph():
    """On 200 random maps (4-11 cells a side, 10-40 % wall), A* over the reduced (bitangent)
    visibility graph with taut turns only, the graph made once a map and searched for three
    queries, gives the length Dijkstra gives on the visibility graph of every pair;
    unreachable goals are ``inf`` in both."""
    rng = np.random.default_rng(7)
    unreachable = 0
    for _ in range(200):
        h, w = (int(v) for v in rng.integers(4, 12, 2))
        walls = rng.random((h, w)) < rng.uniform(0.1, 0.4)
        free = np.argwhere(~walls)
        if len(free) < 2:
            continue
        graph = aa.visibility_graph(walls)
        for _ in range(3):
            s, g = (tuple(int(v) for v in free[k]) for k in rng.integers(len(free), size=2))
            got, want = aa.shortest(walls, s, g, graph), aa.brute_force(walls, s, g)
            assert got == pytest.approx(want, abs=1e-9) or got == want == math.inf, \
                (walls.astype(int).tolist(), s, g, got, want)
            unreachable += want == math.inf
    assert unreachable > 0


def test_the_path_is_as_long_as_its_length_and_in_sight_leg_by_leg():
    rng = np.random.default_rng(3)
    for _ in range(50):
        walls = rng.random((9, 9)) < 0.3
        free = np.argwhere(~walls)
        s, g = (tuple(int(v) for v in free[k]) for k in rng.integers(len(free), size=2))
        length, path = aa.shortest_path(walls, s, g)
        if path is None:
            assert length == math.inf
            continue
        assert tuple(path[0]) == s and tuple(path[-1]) == g
        legs = np.diff(path, axis=0)
        assert np.hypot(legs[:, 0], legs[:, 1]).sum() == pytest.approx(length, abs=1e-9)
        for a, b in zip(path[:-1], path[1:]):
            assert not polygon.blocked(walls, tuple(Fraction(float(v)) for v in a),
                                       tuple(Fraction(float(v)) for v in b))

