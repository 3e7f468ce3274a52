"""``shorten=True`` returns the shortest curve ``plan`` can certify: never longer than the
taut streamline, never through a wall, never shorter than the exact any-angle optimum
(``bench/anyangle.py``), and the optimum where the flow passes an obstacle on the far side."""

import sys
from pathlib import Path

import polygon
from conftest import MAPS

import lbbc_taichi as lt
from lbbc_taichi.agents import curves as cv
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
    (:func:`.taut.shorten_all`), at least the exact optimum, and every segment of it clear by
    the polygon test (grazing within 1e-8 cells, as the curves' other tests allow)."""
    scene = lt.load_scene(RMTST[0])
    walls = scene.kind == lt.WALL
    nodes = aa.corners(walls)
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
        assert cv.length(curve) >= aa.shortest(walls, q.start, q.goal, nodes) - 1e-9, q
        shorter += cv.length(curve) < cv.length(taut) - 1e-6
        for a, b in zip(curve[:-1], curve[1:]):
            assert not polygon.blocked(walls, tuple(a), tuple(b), tol=1e-8), (q, a, b)
    assert shorter > 0
