"""Agents: the paper's Fig. 3 outcome, move invariants, unreachable queries, reproducibility."""

import numpy as np
import pytest
from conftest import MAPS, SCENES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lbbc_taichi import GOAL, WALL, LbbcError, Scene, load_scenarios, load_scene, solve
from lbbc_taichi.agents import label_regions, octile_length, plan


def check_path(scene, path, status):
    path = np.asarray(path)
    assert (scene.kind[path[:, 0], path[:, 1]] != WALL).all()           # never in a wall
    d = np.diff(path, axis=0)
    assert (np.abs(d).max(axis=1) == 1).all() if len(d) else True       # 8-neighbour steps
    diag = (d[:, 0] != 0) & (d[:, 1] != 0)
    prev = path[:-1][diag]
    assert (scene.kind[prev[:, 0] + d[diag, 0], prev[:, 1]] != WALL).all()   # no corner cutting
    assert (scene.kind[prev[:, 0], prev[:, 1] + d[diag, 1]] != WALL).all()
    if status == "reached":
        assert scene.kind[tuple(path[-1])] == GOAL


@pytest.mark.parametrize("size", [128, 256])
def test_fig3_descent_fails_where_lbbc_escapes(size):
    a = load_scene(SCENES / "fig3a.toml", size=size)
    b = load_scene(SCENES / "fig3b.toml", size=size)
    ua, ub = solve(a, representation="temperature"), solve(b, representation="temperature")
    for ctrl in ("descent", "lbbc"):
        r = plan(a, ua, controller=ctrl)
        assert r.status == ["reached"] * 3, (ctrl, r.status)
    d = plan(b, ub, controller="descent")
    assert d.status.count("stuck") >= 1 and "reached" in d.status
    lb = plan(b, ub, controller="lbbc")
    assert lb.status == ["reached"] * 3
    for r, s in ((d, b), (lb, b)):
        for p, stt, length in zip(r.paths, r.status, r.lengths):
            check_path(s, p, stt)
            assert abs(octile_length(p) - length) < 1e-9


def test_runs_are_reproducible_and_agents_independent():
    s = load_scene(SCENES / "fig3b.toml")
    u = solve(s)
    one = plan(s, u, seed=7)
    again = plan(s, u, seed=7)
    more = plan(s, u, seed=7, starts=list(s.starts) + [(60, 60), (100, 100)])
    for k in range(3):
        assert np.array_equal(one.paths[k], again.paths[k])
        assert np.array_equal(one.paths[k], more.paths[k])


def test_unreachable_starts_are_reported_at_once():
    s = load_scene(MAPS["rmtst01"][0])
    queries = load_scenarios(MAPS["rmtst01"][1])
    odd = [q for q in queries if q.optimal_length == 0 and q.start != q.goal]
    labels = label_regions(s)
    for q in odd:
        assert labels[q.start] != labels[q.goal]
        g = s.with_goal(q.goal)
        r = plan(g, solve(g), starts=[q.start])
        assert r.status == ["unreachable"] and r.steps[0] == 0
    solvable = [q for q in queries if q.optimal_length > 0][:50]
    assert all(labels[q.start] == labels[q.goal] for q in solvable)


def test_descent_stops_stuck_on_a_flat_field():
    s = load_scene(SCENES / "empty.toml", size=32)
    flat = np.where(s.kind == GOAL, 0.0, 1.0)
    r = plan(s, flat, controller="descent", representation="temperature")
    assert r.status == ["stuck"] * 3 and (r.steps == 0).all()
    with pytest.raises(LbbcError, match="controller"):
        plan(s, flat, controller="astar", representation="temperature")
    with pytest.raises(LbbcError, match="plain array"):
        plan(s, flat, controller="descent")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 10_000), st.sampled_from(["lbbc", "descent"]))
