"""The exact shortest path of a round body (``bench/anyangle_body.py``) held against
independent truths -- lengths in closed form, the point robot's exact optimum as the radius
goes to 0, and a visibility graph over polygons drawn round the corners with clearance
sampled in numpy -- and the planner's shortened curves for a body held against it."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import MAPS

import lbbc_taichi as lt
from lbbc_taichi import Scene
from lbbc_taichi.agents import curves as cv
from lbbc_taichi.agents.corners import ARC_POINTS

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import anyangle as aa  # noqa: E402
import anyangle_body as ab  # noqa: E402


def _polyline_length(points):
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


@pytest.mark.parametrize("r, size", [(0.2, 7), (0.5, 7), (1.0, 9)])
def test_round_one_square_the_length_is_the_closed_form(r, size):
    """One wall square in the middle of an open map, start and goal on its row either side:
    the path is a tangent to the near corner's circle, a quarter-circle arc of the turn's
    angle, the face moved out by ``r``, the same on the far side."""
    walls = np.zeros((size, size), dtype=bool)
    mid = size // 2
    walls[mid, mid] = True
    start, goal = (mid, mid - 3), (mid, mid + 3)
    d = math.hypot(2.5, 0.5)                       # the start to the near corner
    turn = math.atan2(0.5, 2.5) + math.asin(r / d)
    want = 2 * (math.sqrt(d * d - r * r) + r * turn) + 1.0
    length, points = ab.shortest_path(walls, start, goal, r, arc_step=1e-3)
    assert length == pytest.approx(want, abs=1e-12)
    assert _polyline_length(points) == pytest.approx(want, abs=1e-5)
    assert ab.clearance(walls, points, step=1e-3) >= r - 1e-6


def test_as_the_radius_goes_to_zero_it_is_the_point_robots_optimum():
    """On 40 random maps, a body of radius 1e-7 goes where the point robot goes
    (``bench/anyangle.py``: seams and pinches are wall, lone corners may be grazed), as long
    to within 1e-5."""
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(40):
        walls = rng.random((9, 9)) < 0.3
        free = np.argwhere(~walls)
        if len(free) < 2:
            continue
        s, g = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
        body, _ = ab.shortest_path(walls, s, g, 1e-7)
        point = aa.shortest(walls, s, g)
        assert math.isinf(body) == math.isinf(point), (walls, s, g)
        if math.isfinite(point):
            assert body == pytest.approx(point, abs=1e-5), (walls, s, g)
            compared += 1
    assert compared > 20


def test_against_polygons_round_the_corners():
    """On random 8 x 8 maps and radii 0.3 and 0.45: the length is never above the shortest
    path through polygons drawn round each corner's circle (every segment's clearance
    sampled in numpy, so truly clear), and within 3 % of it; the path returned keeps the
    radius (sampled every 1e-3 cells) and is as long as the length; where one finds no path
    neither does the other."""
    rng = np.random.default_rng(4)
    compared = 0
    for _ in range(4):
        walls = rng.random((8, 8)) < 0.2
        free = np.argwhere(~walls)
        s, g = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
        for r in (0.3, 0.45):
            length, points = ab.shortest_path(walls, s, g, r, arc_step=1e-3)
            other = ab.approximate(walls, s, g, r)
            assert math.isinf(length) == math.isinf(other), (walls, s, g, r)
            if math.isinf(length):
                continue
            assert length <= other + 1e-9 and other <= 1.03 * length, (walls, s, g, r)
            assert _polyline_length(points) == pytest.approx(length, abs=1e-4)
            assert ab.clearance(walls, points, step=1e-3) >= r - 1e-6, (walls, s, g, r)
            compared += 1
    assert compared >= 4


@pytest.mark.parametrize("r, within", [(0.5, 1.01), (1.0, 1.01)])
def test_a_bodys_shortened_curves_on_the_maze_are_the_optimum_to_a_per_cent(r, within):
    """maze-128 for a body, 20 queries spread over its .scen: each shortened curve keeps the
    radius (the planner's own exact check passed it), is never shorter than the body's exact
    optimum and is within 1 % of it (200 queries: 1.0007 at most for r = 0.5, 1.0057 for
    r = 1; ``bench/anyangle_body.py``)."""
    base = lt.load_scene(MAPS["maze"][0])
    walls = base.kind == lt.WALL
    scene = base.with_radius(r)
    fits = [q for q in lt.load_scenarios(MAPS["maze"][1]) if q.optimal_length > 0
            and scene.kind[q.start] != lt.WALL and scene.kind[q.goal] != lt.WALL]
    graph = ab.tangent_graph(walls, r)
    for q in aa.spread(fits, 20):
        goal = scene.with_goal(q.goal)
        best = lt.plan(goal, lt.solve(goal), starts=[q.start], smooth=True, shorten=True)
        assert best.curve_status[0] == "reached", q
        exact, _ = ab.shortest_path(walls, q.start, q.goal, r, graph=graph)
        assert exact - 1e-9 <= cv.length(best.curves[0]) <= within * exact, q


def test_a_body_in_a_corridor_its_own_width_wraps_the_corner():
    """A corridor one cell wide turning a corner, a body of radius 0.5: the only way is the
    corridor's centre line with a quarter circle of radius 0.5 round the inner corner
    (length 1.5 + 1.5 + pi / 4 from centre to centre two cells either side); the shortened
    curve goes round the polygon drawn about that quarter circle (:data:`.corners.ARC_POINTS`),
    1.3 % longer on the arc."""
    rows = ["#####", "#...#", "#.###", "#.###", "#####"]
    kind = np.array([[c == "#" for c in row] for row in rows], dtype=np.uint8)
    walls = kind == 1
    scene = Scene(kind, kind.astype(float), name="bend").with_radius(0.5).with_goal((1, 3))
    exact, _ = ab.shortest_path(walls, (3, 1), (1, 3), 0.5)
    assert exact == pytest.approx(1.5 + 1.5 + math.pi / 4, abs=1e-12)
    best = lt.plan(scene, lt.solve(scene), starts=[(3, 1)], smooth=True, shorten=True)
    got = cv.length(best.curves[0])
    d = math.pi / 2 / (ARC_POINTS - 2)            # the polygon's sides touch the arc every d
    assert exact - 1e-9 <= got <= exact + math.pi / 4 * (math.tan(d / 2) / (d / 2) - 1) + 1e-9
    assert cv.clearance(scene, best.curves[0]) >= 0.5 - 1e-9


def test_in_aisles_the_bodys_width_the_curve_takes_the_turns_that_shorten_it():
    """The warehouse's shelf array (rows 4-16, columns 62-84 of the shared map, the rest of
    it away so the exact search stays quick in plain Python), a body of radius 0.5 from
    (8, 80) to (13, 66): through 1-wide aisles every staircase of the same rows and columns
    is as long between cell centres, but each turn a body takes round a corner saves
    ``(2 - pi / 2) r``; the optimum turns four times (through the gap at column 69) where
    going down column 80 turns once (2.4 % longer).  The centre graph goes round corners as
    the body does, so the curve takes the optimum's turns: within 0.5 % of it."""
    kind = lt.load_scene(MAPS["warehouse"][0]).kind[4:17, 62:85].copy()
    walls = kind == lt.WALL
    start, goal = (8 - 4, 80 - 62), (13 - 4, 66 - 62)
    scene = Scene(walls.astype(np.uint8), walls.astype(float), name="aisles")
    scene = scene.with_radius(0.5).with_goal(goal)
    exact, _ = ab.shortest_path(walls, start, goal, 0.5)
    best = lt.plan(scene, lt.solve(scene), starts=[start], smooth=True, shorten=True)
    assert exact - 1e-9 <= cv.length(best.curves[0]) <= 1.005 * exact
