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


def _half_cell_grid(scene, value, outside, logscale):
    """The half-cell grid of ``value`` written out node by node: which cells each node lies
    between, the lowest wall among them if any is a wall (the outside a wall at ``outside``),
    else their mean (of ``w`` = exp(value) for a log field, as a log)."""
    h, w = scene.shape

    def cell(r, c):
        if 0 <= r < h and 0 <= c < w:
            return float(value[r, c]), scene.kind[r, c] == lt.WALL
        return float(outside), True

    nodes = np.empty((2 * h + 3, 2 * w + 3))
    for i in range(2 * h + 3):
        for j in range(2 * w + 3):
            rows = {i // 2 - 1, i // 2 - 1 + i % 2}
            cols = {j // 2 - 1, j // 2 - 1 + j % 2}
            cells = [cell(r, c) for r in rows for c in cols]
            walls = [v for v, wall in cells if wall]
            if walls:
                nodes[i, j] = min(walls)
            elif logscale:
                nodes[i, j] = np.log(np.mean([np.exp(v) for v, _ in cells]))
            else:
                nodes[i, j] = np.mean([v for v, _ in cells])
    return nodes


@pytest.mark.parametrize("representation", ["log", "temperature", "complement"])
def test_the_half_cell_grid_is_the_rule_written_out_node_by_node(representation):
    """:func:`.streamline.node_values` (array operations, scaled arithmetic for the log
    field) against the rule node by node in Python: the values, and each node's direction as the
    unit central difference of its four neighbours."""
    from lbbc_taichi.agents.streamline import node_values
    from lbbc_taichi.representation import field_values
    from lbbc_taichi.solvers.scaled import to_log

    scene = load_scene(SCENES / "rooms.toml", size=20)
    values, rep = field_values(solve(scene, representation=representation).u, representation)
    logscale = rep == "log"
    value = values if rep != "temperature" else -values
    outside = {"log": -np.inf, "complement": 1.0 - scene.outside, "temperature": -scene.outside}[rep]
    if logscale:                                   # a shallow field: exp() is exact enough here
        assert np.nanmin(np.where(np.isfinite(value), value, np.nan)) > -600
    expect = _half_cell_grid(scene, value, outside, logscale)
    nm, ne, grad = node_values(scene, value, outside, logscale)
    got = to_log(nm, ne) if logscale else nm
    finite = np.isfinite(expect)
    assert np.array_equal(finite, np.isfinite(got) if logscale else got > -1e299)
    assert np.allclose(got[finite], expect[finite], rtol=0, atol=1e-12)
    w_ = np.exp(expect) if logscale else expect
    pad = np.pad(w_, 1, mode="edge")
    d = np.stack([pad[2:, 1:-1] - pad[:-2, 1:-1], pad[1:-1, 2:] - pad[1:-1, :-2]], axis=-1)
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    scale = np.maximum.reduce([np.abs(pad[2:, 1:-1]), np.abs(pad[:-2, 1:-1]), np.abs(pad[1:-1, 2:]),
                               np.abs(pad[1:-1, :-2]), np.abs(w_)])[..., None]
    unit = np.where(norm > 1e-9 * np.maximum(scale, 1e-300), d / np.where(norm > 0, norm, 1), 0.0)
    assert np.abs(grad - unit).max() < 1e-6                             # stored in float32


def _serpentine():
    """A corridor one cell wide that winds between walls one cell thick (free on both
    sides), each turning round a wall's end -- two convex corners -- through a gap one cell
    wide; the goal at its far end."""
    kind = np.ones((17, 30), dtype=np.uint8)
    kind[1:-1, 1:-1] = lt.FREE
    for k, row in enumerate(range(2, 16, 2)):
        kind[row, 1:-1] = lt.WALL
        kind[row, 1 if k % 2 else -2] = lt.FREE            # the gap, at alternate ends
    return Scene(kind, (kind == lt.WALL).astype(float), name="serpentine").with_goal((15, 1))


def test_curves_keep_their_distance_from_thin_walls_and_convex_corners():
    """The field holds the walls' value on the wall squares' faces, so a curve turning round
    a thin wall's end keeps a distance from its convex corners (measured exactly): at least
    a third of a cell, on every turn, with no fall-back to the grid.  (With the walls'
    value at their centres the curves cut the corners: clearance 0.)  The harmonic field's
    own crest through such a turn passes about 0.35 cells from the inner corner (its
    ``r^(2/3)`` rise there against ``r^2`` at the outer one), so more is not asked."""
    scene = _serpentine()
    starts = [(1, 1), (1, 14), (3, 20), (7, 5), (11, 27)]
    r = lt.plan(scene, solve(scene), starts=starts, smooth=True)
    _check_curves(scene, r)
    assert r.curve_status == ["reached"] * len(starts) and not r.fallbacks.any()
    clear = [cv.clearance(scene, c) for c in r.curves]
    assert min(clear) >= 1 / 3, clear


def test_one_launch_with_room_records_what_counting_first_does():
    """Curves traced with room for each (too little for some: traced again) are the curves
    of a first launch that counts and a second that records, bit for bit."""
    from lbbc_taichi.agents import streamline
    from lbbc_taichi.representation import descent_key, field_values

    scene = load_scene(MAPS["maze"][0])
    scene = scene.with_goal(tuple(np.argwhere(scene.kind == 0)[100]))
    field = solve(scene)
    starts = lt.random_free_cells(scene, 40, seed=3)
    values, _ = field_values(field.u, "log")
    args = (scene, descent_key(values, "log"), values, -np.inf, True, starts, 1 << 20)
    counted, status, falls = streamline.trace(*args)
    sizes = np.array([len(c) for c in counted])
    room = np.where(np.arange(len(starts)) % 2 == 0, sizes, sizes // 3)    # half too small
    roomy, status2, falls2 = streamline.trace(*args, room=room)
    assert status == status2 and np.array_equal(falls, falls2)
    assert all(np.array_equal(a, b) for a, b in zip(counted, roomy))
    planned = lt.plan(scene, field, starts=starts, smooth=True).curves
    assert all(np.array_equal(a, b) for a, b in zip(counted, planned))
