"""Line of sight: walls are the union of their squares (DESIGN.md §6b).  Crafted cases for
each way through or along a wall, and random obstacle fields, against the independent
polygon test of ``polygon.py``; the host checks, the curves and the shortening all keep to
the same rule."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from polygon import blocked as polygon_blocked

from lbbc_taichi import Scene
from lbbc_taichi.agents import curves as cv
from lbbc_taichi.agents import sight, taut


def _scene(walls):
    kind = np.asarray(walls, dtype=np.uint8)
    return Scene(kind, kind.astype(float), name="walls")


def _grid(h, w, *cells):
    k = np.zeros((h, w), dtype=np.uint8)
    for r, c in cells:
        k[r, c] = 1
    return k


PINCH = _grid(5, 5, (1, 1), (2, 2))
ROW = np.zeros((5, 5), dtype=np.uint8)
ROW[2] = 1
THREE = _grid(5, 5, (1, 1), (1, 2), (2, 1))
LONE = _grid(5, 5, (2, 2))
EDGE = _grid(4, 4, (0, 2))

CASES = [
    # (walls, a, b, blocked, what)
    (PINCH, (2, 1), (1, 2), True, "through a pinch"),
    (PINCH, (2 + 5e-10, 1 + 5e-10), (1 + 5e-10, 2 + 5e-10), True, "a pinch, within rounding"),
    (PINCH, (2, 1), (1.5, 1.5), True, "to a pinch's point"),
    (PINCH, (1, 2), (3, 2), True, "across a wall square"),
    (ROW, (1.5, 2.5), (2.5, 2.5), True, "along a seam"),
    (ROW, (1.5, 2.5 + 5e-10), (2.5, 2.5 + 5e-10), True, "along a seam, within rounding"),
    (ROW, (1.5, 0.0), (1.5, 4.0), False, "grazing a face"),
    (ROW, (1, 0), (1.5, 2), False, "touching a face"),
    (ROW, (1.5, -0.5), (1.5, 1.0), True, "to the map edge's corner"),
    (LONE, (1, 3), (3, 1), True, "across a lone square's other diagonal"),
    (LONE, (1, 1), (3, 3), True, "across a lone square's diagonal"),
    (LONE, (1, 2), (2, 3), False, "grazing a lone corner"),
    (LONE, (1, 1.5), (3, 1.5), False, "along a face, free on the other side"),
    (THREE, (3, 3), (1.5, 1.5), True, "into a corner with three walls around it"),
    (THREE, (2, 2), (1.5, 2.5), False, "grazing the inner corner's face"),
    (EDGE, (0, 0), (0, 1.5), False, "to a wall's face at the edge"),
    (EDGE, (-0.5, 0), (-0.5, 3), True, "along the map's edge past a wall (a seam)"),
    (EDGE, (0, 0), (-0.5, 0), False, "touching the map's edge"),
    (EDGE, (0, 0), (-0.6, 0), True, "leaving the map"),
]


@pytest.mark.parametrize("walls, a, b, expected, what", CASES, ids=[c[-1] for c in CASES])
def test_crafted_cases(walls, a, b, expected, what):
    scene = _scene(walls)
    got = bool(sight.blocked(scene, [a], [b])[0])
    assert got == expected, what
    assert polygon_blocked(walls, *[tuple(Fraction(v) for v in p) for p in (a, b)],
                           tol=0) == expected, what
    assert (cv.wall_contacts(scene, np.array([a, b], dtype=float)) == [0]) == expected
    assert cv.segment_clear(scene, a, b) == (not expected)


def test_shortening_does_not_slip_through_a_pinch():
    scene = _scene(PINCH)
    around = np.array([[2.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0], [1.0, 2.0]])
    out = taut.shorten_all(scene, [around])[0]
    assert cv.wall_contacts(scene, out) == []
    assert cv.length(out) > 3.4                      # around a wall square, not the chord
    assert np.array_equal(out[0], around[0]) and np.array_equal(out[-1], around[-1])


def test_shortening_does_not_run_along_a_seam():
    # a wall row with one gap at column 4; the shortcut along the seam at column 2.5 is shut
    k = ROW.copy()
    k[2, 4] = 0
    scene = _scene(k)
    around = np.array([[1.0, 2.0], [1.0, 4.0], [3.0, 4.0], [3.0, 2.0]])
    out = taut.shorten_all(scene, [around])[0]
    assert cv.wall_contacts(scene, out) == []
    for p, q in zip(out[:-1], out[1:]):
        assert not polygon_blocked(k, tuple(p), tuple(q), tol=1e-8)


QUARTER = st.integers(-3, 4 * 6 + 1).map(lambda v: Fraction(v, 4))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.floats(0.1, 0.6),
       st.lists(st.tuples(QUARTER, QUARTER, QUARTER, QUARTER), min_size=1, max_size=40))
def test_random_fields_against_the_polygon_test(seed, density, segments):
    """Segments on a quarter-cell lattice (so that grazes, seams, pinches and corners come up
    often), every one against the exact polygon test."""
    rng = np.random.default_rng(seed)
    walls = (rng.random((6, 6)) < density).astype(np.uint8)
    a = np.array([[float(s[0]), float(s[1])] for s in segments])
    b = np.array([[float(s[2]), float(s[3])] for s in segments])
    got = sight.blocked(_scene(walls), a, b)
    for k, s in enumerate(segments):
        want = polygon_blocked(walls, (s[0], s[1]), (s[2], s[3]), tol=0)
        assert bool(got[k]) == want, (walls.tolist(), s)
