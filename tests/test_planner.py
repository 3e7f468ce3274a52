"""The planner: fields equal to solve (and to tree elimination on a perfect maze), save and
load, map edits against cold set-ups, the factor cache's bound, --planner on the CLI."""

import json

import numpy as np
import pytest
from conftest import LARGE_MAPS, MAPS, SCENES, tree_log_field

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, load_scene, solve
from lbbc_taichi.cli import main
from lbbc_taichi.solvers import direct


def _same_field(a, b, tol=1e-12):
    fin = np.isfinite(a)
    assert np.array_equal(fin, np.isfinite(b))              # unreachable cells included
    assert np.abs(a[fin] - b[fin]).max(initial=0.0) <= tol


@pytest.fixture(scope="module")
def maze():
    return load_scene(MAPS["maze"][0])


def _goals(scene, k, seed=0):
    free = np.argwhere(scene.kind == 0)
    pick = np.random.default_rng(seed).choice(len(free), size=k, replace=False)
    return [tuple(int(v) for v in free[i]) for i in pick]


def test_planner_fields_equal_solve(maze):
    planner = lt.Planner(maze)
    goals = _goals(maze, 4)
    fields = planner.fields(goals)
    lt.factor_cache.clear()                   # the reference factors the map anew, not from the
    for goal, r in zip(goals, fields):     # planner's factor in the process cache
        _same_field(r.u, solve(maze.with_goal(goal)).u)
        assert solve(maze.with_goal(goal)).u is not r.u
    for rep in ("complement", "temperature"):
        p = lt.Planner(maze, "direct", representation=rep)
        np.testing.assert_allclose(p.field(goals[0]).u,
                                   solve(maze.with_goal(goals[0]), "direct", representation=rep).u,
                                   rtol=1e-12, atol=1e-300)
    iterative = lt.Planner(maze, "4egsor", representation="temperature")
    assert iterative.factor is None
    np.testing.assert_array_equal(iterative.field(goals[1]).u,
                                  solve(maze.with_goal(goals[1]), "4egsor",
                                        representation="temperature").u)


def test_a_planner_outlives_a_restart_of_taichi(maze):
    """A planner set up on Vulkan keeps working after ``lt.init`` restarted Taichi on
    another arch and back (its factor's device arrays went with the first program: it sets
    the map up again), and its fields stay the CPU's."""
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    goals = _goals(maze, 3, seed=5)
    try:
        lt.init("vulkan", "f64")
        planner = lt.Planner(maze)
        first = planner.field(goals[0]).u
        lt.init("cpu", "f64")
        lt.init("vulkan", "f64")
        later = [r.u for r in planner.fields(goals[1:])]
    finally:
        lt.init("cpu", "f64")
    for goal, u in zip(goals, [first] + later):
        _same_field(u, solve(maze.with_goal(goal)).u)


def test_a_planner_outlives_a_restart_of_taichi_on_the_cpu(maze):
    """The same on the CPU alone, across a change of precision: a float64 planner asked in
    float32 answers in float32 (its factor set up again), and in float64 again after."""
    goals = _goals(maze, 3, seed=7)
    try:
        planner = lt.Planner(maze)
        first = planner.field(goals[0])
        lt.init("cpu", "f32")
        mid = planner.field(goals[1])
        lt.init("cpu", "f64")
        last = planner.field(goals[2])
    finally:
        lt.init("cpu", "f64")
    lt.factor_cache.clear()
    assert (first.precision, mid.precision, last.precision) == ("f64", "f32", "f64")
    for goal, r in ((goals[0], first), (goals[2], last)):
        _same_field(r.u, solve(maze.with_goal(goal)).u)
    ref = solve(maze.with_goal(goals[1])).u
    fin = np.isfinite(ref)
    assert np.array_equal(fin, np.isfinite(mid.u))
    assert np.abs(np.expm1(mid.u[fin] - ref[fin])).max() <= 1e-3      # float32's relative


