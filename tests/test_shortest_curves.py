"""``shorten=True`` returns the shortest curve ``plan`` can certify: never longer than the
taut streamline, never through a wall, never shorter than the exact any-angle optimum
(``bench/anyangle.py``), and the optimum where the flow passes an obstacle on the far side."""

import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import polygon
from conftest import MAPS

import lbbc_taichi as lt
from lbbc_taichi import Scene
from lbbc_taichi.agents import curves as cv
from lbbc_taichi.agents.classes import REACH, corner_graph
from lbbc_taichi.agents.taut import shorten_all

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import anyangle as aa  # noqa: E402

RMTST = MAPS["rmtst01"]


def test_where_the_flow_goes_round_the_far_side_the_curve_is_the_optimum():
    """rmtst01, start (4, 1), goal (2, 41): the streamline passes an obstacle on the side the
    shortest path does not, so pulled taut it is 1.45 x the optimum; the grid path's class,
    pulled taut too, is the optimum (to the pull's tolerance)."""
    scene = lt.load_scene(RMTST[0])
    goal = scene.with_goal((2, 41))
    field = lt.solve(goal)
    flow = lt.plan(goal, field, starts=[(4, 1)], smooth=True)
    exact = aa.shortest(scene.kind == lt.WALL, (4, 1), (2, 41))
    assert cv.length(shorten_all(goal, flow.curves)[0]) > 1.4 * exact
    best = lt.plan(goal, field, starts=[(4, 1)], smooth=True, shorten=True).curves[0]
    assert exact - 1e-9 <= cv.length(best) <= exact * (1 + 1e-6)


def test_shortened_curves_are_clear_no_longer_than_the_taut_flow_and_no_shorter_than_exact():
    """The first 40 queries of rmtst01: each shortened curve is at most its taut streamline
    (:func:`.taut.shorten_all`), at least the exact optimum and within 0.5 % of it (the
    target of the curves' yardstick, ``bench/anyangle.py``), and every segment of it clear by
    the polygon test (grazing within 1e-8 cells, as the curves' other tests allow)."""
    scene = lt.load_scene(RMTST[0])
    walls = scene.kind == lt.WALL
    graph = aa.visibility_graph(walls)
    queries = lt.load_scenarios(RMTST[1])[:40]
    shorter = 0
    for q in queries:
        goal = scene.with_goal(q.goal)
        field = lt.solve(goal)
        flow = lt.plan(goal, field, starts=[q.start], smooth=True)
        best = lt.plan(goal, field, starts=[q.start], smooth=True, shorten=True)
        if best.curve_status[0] != "reached":
            continue
        curve, taut = best.curves[0], shorten_all(goal, flow.curves)[0]
        assert cv.length(curve) <= cv.length(taut) + 1e-9, q
        exact = aa.shortest(walls, q.start, q.goal, graph)
        assert exact - 1e-9 <= cv.length(curve) <= exact * 1.005, q
        shorter += cv.length(curve) < cv.length(taut) - 1e-6
        for a, b in zip(curve[:-1], curve[1:]):
            assert not polygon.blocked(walls, tuple(a), tuple(b), tol=1e-8), (q, a, b)
    assert shorter > 0


def test_a_curve_round_a_walls_tip_turns_at_both_its_corners():
    """A wall one cell thick with its tip in the open: the shortest way round it turns at
    the tip square's two lower corners.  Pulled taut alone the curve holds off both (2.7 %
    long); the corner pass turns at them, and the curve is the optimum."""
    rows = ["...#...", "...#...", "...#...", "...#...", ".......", "......."]
    kind = np.array([[c == "#" for c in r] for r in rows], dtype=np.uint8)
    scene = Scene(kind, kind.astype(float), name="tip").with_goal((0, 5))
    field = lt.solve(scene)
    exact = aa.shortest(kind == 1, (0, 1), (0, 5))
    flow = lt.plan(scene, field, starts=[(0, 1)], smooth=True)
    assert cv.length(shorten_all(scene, flow.curves)[0]) > 1.01 * exact
    best = lt.plan(scene, field, starts=[(0, 1)], smooth=True, shorten=True).curves[0]
    assert abs(cv.length(best) - exact) < 1e-9
    assert np.allclose(best, [(0, 1), (3.5, 2.5), (3.5, 3.5), (0, 5)])


def test_the_corner_graphs_steps_are_exactly_the_clear_ones():
    """On a random 12 x 14 map, every step the corner graph joins two vertices by is clear
    by the exact polygon test (in rationals), and every clear step of its reach between two
    open vertices is in the graph; each free cell's centre is joined to its open corners."""
    rng = np.random.default_rng(7)
    kind = (rng.random((12, 14)) < 0.3).astype(np.uint8)
    scene = Scene(kind, kind.astype(float), name="random")
    graph, index, points = corner_graph(scene)
    walls = kind == 1
    h, w = kind.shape
    vertices = (h + 1) * (w + 1)
    edges = {(min(a, b), max(a, b)) for a, b in zip(*graph.nonzero())}
    half = Fraction(1, 2)

    def point(v):
        return (Fraction(v // (w + 1)) - half, Fraction(v % (w + 1)) - half)

    def open_(v):                              # not closed, not a pinch: a one-point segment
        return not polygon.blocked(walls, point(v), point(v), tol=0)

    for a in range(vertices):
        for b in range(a + 1, vertices):
            (ya, xa), (yb, xb) = point(a), point(b)
            dy, dx = int(yb - ya), int(xb - xa)
            if max(abs(dy), abs(dx)) > REACH or np.gcd(dy, dx) != 1:
                continue
            clear = open_(a) and open_(b) and not polygon.blocked(walls, (ya, xa), (yb, xb),
                                                                  tol=0)
            assert ((a, b) in edges) == clear, (point(a), point(b))
    for r, c in np.argwhere(kind == 0):
        joined = {v for e in edges for v in e if index[r, c] in e} - {index[r, c]}
        corners = {(r + i) * (w + 1) + c + j for i in (0, 1) for j in (0, 1)}
        assert joined == {v for v in corners if open_(v)}
        assert np.allclose(points[index[r, c]], (r, c))
