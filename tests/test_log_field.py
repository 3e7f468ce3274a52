"""The log field: scaled storage, the direct method and the ordered sweeps against exact
references far below float64's range; validity on every shared map; solve_many; defaults."""

import json
import warnings

import numpy as np
import pytest
from conftest import LARGE_MAPS, MAPS, SCENES, direct_solve, tree_log_field

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, load_scenarios, load_scene, solve
from lbbc_taichi.agents import label_regions, percent_valid, plan
from lbbc_taichi.cli import main
from lbbc_taichi.solvers import solve_many


@pytest.fixture(scope="module")
def maze512():
    scene = load_scene(LARGE_MAPS["maze512"][0])
    f = scene.kind == 0
    edges = np.count_nonzero(f[1:] & f[:-1]) + np.count_nonzero(f[:, 1:] & f[:, :-1])
    assert edges == np.count_nonzero(f) - 1 and len(np.unique(label_regions(scene)[f])) == 1
    return scene


@pytest.mark.parametrize("goal", [(1, 1), (255, 255), (511, 509)])
def test_direct_log_field_is_exact_on_a_perfect_maze(maze512, goal):
    g = maze512.with_goal(goal)
    exact = tree_log_field(g)
    r = solve(g)
    assert r.method == "direct" and r.representation == "log" and r.converged
    fin = np.isfinite(exact)
    assert np.array_equal(fin, np.isfinite(r.u))
    assert exact[fin].min() < -2000                   # w below 1e-868: float64 holds none of it
    # log w to 1e-9 (w to 1e-9 relative): the reference's own sum of ~7,000 logs rounds by 1e-10
    assert np.abs(r.u[fin] - exact[fin]).max() <= 1e-9


def test_ordered_sweeps_reach_the_same_exact_field_on_a_maze():
    scene = SCENES / "maze.toml"
    g = load_scene(scene, size=96)
    # the scene's maze has loops; the reference here is the direct method, checked above
    ref = solve(g)
    for method in ("ordered-4eg", "ordered-eg", "ordered-gs"):
        r = solve(g, method, tol=1e-11)
        fin = np.isfinite(ref.u)
        assert r.converged and np.array_equal(fin, np.isfinite(r.u))
        assert np.abs(r.u[fin] - ref.u[fin]).max() <= 1e-8, method


def test_ordered_sweeps_on_the_perfect_maze_match_the_tree_reference(maze512):
    g = maze512.with_goal((255, 255))
    exact = tree_log_field(g)
    r = solve(g, "ordered-4eg", tol=1e-12)
    fin = np.isfinite(exact)
    assert r.converged and r.method == "ordered-4eg" and np.array_equal(fin, np.isfinite(r.u))
    assert np.abs(r.u[fin] - exact[fin]).max() <= 1e-8


@pytest.mark.parametrize("name", sorted(MAPS))
def test_log_field_matches_a_direct_solve_of_the_complement(name):
    """Against SuperLU in float64 (an independent assembly), where float64 holds w."""
    m, s = MAPS[name]
    scene = load_scene(m)
    goal = load_scenarios(s, shape=scene.shape)[-1].goal
    g = scene.with_goal(goal)
    comp = g.__class__(g.kind, 1.0 - g.values, goal=g.goal, outside=0.0, name=g.name)
    exact = direct_solve(comp)
    ok = (g.kind == 0) & (exact > 1e-280)
    for method, tol in (("direct", None), ("ordered-4eg", 1e-11)):
        r = solve(g, method, tol=tol)
        assert np.max(np.abs(np.exp(r.u[ok]) / exact[ok] - 1.0)) <= 1e-8, method