def test_invariants_on_random_scenes(seed, controller):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(8, 40, size=2)
    kind = np.where(rng.random((h, w)) < 0.3, WALL, 0).astype(np.uint8)
    free = np.argwhere(kind != WALL)
    if len(free) < 3:
        return
    g = tuple(free[rng.integers(len(free))])
    kind[g] = GOAL
    values = np.where(kind == WALL, 1.0, 0.0)
    scene = Scene(kind, values, goal=g)
    starts = [tuple(free[k]) for k in rng.integers(len(free), size=5)]
    u = solve(scene)
    r = plan(scene, u, starts=starts, controller=controller, seed=seed, max_steps=300)
    labels = label_regions(scene)
    for p, status, s0 in zip(r.paths, r.status, starts):
        assert tuple(p[0]) == s0
        check_path(scene, p, status)
        assert (status == "unreachable") == (labels[s0] != labels[g])


def test_one_call_plans_100k_agents_in_bounded_memory():
    s = load_scene(SCENES / "rooms.toml", size=96)
    field = solve(s)
    free = np.argwhere(s.kind == 0)
    starts = free[np.random.default_rng(3).integers(len(free), size=100_000)]
    r = plan(s, field, starts=starts, controller="lbbc", record_paths=False)
    assert len(r.status) == 100_000 and r.paths == []
    assert r.launches <= -(-int(r.steps.max()) // 64) + 1          # one launch per 64 steps
    reached = np.array(r.status) == "reached"
    assert reached.mean() > 0.95
    # agent k's outcome does not depend on the batch: the first ten, planned alone
    alone = plan(s, field, starts=starts[:10], controller="lbbc")
    assert alone.status == r.status[:10] and np.array_equal(alone.steps, r.steps[:10])
    assert np.allclose(alone.lengths, r.lengths[:10])
    for p, st_ in zip(alone.paths, alone.status):
        check_path(s, p, st_)


@pytest.mark.parametrize("controller", ["descent", "lbbc"])
@pytest.mark.parametrize("name", sorted(MAPS))
def test_scenarios_on_every_shared_map(name, controller):
    from lbbc_taichi.scenarios import run_scenarios

    m, scen = MAPS[name]
    queries, summary = run_scenarios(load_scene(m), scen, limit=25, controller=controller)
    assert summary["queries"] == len(queries) == 25
    assert summary["unreachable_reported"] == summary["unreachable_queries"]
    for q in queries:
        assert {"start", "goal", "optimal", "status", "length", "ratio", "turns",
                "clearance"} <= set(q)
        if q["status"] == "reached":
            # no walk beats the benchmark's optimal octile length; clearance >= 0.5 off the walls
            assert q["length"] >= q["optimal"] * (1 - 1e-5)        # .scen rounds to 6 digits
            assert q["clearance"] >= 0.5 and q["turns"] >= 0
    if controller == "lbbc":
        assert summary["reached_percent"] >= (25.0 if name != "random" else 95.0)


@pytest.mark.parametrize("controller", ["lbbc", "descent"])
def test_moves_4_walks_only_up_down_left_right(controller):
    """``plan(moves=4)``: every step of every walk is one of the four, on a real map with
    its scenarios; each reached walk is at least the 4-connected BFS distance long, and
    the same plan on 8 moves takes diagonals (the model is not a no-op)."""
    from conftest import bfs_steps

    m, s = MAPS["random"]
    scene = load_scene(m)
    queries = load_scenarios(s)[:12]
    diagonal = 0
    for q in queries:
        goal = scene.with_goal(q.goal)
        field = solve(goal)
        four = plan(goal, field, starts=[q.start], controller=controller, moves=4)
        path = np.asarray(four.paths[0])
        steps = np.abs(np.diff(path, axis=0)).sum(axis=1)
        assert (steps == 1).all(), q
        assert (scene.kind[path[:, 0], path[:, 1]] != WALL).all()
        if four.status[0] == "reached":
            assert four.lengths[0] == len(path) - 1 >= bfs_steps(scene, q.start, q.goal)
        eight = np.asarray(plan(goal, field, starts=[q.start], controller=controller).paths[0])
        diagonal += int((np.abs(np.diff(eight, axis=0)).sum(axis=1) == 2).sum())
    assert diagonal > 0
    with pytest.raises(LbbcError, match="moves: expected 4"):
        plan(goal, field, starts=[q.start], moves=6)
