"""Continuous paths down the field: never inside a wall square (an exact, independent
check), from the start's centre to the goal's, straight in a straight corridor, on every
shared map and on random obstacle fields; exact clearance against brute force."""

import json

import numpy as np
import pytest
from conftest import LARGE_MAPS, MAPS, SCENES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from polygon import blocked as polygon_blocked

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, Scene, load_scene, solve
from lbbc_taichi.agents import curves as cv
from lbbc_taichi.agents import taut
from lbbc_taichi.cli import main


def _check_curves(scene, r, curves=None):
    """Every curve from its start's centre, every segment of it clear of the walls by the
    kernel's rule and by the independent polygon test, a reached one on a goal's centre."""
    goal = np.argwhere(scene.kind == lt.GOAL)
    walls = scene.kind == lt.WALL
    for k, (c, s) in enumerate(zip(r.curves if curves is None else curves, r.curve_status)):
        assert np.array_equal(c[0], r.starts[k].astype(float)), k
        assert cv.wall_contacts(scene, c) == [], k
        if s == "reached":
            assert any(np.array_equal(c[-1], g.astype(float)) for g in goal), k
        for i in range(len(c) - 1):
            assert not polygon_blocked(walls, tuple(c[i]), tuple(c[i + 1]), tol=1e-8), (k, i)