def test_planner_equals_tree_elimination_on_a_perfect_maze():
    scene = load_scene(LARGE_MAPS["maze512"][0])
    planner = lt.Planner(scene)
    for goal in ((1, 1), (255, 255)):
        r = planner.field(goal)
        exact = tree_log_field(scene.with_goal(goal))
        _same_field(r.u, exact, tol=1e-9)


def test_plan_and_team_from_the_planner(maze):
    planner = lt.Planner(maze)
    goal, start, other = _goals(maze, 3, seed=1)
    r = planner.plan([start], goal, smooth=True)
    ref = lt.plan(maze.with_goal(goal), solve(maze.with_goal(goal)), starts=[start], smooth=True)
    np.testing.assert_array_equal(r.paths[0], ref.paths[0])
    np.testing.assert_array_equal(r.curves[0], ref.curves[0])
    team = planner.team([start, other], [goal, start])
    assert team.status == ["reached", "reached"]


def test_save_and_load_round_trip_and_refuse_another_map(maze, tmp_path):
    planner = lt.Planner(maze)
    path = planner.save(tmp_path / "maze.npz")
    back = lt.Planner.load(path, maze.with_goal(_goals(maze, 1)[0]))   # a goal is no part of it
    assert back.factor is not planner.factor and back.factor.nnz == planner.factor.nnz
    for goal in _goals(maze, 3, seed=2):
        np.testing.assert_array_equal(back.field(goal).u, planner.field(goal).u)
    with pytest.raises(LbbcError, match="a planner of another map"):
        lt.Planner.load(path, load_scene(MAPS["random"][0]))
    with pytest.raises(LbbcError, match="a planner of another map"):
        lt.Planner.load(path, maze.with_edits(block=[_goals(maze, 1)[0]]))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(LbbcError, match="not a planner file"):
        lt.Planner.load(tmp_path / "junk.npz", maze)
    np.savez(tmp_path / "old.npz", header=np.array(json.dumps(
        {"format": "lbbc-planner", "version": "0.0.1", "digest": ""})))
    with pytest.raises(LbbcError, match="a planner of lbbc-taichi 0.0.1"):
        lt.Planner.load(tmp_path / "old.npz", maze)


def _rewrite(src, dst, change, forge):
    """``src``'s arrays through ``change`` into ``dst``; with ``forge`` the header's checksums
    made again to match (a file that lies about itself, not only a damaged one)."""
    from lbbc_taichi.planner import checksum

    with np.load(src, allow_pickle=False) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    change(arrays)
    if forge:
        header = json.loads(str(arrays["header"]))
        header["checksums"] = {k: checksum(v) for k, v in arrays.items() if k != "header"}
        arrays["header"] = np.array(json.dumps(header))
    np.savez(dst, **arrays)


def _set(name, k, value):
    def change(arrays):
        arrays[f"factor_{name}"][k] = value(arrays[f"factor_{name}"]) if callable(value) else value
    return change


LIES = {  # (change, what the forged file's error names)
    "index": (_set("col_indices", 5, 10**8), "factor_col_indices: expected rows in"),
    "order": (_set("order", 1, lambda a: a[0]), "factor_order: expected a permutation"),
    "coef": (_set("col_coef", 7, lambda a: a[7] * 1.01), None),
    "sign": (_set("col_coef", 3, -0.1), "factor_col_coef: expected finite numbers at least 0"),
    "pivot": (_set("inverse_pivots", 2, 0.1), "factor_inverse_pivots: expected finite"),
    "indptr": (_set("col_indptr", 4, lambda a: a[6]), "factor_col_indptr: expected a non-decr"),
    "walls": (lambda a: a.__setitem__("walls", ~a["walls"]), "its walls are not the map's"),
}