@pytest.mark.parametrize("name", sorted(MAPS) + sorted(LARGE_MAPS))
def test_default_field_is_valid_everywhere_on_every_shared_map(name):
    m, s = (MAPS | LARGE_MAPS)[name]
    scene = load_scene(m)
    goals = list(dict.fromkeys(q.goal for q in load_scenarios(s, shape=scene.shape)))
    picks = [goals[0], goals[len(goals) // 2], goals[-1]]
    labels = label_regions(scene)
    for g, r in zip(picks, solve_many(scene, picks)):
        assert np.isfinite(r.u[scene.with_goal(g).kind == 0]).any()
        assert not np.isnan(r.u).any()
        assert percent_valid(scene.with_goal(g), r, regions=labels) == 100.0


def test_solve_many_equals_single_solves():
    m, s = MAPS["warehouse"]
    scene = load_scene(m)
    goals = list(dict.fromkeys(q.goal for q in load_scenarios(s, shape=scene.shape)))[:5]
    for method in ("direct", "ordered-4eg"):
        many = solve_many(scene, goals, method)
        assert len(many) == len(goals)
        for g, r in zip(goals, many):
            one = solve(scene.with_goal(g), method)
            fin = np.isfinite(one.u)
            assert np.array_equal(fin, np.isfinite(r.u))
            assert np.abs(r.u[fin] - one.u[fin]).max() <= 1e-12, (method, g)
            assert r.iterations == one.iterations
    # a batch smaller than the goals (a memory budget of two fields) gives the same fields
    small = solve_many(scene, goals, "ordered-4eg", memory=2 * scene.kind.size * 64)
    for a, b in zip(small, many):
        assert np.array_equal(a.u, b.u)


def test_solve_many_refuses_bad_goals_in_one_line():
    scene = load_scene(MAPS["random"][0])
    wall = tuple(np.argwhere(scene.kind == 1)[0])
    free = tuple(np.argwhere(scene.kind == 0)[0])
    for goals, match in (([], "empty"), ([wall], "wall"), ([free, free], "twice"),
                         ([(99, 99)], "outside"), (5, "sequence")):
        with pytest.raises(LbbcError, match=match) as err:
            solve_many(scene, goals)
        assert "\n" not in str(err.value)
    with pytest.raises(LbbcError, match="memory"):
        solve_many(scene, [free], memory=0)
    with pytest.raises(LbbcError, match="not an option"):
        solve_many(scene, [free], initial=np.zeros(scene.shape))


def test_defaults_are_the_log_field_by_the_direct_method(capsys):
    s = load_scene(SCENES / "fig3b.toml")
    r = solve(s)
    assert (r.representation, r.method, r.iterations) == ("log", "direct", 0)
    assert plan(s, r, controller="descent").status == ["reached"] * 3
    assert percent_valid(s, r) == 100.0
    assert main(["solve", str(SCENES / "fig3b.toml"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["representation"], data["method"]) == ("log", "direct")
    # the paper's reproductions ask for the temperature by name
    paper = solve(s, representation="temperature")
    assert (paper.representation, paper.method) == ("temperature", "4egsor")
    assert "stuck" in plan(s, paper, controller="descent").status


def test_goal_squares_warm_walls_and_hot_walls():
    s = load_scene(SCENES / "rooms.toml", size=64)
    square = s.with_goal(s.goal, size=3)
    a, b = solve(square), solve(square, "ordered-4eg", tol=1e-12)
    fin = np.isfinite(a.u)
    assert np.abs(a.u[fin] - b.u[fin]).max() <= 1e-8
    warm = s.__class__(s.kind, np.where(s.kind == 1, 0.5, s.values), goal=s.goal, name="warm")
    w = solve(warm, representation="complement", method="4egsor", tol=1e-12)
    d = solve(warm, representation="complement")
    assert np.abs(w.u - d.u).max() <= 1e-9
    hot = s.__class__(s.kind, np.where(s.kind == 1, 2.0, s.values), goal=s.goal, name="hot")
    with pytest.raises(LbbcError, match="<= 1"):
        solve(hot)
    assert solve(hot, representation="temperature").converged


def test_options_the_log_field_and_the_direct_method_refuse():
    s = load_scene(SCENES / "fig3a.toml", size=32)
    with pytest.raises(LbbcError, match="ordered-4eg.*temperature"):
        solve(s, "sor")                        # a paper method names the log field's
    with pytest.raises(LbbcError, match="does not relax"):
        solve(s, "ordered-gs", omega=1.7)                # the log field: exact sweeps only
    with pytest.raises(LbbcError, match="jacobi"):
        solve(s, "jacobi")
    for bad in ({"tol": 1e-8}, {"max_iter": 10}, {"initial": np.zeros(s.shape)}, {"omega": 1.5}):
        with pytest.raises(LbbcError, match="direct"):
            solve(s, "direct", **bad)


def test_float32_log_field_never_underflows(maze512):
    g = maze512.with_goal((255, 255))
    exact = tree_log_field(g)
    try:
        lt.init("cpu", "f32")
        r = solve(g)
        o = solve(g, "ordered-4eg", tol=1e-5)
    finally:
        lt.init("cpu", "f64")
    fin = np.isfinite(exact)
    assert r.precision == "f32" and np.array_equal(fin, np.isfinite(r.u))
    # float32 rounds each of ~7,000 ratios along the longest path by 6e-8
    assert np.abs(r.u[fin] - exact[fin]).max() <= 1e-4
    assert np.abs(o.u[fin] - exact[fin]).max() <= 1e-2
    assert percent_valid(g, r) == 100.0


def test_lbbc_moves_as_descent_does_where_the_field_has_a_slope():
    m, s = MAPS["rmtst01"]
    scene = load_scene(m)
    queries = [q for q in load_scenarios(s, shape=scene.shape) if q.optimal_length > 0][-6:]
    for q in queries:
        g = scene.with_goal(q.goal)
        f = solve(g)
        d, lb = (plan(g, f, starts=[q.start], controller=c) for c in ("descent", "lbbc"))
        assert lb.status == d.status == ["reached"]
        assert np.array_equal(lb.paths[0], d.paths[0])
        paper = plan(g, f, starts=[q.start], controller="lbbc-paper")
        assert paper.status == ["reached"] and paper.lengths[0] >= d.lengths[0] - 1e-9


def test_a_direct_field_that_fails_its_check_is_finished_by_the_sweeps(monkeypatch):
    """The default log field hands a direct field that fails its check to the ordered
    sweeps, with a warning and a note, and gets the exact field back; naming ``direct``
    keeps the error.  (The direct field is spoiled here at one far cell: on a random 1024^2
    map the float64 factor itself loses couplings, see the next test.)"""
    from lbbc_taichi.solvers import direct

    goal = load_scenarios(MAPS["random"][1])[-1].goal
    scene = load_scene(MAPS["random"][0]).with_goal(goal)
    exact = solve(scene)
    far = np.unravel_index(np.where(np.isfinite(exact.u), exact.u, np.inf).argmin(), scene.shape)
    green = direct.green_fields

    def spoiled(scenes, memory):
        fields, seconds = green(scenes, memory)
        for f in fields:
            f[far] += 5.0
        return fields, seconds

    monkeypatch.setattr(direct, "green_fields", spoiled)
    import lbbc_taichi.solvers as solvers
    from dataclasses import replace as with_solver

    starts, sweeps = [], solvers.METHODS["ordered-4eg"]
    def watched(scenes, opts):                 # the sweeps start from a subsolution: cold
        starts.append(opts.initial)
        return sweeps.solver(scenes, opts)
    monkeypatch.setitem(solvers.METHODS, "ordered-4eg", with_solver(sweeps, solver=watched))
    with pytest.warns(lt.errors.DirectInexactWarning, match="ordered-4eg sweeps solved it again"):
        r = solve(scene)
    assert starts == [None]
    assert r.method == "ordered-4eg" and r.converged and "failed its check" in r.note
    fin = np.isfinite(exact.u)
    assert np.array_equal(fin, np.isfinite(r.u))
    assert np.abs(r.u[fin] - exact.u[fin]).max() <= 1e-4
    with pytest.raises(LbbcError, match="field is wrong"):
        solve(scene, "direct")
    with pytest.warns(lt.errors.DirectInexactWarning):
        many = solve_many(load_scene(MAPS["random"][0]), [goal])
    assert many[0].method == "ordered-4eg" and np.array_equal(many[0].u, r.u)


def test_a_factor_that_underflows_in_float64_is_factored_in_scaled_arithmetic():
    """random512-20-0 tiled 2 x 2: QDLDL's float64 factor loses 5,536 couplings to exactly 0
    (the direct field of a goal near the border then failed its check, residual 54.7, where
    the field is near e^-800).  The factor is made again in scaled arithmetic: every entry
    QDLDL holds exactly is the same to rounding, the lost ones are there (below 2^-1022),
    and the goals' fields pass their check, from the direct method itself."""
    import qdldl

    from lbbc_taichi import WALL, Scene
    from lbbc_taichi.solvers import direct, sparse

    kind = np.tile(load_scene(LARGE_MAPS["random512"][0]).kind, (2, 2))
    kind[[0, -1], :] = WALL
    kind[:, [0, -1]] = WALL
    scene = Scene(kind, np.where(kind == WALL, 1.0, 0.0))
    factor = direct.FACTORS.factor(kind != WALL)
    lower, diag, order = qdldl.Solver(sparse.laplacian(factor.free, factor.index)).factors()
    assert factor.scaled and np.array_equal(order, factor.order)
    mine = factor.arrays[2] * np.exp2(factor.exponents.astype(np.float64))
    held = -lower.data >= direct.EXACT_FLOOR
    assert np.count_nonzero(lower.data == 0.0) > 5000 and np.all(factor.arrays[2] > 0.0)
    assert np.abs(mine[held] / -lower.data[held] - 1.0).max() <= 1e-13
    assert np.abs(factor.arrays[3] * diag - 1.0).max() <= 1e-14
    assert np.count_nonzero(factor.exponents < -1022) > 5000
    goals = [(1008, 248), (1008, 42), (447, 1014), (995, 354)]      # the four that failed
    with warnings.catch_warnings():
        warnings.simplefilter("error", lt.errors.DirectInexactWarning)
        results = solve_many(scene, goals)
    assert all(r.method == "direct" and r.converged for r in results)
    assert min(r.u[np.isfinite(r.u)].min() for r in results) < -745    # below float64's range


def test_the_scaled_factorization_gives_the_tree_fields_on_a_perfect_maze(maze512, monkeypatch):
    """Every factor made in scaled arithmetic (the floor raised to 1): the same fields as
    tree elimination, and as QDLDL's float64 factor, to the last digits."""
    from lbbc_taichi.solvers import direct

    g = maze512.with_goal((255, 255))
    plain = solve(g)
    direct.FACTORS.clear()
    monkeypatch.setattr(direct, "EXACT_FLOOR", 1.0)
    try:
        r = solve(g)
        assert direct.FACTORS.factor(maze512.kind != 1).scaled
    finally:
        direct.FACTORS.clear()
    exact = tree_log_field(g)
    fin = np.isfinite(exact)
    assert np.array_equal(fin, np.isfinite(r.u))
    assert np.abs(r.u[fin] - exact[fin]).max() <= 1e-9
    assert np.abs(r.u[fin] - plain.u[fin]).max() <= 1e-10


def test_float32_direct_field_on_a_cluttered_map_is_the_float64_one():
    """random512-20-0's factor has 186,412 entries below float32's range (smallest 6e-210):
    float32 stored them as 0 and every direct field failed its check (residual inf).  Held
    as mantissas and exponents, the float32 field is float64's to float32's rounding, on
    the CPU and on Vulkan (the level-scheduled solves)."""
    base = load_scene(LARGE_MAPS["random512"][0])
    g = base.with_goal(load_scenarios(LARGE_MAPS["random512"][1])[-1].goal)
    ref = solve(g)
    fin = np.isfinite(ref.u)
    archs = ["cpu"] + (["vulkan"] if lt.probe("vulkan")["available"] else [])
    for arch in archs:
        try:
            lt.init(arch, "f32")
            with warnings.catch_warnings():
                warnings.simplefilter("error", lt.errors.DirectInexactWarning)
                r = solve(g)
        finally:
            lt.init("cpu", "f64")
        assert r.method == "direct" and r.precision == "f32" and r.arch == arch
        assert np.array_equal(fin, np.isfinite(r.u)) and ref.u[fin].min() < -500
        assert np.abs(r.u[fin] - ref.u[fin]).max() <= 1e-5, arch      # measured 1.3e-6