@pytest.mark.parametrize("name", ["random", "maze", "warehouse", "rmtst01", "maze512", "random512"])
def test_curves_stay_off_the_walls_on_every_shared_map(name):
    path = (MAPS | LARGE_MAPS)[name][0]
    scene = load_scene(path)
    free = np.argwhere(scene.kind == 0)
    scene = scene.with_goal(tuple(free[len(free) // 3]))
    n = 16 if name.endswith("512") else 100
    starts = lt.random_free_cells(scene, n, seed=4)
    r = lt.plan(scene, solve(scene), starts=starts, smooth=True)
    _check_curves(scene, r)
    assert r.curve_status.count("reached") == n                   # the log field: from anywhere
    _check_curves(scene, r, taut.shorten_all(scene, r.curves))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 0.35))
def test_curves_on_random_obstacle_fields(seed, density):
    rng = np.random.default_rng(seed)
    kind = (rng.random((20, 24)) < density).astype(np.uint8)
    free = np.argwhere(kind == 0)
    if len(free) < 3:
        return
    scene = Scene(kind, kind.astype(float), name="random")
    scene = scene.with_goal(tuple(free[rng.integers(len(free))]))
    try:
        starts = lt.random_free_cells(scene, 10, seed=seed)
    except LbbcError:
        return                                            # the goal is walled in
    r = lt.plan(scene, solve(scene), starts=starts, smooth=True)
    _check_curves(scene, r)
    _check_curves(scene, r, taut.shorten_all(scene, r.curves))
    assert set(r.curve_status) <= {"reached", "stuck"}


def test_a_straight_corridor_gives_a_straight_line():
    kind = np.ones((5, 40), dtype=np.uint8)
    kind[1:4, 1:39] = 0
    scene = Scene(kind, kind.astype(float), name="corridor").with_goal((2, 37))
    r = lt.plan(scene, solve(scene), starts=[(2, 2)], smooth=True)
    c = r.curves[0]
    assert r.curve_status == ["reached"] and np.allclose(c[:, 0], 2.0, atol=1e-12)
    assert cv.length(c) == pytest.approx(35.0, abs=1e-9)


def test_clearance_is_exact_against_brute_force():
    scene = load_scene(SCENES / "rooms.toml", size=40)
    r = lt.plan(scene, solve(scene), starts=lt.random_free_cells(scene, 5, seed=2), smooth=True)
    walls = cv.wall_squares(scene)
    for c in r.curves:
        got = cv.clearance(scene, c)
        # brute force: dense samples of every segment against every wall square
        t = np.linspace(0, 1, 65)[:, None, None]
        p = (c[:-1][None] + t * (c[1:] - c[:-1])[None]).reshape(-1, 2)
        d = np.maximum(np.abs(p[:, None, :] - walls[None]) - 0.5, 0.0)
        brute = np.sqrt((d ** 2).sum(axis=2)).min()
        assert got <= brute + 1e-12 and got >= brute - 0.02          # sampling's own gap


def test_metrics_of_a_right_angle():
    c = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    total, kappa = cv.turning(c)
    assert total == pytest.approx(np.pi / 2) and kappa == pytest.approx(np.pi / 2)
    assert cv.length(c) == pytest.approx(2.0)


def test_smooth_rows_and_cli(capsys):
    fig = str(SCENES / "fig3b.toml")
    assert main(["plan", fig, "--size", "48", "--smooth", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    a = data["agents"][0]
    assert {"smooth_status", "smooth_length", "smooth_clearance", "smooth_turning",
            "smooth_curvature", "fallbacks", "curve"} <= set(a)
    assert a["curve"][0] == [float(v) for v in a["start"]]
    assert main(["plan", fig, "--size", "48", "--smooth"]) == 0
    assert "smooth" in capsys.readouterr().out
    with pytest.raises(LbbcError, match="smooth: expected True or False"):
        s = load_scene(fig, size=32)
        lt.plan(s, solve(s), smooth="yes")


def test_curves_on_a_ros_map_are_poses_in_metres(capsys):
    from conftest import ROS_YAML

    assert main(["plan", str(ROS_YAML), "--goal-xy", "1.5", "-0.5", "--start-xy", "0.2", "0.3",
                 "--smooth", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)["agents"][0]
    xy = np.array(a["curve_xy"])
    assert xy.shape == (len(a["curve"]), 3)
    assert np.allclose(xy[0, :2], a["start_xy"]) and np.allclose(xy[-1, :2], [1.525, -0.475])
    step = np.diff(np.array(a["curve"]), axis=0)            # rows grow down, y grows up
    moving = np.hypot(*step.T) > 1e-9
    assert np.allclose(np.arctan2(-step[moving, 0], step[moving, 1]), xy[:-1][moving, 2],
                       atol=1e-5)


@pytest.mark.parametrize("name", ["maze", "warehouse", "random512"])
def test_shortening_never_lengthens_and_never_cuts_a_wall(name):
    path = (MAPS | LARGE_MAPS)[name][0]
    scene = load_scene(path)
    free = np.argwhere(scene.kind == 0)
    scene = scene.with_goal(tuple(free[len(free) // 2]))
    field = solve(scene)
    starts = lt.random_free_cells(scene, 12, seed=7)
    loose = lt.plan(scene, field, starts=starts, smooth=True)
    taut = lt.plan(scene, field, starts=starts, smooth=True, shorten=True)
    _check_curves(scene, taut)
    for a, b in zip(loose.curves, taut.curves):
        assert cv.length(b) <= cv.length(a) + 1e-9
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[-1], b[-1])


def test_in_an_open_room_taut_curves_are_straight_lines():
    scene = lt.SceneBuilder(40).outer_wall().goal((30, 33)).build()
    starts = lt.random_free_cells(scene, 20, seed=1)
    r = lt.plan(scene, solve(scene), starts=starts, smooth=True, shorten=True)
    for s, c in zip(r.starts, r.curves):
        straight = np.hypot(*(np.array([30.0, 33.0]) - s))
        assert cv.length(c) <= 1.01 * straight + 1e-9


def test_valid_smooth_counts_every_cells_curve(capsys):
    """The share of cells whose streamline reaches the goal, against curves planned one by
    one from every cell."""
    scene = lt.load_scene(SCENES / "fig3b.toml", size=32)
    field = solve(scene, "sor", representation="temperature")
    free = np.argwhere(scene.kind == 0)
    one_by_one = lt.plan(scene, field, starts=free, smooth=True).curve_status
    expected = 100.0 * one_by_one.count("reached") / len(free)
    assert lt.percent_valid(scene, field, smooth=True) == pytest.approx(expected)
    assert main(["valid", str(SCENES / "fig3b.toml"), "--size", "32", "--method", "sor",
                 "--representation", "temperature", "--smooth", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mean_smooth_percent_valid"] == pytest.approx(expected)


def test_shorten_needs_smooth():
    s = load_scene(SCENES / "fig3b.toml", size=32)
    with pytest.raises(LbbcError, match="expected smooth=True"):
        lt.plan(s, solve(s), shorten=True)


@pytest.mark.parametrize("radius", [0.7, 1.5, 2.5])
def test_a_body_keeps_its_radius_from_every_wall(radius):
    base = load_scene(SCENES / "rooms.toml", size=96)
    body = base.with_radius(radius)
    starts = lt.random_free_cells(body, 25, seed=int(10 * radius))
    for shorten in (False, True):
        r = lt.plan(body, solve(body), starts=starts, smooth=True, shorten=shorten)
        for c, s in zip(r.curves, r.curve_status):
            assert cv.clearance(base, c) >= radius - 1e-9, (radius, shorten)
            assert s in ("reached", "stuck")
        assert r.curve_status.count("reached") >= 24


def test_a_body_that_cannot_stand_there_is_refused(capsys):
    base = load_scene(SCENES / "rooms.toml", size=64)
    wall = tuple(np.argwhere(base.kind == lt.WALL)[200])
    near = next((r, c) for r, c in np.argwhere(base.kind == 0)
                if abs(r - wall[0]) + abs(c - wall[1]) == 1)
    with pytest.raises(LbbcError, match="closer than 1.2 cells to a wall"):
        base.with_starts([near]).with_radius(1.2)
    body = base.with_radius(1.2)
    with pytest.raises(LbbcError, match="closer than 1.2 cells"):
        lt.plan(body, solve(body), starts=[near])
    for bad in (-1, float("nan"), 1e9, "2"):
        with pytest.raises(LbbcError, match="radius"):
            base.with_radius(bad)
    fig = str(SCENES / "fig3b.toml")
    for argv in (["--radius-cells", "-1"], ["--radius-cells", "1e9"], ["--radius", "0.5"],
                 ["--radius-cells", "nan"]):
        assert main(["plan", fig, "--size", "48", *argv]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "radius" in err, err


def test_a_body_splits_a_doorway_into_unreachable_regions():
    kind = np.zeros((9, 21), dtype=np.uint8)
    kind[:, 10] = 1
    kind[4, 10] = 0                                   # a one-cell door
    scene = Scene(kind, kind.astype(float), name="door").with_goal((4, 18))
    body = scene.with_radius(0.8)
    r = lt.plan(body, solve(body), starts=[(4, 2), (2, 15)], smooth=True)
    assert r.status[0] == "unreachable" and r.curve_status[0] == "unreachable"
    assert r.curve_status[1] == "reached"


def test_scenarios_rows_and_summary_with_curves(capsys):
    m, s = MAPS["warehouse"]
    rows, summary = lt.run_scenarios(load_scene(m), s, limit=12, smooth=True, shorten=True)
    assert summary["smooth_reached"] == 12 and summary["smooth_median_ratio"] <= 1.0
    for r in rows:
        assert r["smooth_ratio"] == pytest.approx(r["smooth_length"] / r["optimal"])
        straight = np.hypot(*np.subtract(r["goal"], r["start"]))
        assert r["smooth_length"] >= straight - 1e-9           # no path beats the straight line
    assert main(["scenarios", str(m), str(s), "--limit", "3", "--smooth", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert "smooth_median_ratio" in data["summary"] and "smooth_ratio" in data["queries"][0]
    assert main(["scenarios", str(m), str(s), "--limit", "3", "--shorten"]) == 2
    assert "expected --smooth" in capsys.readouterr().err


def test_the_log_fields_scaled_values_are_its_values():
    """``w = m 2^e`` with ``m`` in [1, 2) (:func:`.scaled.from_log`, which the curves'
    kernel reads), for values far below float64's range too; walls (``-inf``) are 0, and
    ``to_log`` gives the logs back."""
    from lbbc_taichi.solvers.scaled import ZERO_EXPONENT, from_log, to_log

    v = np.array([0.0, -1.0, -0.5, 3.7, -700.0, -5000.0, -123456.789, -np.inf])
    m, e = from_log(v)
    ok = np.isfinite(v)
    assert np.all((m[ok] >= 1.0) & (m[ok] < 2.0)) and m[~ok] == 0 and e[~ok] == ZERO_EXPONENT
    assert np.allclose(np.log(m[ok]) + e[ok] * np.log(2.0), v[ok], rtol=1e-13, atol=1e-12)
    assert np.allclose(m[:5] * 2.0 ** e[:5].astype(float), np.exp(v[:5]), rtol=1e-13)
    assert np.allclose(to_log(m, e)[ok], v[ok], rtol=1e-13, atol=1e-12)
    assert to_log(m, e)[~ok] == -np.inf