@pytest.mark.parametrize("lie", sorted(LIES))
def test_a_planner_file_that_lies_is_refused_in_one_line(lie, tmp_path, capsys):
    """Each damage to a planner file fails its checksum; the same damage with checksums
    forged to match fails the factor's structure and signs, where they can see it."""
    scene = load_scene(MAPS["random"][0])
    good = lt.Planner(scene).save(tmp_path / "good.npz")
    change, forged_error = LIES[lie]
    goal = [str(v) for v in _goals(scene, 1, seed=1)[0]]
    for forge in (False, True):
        bad = tmp_path / f"{lie}-{forge}.npz"
        _rewrite(good, bad, change, forge)
        if forge and forged_error is None:
            continue                             # within its sign: only a checksum sees it
        with pytest.raises(LbbcError) as e:
            lt.Planner.load(bad, scene)
        want = forged_error if forge else "fails its checksum"
        assert want in str(e.value) and str(bad) in str(e.value), str(e.value)
        assert main(["solve", str(MAPS["random"][0]), "--goal", *goal, "--planner",
                     str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and want in err


def test_a_planner_file_with_an_index_out_of_range_does_not_crash_the_process(tmp_path):
    """Before its checks, one entry of ``col_indices`` set to 10^8 ended the process with a
    segmentation fault (exit 139): the CLI in a child process exits 2 with one line."""
    import subprocess
    import sys

    scene = load_scene(MAPS["random"][0])
    good = lt.Planner(scene).save(tmp_path / "good.npz")
    bad = tmp_path / "bad.npz"
    _rewrite(good, bad, LIES["index"][0], forge=True)
    goal = [str(v) for v in _goals(scene, 1, seed=1)[0]]
    cli = "import sys; from lbbc_taichi.cli import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run([sys.executable, "-c", cli, "solve", str(MAPS["random"][0]), "--goal",
                          *goal, "--planner", str(bad)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2, run.stderr[-500:]
    assert len(run.stderr.strip().splitlines()) == 1 and "col_indices" in run.stderr


def test_a_planner_of_other_code_is_refused(maze, tmp_path, monkeypatch):
    """A planner file holds the digest of the source that made it: after a change of it the
    file is refused in one line (prepare it again), not taken for this code's."""
    import lbbc_taichi.planner as planner_module

    path = lt.Planner(maze).save(tmp_path / "maze.npz")
    monkeypatch.setattr(planner_module, "code_digest", lambda: "0123456789abcdef")
    with pytest.raises(LbbcError, match="code 0123456789abcdef"):
        lt.Planner.load(path, maze)


def _room_with_a_door():
    """Two rooms joined by one door (row 10, col 12); the goal in the left room."""
    kind = np.zeros((21, 25), dtype=np.uint8)
    kind[[0, -1], :] = 1
    kind[:, [0, -1]] = 1
    kind[:, 12] = 1
    kind[10, 12] = 0
    return lt.Scene(kind, kind.astype(float), name="rooms")


@pytest.fixture(params=["plain", "scaled"])
def factors(request, monkeypatch):
    """Factors as QDLDL's float64 gives them, or every one made again in scaled arithmetic
    (as a large cluttered map's is: the floor raised to 1)."""
    lt.factor_cache.clear()
    if request.param == "scaled":
        monkeypatch.setattr(direct, "EXACT_FLOOR", 1.0)
    yield request.param
    lt.factor_cache.clear()


@pytest.mark.parametrize("edit", ["block", "free", "both", "cut", "reopen"])
def test_edits_equal_a_cold_set_up(edit, factors):
    scene = _room_with_a_door()
    goal = (5, 5)
    block, free = {"block": ([(3, 7), (4, 7), (5, 8)], []),
                   "free": ([], [(4, 12), (15, 12)]),
                   "both": ([(2, 2), (16, 20)], [(4, 12)]),
                   "cut": ([(10, 12)], []),                     # the door: the right room cut off
                   "reopen": ([], [])}[edit]
    planner = lt.Planner(scene)
    assert planner.factor.scaled == (factors == "scaled")
    if edit == "reopen":
        planner.update(block=[(10, 12)])
        planner.update(free=[(10, 12)])
        edited = scene
    else:
        planner.update(block=block, free=free)
        edited = scene.with_edits(block=block, free=free)
    lt.factor_cache.clear()                   # cold: not the edited factor the cache holds
    cold = solve(edited.with_goal(goal))
    _same_field(planner.field(goal).u, cold.u, tol=1e-10)
    # an edit that opens no cell the map did not have re-factors only the rows it changes
    partial = getattr(planner.factor, "refactored_rows", None)
    if edit in ("block", "cut", "reopen"):
        assert 0 < partial < planner.factor.n
    else:                                  # (4, 12) was a wall: the map is factored again
        assert partial is None
    if edit == "cut":
        assert not np.isfinite(cold.u[10, 20])                 # unreachable, and so reported
    assert np.array_equal(planner.scene.kind, edited.kind)


def test_edits_of_a_maze_equal_a_cold_set_up_and_save_with_their_structure(maze, tmp_path,
                                                                          factors):
    goal = _goals(maze, 1, seed=5)[0]
    cells = [c for c in _goals(maze, 40, seed=6) if c != goal][:30]
    planner = lt.Planner(maze)
    planner.update(block=cells[:20])
    planner.update(free=cells[:5], block=cells[20:])   # some reopened, more blocked
    edited = maze.with_edits(block=cells[5:])
    assert np.array_equal(planner.scene.kind, edited.kind)
    assert 0 < planner.factor.refactored_rows < planner.factor.n
    lt.factor_cache.clear()                   # cold: not the edited factor the cache holds
    cold = solve(edited.with_goal(goal))
    _same_field(planner.field(goal).u, cold.u, tol=1e-10)
    back = lt.Planner.load(planner.save(tmp_path / "edited.npz"), edited)
    assert back.factor.scaled == planner.factor.scaled == (factors == "scaled")
    np.testing.assert_array_equal(back.field(goal).u, planner.field(goal).u)


def test_bad_edits_are_one_line(maze):
    planner = lt.Planner(maze.with_goal((1, 1)) if maze.kind[1, 1] == 0 else maze)
    goal = tuple(np.argwhere(planner.scene.kind == 2)[0]) if (planner.scene.kind == 2).any() else None
    with pytest.raises(LbbcError, match="no cells"):
        planner.update()
    with pytest.raises(LbbcError, match="outside the 128x128 grid"):
        planner.update(block=[(500, 3)])
    if goal is not None:
        with pytest.raises(LbbcError, match="is the goal"):
            planner.update(block=[goal])
    with pytest.raises(LbbcError, match="both blocked and freed"):
        planner.update(block=[(2, 2)], free=[(2, 2)])


def test_the_factor_cache_is_bounded_in_bytes(monkeypatch):
    cache = direct.FactorCache()
    monkeypatch.setattr(direct, "FACTORS", cache)       # this test's own, empty
    scenes = [lt.SceneBuilder(24 + 8 * k).outer_wall().build() for k in range(3)]
    one = cache.factor(scenes[0].kind != lt.WALL)
    cache.limit = int(2.5 * one.nbytes)
    planners = [lt.Planner(s) for s in scenes]
    info = cache.info()
    held = info["factors"]
    assert info["bytes"] == sum(b for _, b in held) and info["limit"] == cache.limit
    assert info["bytes"] <= cache.limit or len(held) == 1
    assert held[-1][0] == planners[-1].factor.n                  # the newest stays
    assert len(held) < 3
    # a planner whose factor left the cache still answers from its own
    r = planners[0].field((5, 5))
    _same_field(r.u, solve(scenes[0].with_goal((5, 5))).u)
    # the planner says what it holds; cleared, its fields go and its factor stays
    assert planners[0].info()["fields"] == [(5, 5)] and planners[0].info()["field_bytes"] > 0
    assert planners[0].info()["factor"] == (planners[0].factor.n, planners[0].factor.nbytes)
    planners[0].clear()
    assert planners[0].info()["fields"] == [] and planners[0].info()["factor"] is not None
    _same_field(planners[0].field((5, 5)).u, r.u)
    # cleared, it holds nothing, and a cold solve gives the warm one's field, bit for bit
    warm = solve(scenes[1].with_goal((5, 5))).u
    cache.clear()
    assert cache.info() == {"factors": [], "bytes": 0, "limit": cache.limit, "offered": 0}
    assert np.array_equal(solve(scenes[1].with_goal((5, 5))).u, warm)
    assert len(cache.info()["factors"]) == 1


def test_prepare_and_planner_on_the_cli(maze, tmp_path, capsys):
    out = tmp_path / "maze.npz"
    assert main(["prepare", str(MAPS["maze"][0]), "--out", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["factor_cells"] == np.count_nonzero(maze.kind == 0) and out.is_file()
    goal = [str(v) for v in _goals(maze, 1, seed=3)[0]]
    assert main(["solve", str(MAPS["maze"][0]), "--goal", *goal, "--planner", str(out),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["converged"]
    assert main(["scenarios", *map(str, MAPS["maze"]), "--limit", "3", "--planner", str(out),
                 "--json", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["solve", str(MAPS["random"][0]), "--goal", "1", "1", "--planner", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "a planner of another map" in err
    assert main(["prepare", str(MAPS["maze"][0]), "--out", str(tmp_path / "x.txt")]) == 2
    assert not (tmp_path / "x.txt").exists()
    capsys.readouterr()
    # a method or representation whose solves would not use the planner: refused, not ignored
    for extra in (["--method", "ordered-4eg"], ["--representation", "temperature"]):
        assert main(["solve", str(MAPS["maze"][0]), "--goal", *goal, "--planner", str(out),
                     *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "holds the direct method's set-up" in err, err
    assert main(["solve", str(MAPS["maze"][0]), "--goal", *goal, "--planner", str(out),
                 "--representation", "temperature", "--method", "direct", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == "direct"


def test_the_sweeps_take_over_where_a_factor_would_not_fit(maze, monkeypatch, capsys):
    """A forced small memory budget: the default log field goes to the ordered sweeps, says
    so in a warning and in the result; ``direct`` asked for by name is refused."""
    import lbbc_taichi.solvers as solvers

    goal = _goals(maze, 1, seed=4)[0]
    exact = solve(maze.with_goal(goal))
    monkeypatch.setattr(solvers, "direct_budget", lambda: 1000)
    with pytest.warns(lt.errors.DirectTooLargeWarning, match="ordered-4eg sweeps solve it"):
        r = solve(maze.with_goal(goal))
    assert r.method == "ordered-4eg" and "may take" in r.note and r.converged
    fin = np.isfinite(exact.u)
    assert np.abs(r.u[fin] - exact.u[fin]).max() < 1e-4
    with pytest.raises(LbbcError, match="direct: a factorization of 14,818 cells may take"):
        solve(maze.with_goal(goal), "direct")
    with pytest.warns(lt.errors.DirectTooLargeWarning):
        planner = lt.Planner(maze)
    assert planner.factor is None and planner.resolved_method == "ordered-4eg" and planner.note
    assert main(["solve", str(MAPS["maze"][0]), "--goal", *map(str, goal), "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["method"] == "ordered-4eg"
    assert cap.err.count("\n") == 1 and "warning: " in cap.err and "sweeps solve it" in cap.err


def test_robots_replan_when_the_map_changes_and_never_enter_a_blocked_cell():
    scene = load_scene(SCENES / "door.toml")
    door = {tuple(c) for c in scene.meta["events"][0]["cells"].tolist()}
    assert len(door) == 6 and scene.meta["events"][1]["action"] == "free"
    run = lt.Planner(scene).plan_events(scene.starts, scene.goal)
    assert run.status == ["reached"] * 3 and [t for t, _ in run.timeline] == [0, 4, 60]
    for p in run.paths:
        shut = [tuple(c) for c in p[4:61].tolist()]                # steps 4..60: the door shut
        assert not door & set(shut[1:])
        assert np.all(np.abs(np.diff(p, axis=0)) <= 1)             # one cell per step at most
    # the far room's robots had to wait for the door: they arrive after it opens
    assert all(len(p) - 1 > 60 for p in run.paths)
    # a robot standing in the doorway when it shuts stops there
    stuck = lt.Planner(scene).plan_events([(17, 22)], scene.goal,
                                          events=[{"step": 1, "action": "block",
                                                   "cells": [(16, 22), (15, 22)]}])
    assert stuck.status == ["blocked"] and stuck.events[0]["stopped"] == [0]
    assert list(stuck.paths[0][-1]) in ([16, 22], [15, 22])


def test_run_with_events_writes_the_changes_and_the_animation(tmp_path, capsys):
    out = tmp_path / "door"
    assert main(["run", str(SCENES / "door.toml"), "--swarm", "12", "--out", str(out),
                 "--json", "--quiet"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert [e["step"] for e in s["events"]] == [4, 60]
    assert s["controllers"]["lbbc"]["reached"] == 3
    assert (out / "swarm.gif").stat().st_size > 1000
    assert "after step 4: block 6 cell(s)" in (out / "summary.md").read_text()


@pytest.mark.parametrize("body, match", [
    ("[[events]]\naction = 'block'\ncells = [[3, 3]]\n", "events\\[0\\].step: missing"),
    ("[[events]]\nstep = 2\naction = 'melt'\ncells = [[3, 3]]\n", "events\\[0\\].action"),
    ("[[events]]\nstep = 2\naction = 'free'\n", "events\\[0\\]: no cells"),
    ("[[events]]\nstep = 2\naction = 'free'\ncells = [[300, 3]]\n", "outside the 16x16 grid"),
    ("[[events]]\nstep = 2\naction = 'free'\ncells = [[3, 3]]\nwhen = 1\n", "unknown key"),
])
def test_bad_events_are_one_line(tmp_path, body, match):
    f = tmp_path / "s.toml"
    f.write_text("size = 16\ngoal = [8, 8]\n" + body)
    with pytest.raises(LbbcError, match=match):
        load_scene(f)


def test_a_float64_planner_file_loaded_in_float32_keeps_its_small_entries(tmp_path):
    """random512-20-0's factor has entries below float32's range: a planner saved in
    float64 and loaded in float32 holds them as mantissas and exponents (they were rounded
    to 0 and every field failed its check, to the sweeps)."""
    base = load_scene(LARGE_MAPS["random512"][0])
    goal = _goals(base, 1, seed=9)[0]
    planner = lt.Planner(base)
    assert not planner.factor.scaled
    path = planner.save(tmp_path / "random512.npz")
    ref = planner.field(goal).u
    try:
        lt.init("cpu", "f32")
        back = lt.Planner.load(path, base)
        r = back.field(goal)
        scaled = back.factor.scaled
    finally:
        lt.init("cpu", "f64")
    assert scaled and r.method == "direct" and r.precision == "f32"
    _same_field(r.u, ref, tol=1e-5)


def test_a_factors_nbytes_is_the_memory_it_holds():
    """``Factor.nbytes`` (what the cache's bound counts) against the memory a new factor
    keeps allocated, measured by tracemalloc (numpy reports its arrays to it): every array
    counted, none twice, within the Python objects around them."""
    import gc
    import tracemalloc

    free = lt.load_scene(MAPS["maze"][0]).kind != lt.WALL
    direct.Factor(free)                              # compiles and caches what a first one does
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        factor = direct.Factor(free)
        gc.collect()
        held = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    made = factor.nbytes - free.nbytes               # (the map's cells are the caller's array)
    assert made <= held <= made + 64 * 1024, (made, held)
