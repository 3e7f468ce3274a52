"""Temperature, complement and log fields: agreement, relative accuracy, percent valid."""

import dataclasses
import json

import numpy as np
import pytest
from conftest import MAPS, SCENES, direct_solve

from lbbc_taichi import LbbcError, load_scene, load_scenarios, solve
from lbbc_taichi.agents import label_regions, percent_valid, plan
from lbbc_taichi.cli import main
from lbbc_taichi.scenarios import run_scenarios

MAP_NAMES = sorted(MAPS)


def _complement(scene):
    """The same scene with every fixed value v replaced by 1 - v (walls 0, goal 1)."""
    return dataclasses.replace(scene, values=1.0 - scene.values, outside=1.0 - scene.outside)


def _goals(name, count):
    m, s = MAPS[name]
    scene = load_scene(m)
    goals = list(dict.fromkeys(q.goal for q in load_scenarios(s, shape=scene.shape)))
    return scene, goals[:count]


@pytest.mark.parametrize("method", ["gs", "sor", "4egsor"])
def test_complement_is_one_minus_temperature(method):
    s = load_scene(SCENES / "rooms.toml", size=40)
    u = solve(s, method, tol=1e-13, representation="temperature").u
    w = solve(s, method, tol=1e-13, representation="complement").u
    assert np.abs(w - (1.0 - u)).max() <= 1e-10


@pytest.mark.parametrize("method", ["direct", "ordered-4eg", "ordered-gs"])
def test_log_field_is_the_log_of_the_complement(method):
    s = load_scene(MAPS["maze"][0]).with_goal((68, 68))
    w = solve(s, "4egsor", representation="complement")
    p = solve(s, method, representation="log", tol=None if method == "direct" else 1e-11)
    assert p.converged and p.method == method and p.representation == "log"
    pos = w.u > 0
    assert np.all(np.abs(np.exp(p.u[pos]) / w.u[pos] - 1.0) <= 1e-8)
    assert np.all(p.u[~pos] == -np.inf)


@pytest.mark.parametrize("rep, method", [("complement", "4egsor"), ("log", "ordered-4eg"),
                                         ("log", "direct")])
def test_relative_accuracy_against_a_direct_solve_of_the_complement(rep, method):
    s = load_scene(MAPS["maze"][0]).with_goal((68, 68))
    exact = direct_solve(_complement(s))              # walls 0, goal 1: full relative precision
    r = solve(s, method, representation=rep, tol=None if method == "direct" else 1e-11)
    free = s.kind == 0
    got = r.u[free] if rep == "complement" else np.exp(r.u[free])
    assert exact[free].min() < 1e-40                  # values the temperature cannot hold
    assert np.max(np.abs(got / exact[free] - 1.0)) <= 1e-7


@pytest.mark.parametrize("rep, method, omega", [("complement", "4egsor", 1.5),
                                               ("log", "ordered-4eg", None)])
def test_fixed_cells_are_exact_and_max_change_is_relative(rep, method, omega):
    s = load_scene(SCENES / "fig3b.toml", size=48)
    r = solve(s, method, omega=omega, representation=rep, tol=1e-10)
    fixed = s.kind != 0
    want = 1.0 - s.values[fixed]
    if rep == "log":
        with np.errstate(divide="ignore"):
            want = np.log(want)
    assert np.array_equal(r.u[fixed], want)
    assert r.converged and r.max_change < 1e-10 and r.representation == rep
    assert np.allclose(r.temperature(), solve(s, "4egsor", representation="temperature").u, atol=1e-9)


def test_unknown_representation_is_refused():
    s = load_scene(SCENES / "fig3a.toml", size=32)
    with pytest.raises(LbbcError, match="representation"):
        solve(s, representation="polar")
    with pytest.raises(LbbcError, match="representation"):
        plan(s, np.zeros(s.shape), representation="polar")


def _walk_valid(scene, cost):
    """Independent percent valid: walk plain descent from every cell in Python."""
    h, w = scene.shape
    ok = total = 0
    labels = label_regions(scene)
    connected = np.isin(labels, np.unique(labels[scene.kind == 2])) & (scene.kind == 0)
    free = scene.kind != 1
    for r0, c0 in np.argwhere(connected):
        r, c = r0, c0
        while scene.kind[r, c] != 2:
            best = None
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr or dc) and 0 <= rr < h and 0 <= cc < w and free[rr, cc] and \
                            (dr == 0 or dc == 0 or (free[r + dr, c] and free[r, c + dc])):
                        if best is None or cost[rr, cc] < cost[best]:
                            best = (rr, cc)
            if best is None or not cost[best] < cost[r, c]:
                break
            r, c = best
        total += 1
        ok += scene.kind[r, c] == 2
    return 100.0 * ok / total


@pytest.mark.parametrize("rep", ["temperature", "log"])
def test_percent_valid_matches_walking_every_cell(rep):
    scene, goals = _goals("rmtst01", 1)
    g = scene.with_goal(goals[0])
    r = solve(g, "4egsor" if rep == "temperature" else "ordered-4eg", representation=rep)
    assert percent_valid(g, r) == pytest.approx(_walk_valid(g, r.descent_key()), abs=1e-9)


@pytest.mark.parametrize("name", MAP_NAMES)
def test_log_field_is_valid_everywhere_on_every_shared_map(name):
    scene, goals = _goals(name, 3)
    labels = label_regions(scene)
    for goal in goals:
        g = scene.with_goal(goal)
        assert percent_valid(g, solve(g, "ordered-4eg", representation="log"), regions=labels) == 100.0


@pytest.mark.parametrize("name", MAP_NAMES)
def test_both_controllers_reach_every_solvable_query_with_the_log_field(name):
    m, s = MAPS[name]
    scene = load_scene(m)
    queries = load_scenarios(s, shape=scene.shape)[:8]
    labels = label_regions(scene)
    for goal in dict.fromkeys(q.goal for q in queries):
        g = scene.with_goal(goal)
        field = solve(g, "ordered-4eg", representation="log")
        starts = [q.start for q in queries if q.goal == goal]
        solvable = [q.optimal_length > 0 or q.start == q.goal for q in queries if q.goal == goal]
        for controller in ("descent", "lbbc"):
            status = plan(g, field, starts=starts, controller=controller, regions=labels).status
            assert all(st == "reached" for st, ok in zip(status, solvable) if ok), (goal, status)
            assert all(st == "unreachable" for st, ok in zip(status, solvable) if not ok)


def test_scenarios_take_the_log_field():
    m, s = MAPS["rmtst01"]
    _, summary = run_scenarios(load_scene(m), s, limit=4, representation="log")
    assert summary["representation"] == "log" and summary["reached_percent"] == 100.0


def test_descent_escapes_fig3b_with_the_log_field():
    s = load_scene(SCENES / "fig3b.toml")
    stuck = plan(s, solve(s, "4egsor", representation="temperature"), controller="descent").status
    freed = plan(s, solve(s, "ordered-4eg", representation="log"), controller="descent").status
    assert "stuck" in stuck and freed == ["reached"] * 3


def test_valid_cli(capsys):
    m, s = MAPS["warehouse"]
    assert main(["valid", str(m), "--scen", str(s), "--limit", "2", "--representation", "log",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["representation"] == "log" and len(data["goals"]) == 2
    assert data["mean_percent_valid"] == 100.0
    assert {"goal", "percent_valid", "iterations", "converged", "seconds"} <= set(data["goals"][0])
