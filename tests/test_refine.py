"""Refinement of a team's plan (plan_together(refine=True), :mod:`lbbc_taichi.agents.refine`):
checked against scipy's Dijkstra on the map's own move graph and by the independent conflict
checker; the cost never rises."""

import numpy as np
import pytest
from conftest import MAPS
from test_team import ascii_scene, check_team

import lbbc_taichi as lt
from lbbc_taichi import WALL
from lbbc_taichi.agents import refine as rf
from lbbc_taichi.agents.behaviours import legal_moves
from lbbc_taichi.agents.conflicts import illegal_moves


def _moves(scene):
    import taichi as ti

    kind = ti.ndarray(ti.u8, shape=scene.shape)
    kind.from_numpy(scene.kind)
    out = ti.ndarray(ti.u8, shape=scene.shape)
    legal_moves(kind, out)
    return out.to_numpy().ravel()


def _dijkstra(scene, start):
    """Octile costs from ``start`` over 8-neighbour steps that enter no wall and cut no
    corner, by scipy (the graph built here in numpy, not from the team's move bits)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    h, w = scene.shape
    free = np.pad(scene.kind != WALL, 1)
    rows, cols, vals = [], [], []
    r, c = np.nonzero(free[1:-1, 1:-1])
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if (dr, dc) == (0, 0):
                continue
            ok = free[r + 1 + dr, c + 1 + dc]
            if dr and dc:
                ok &= free[r + 1 + dr, c + 1] & free[r + 1, c + 1 + dc]
            rows.append((r * w + c)[ok])
            cols.append(((r + dr) * w + c + dc)[ok])
            vals.append(np.full(ok.sum(), np.sqrt(2.0) if dr and dc else 1.0))
    g = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(h * w, h * w))
    return dijkstra(g, indices=start[0] * w + start[1])


def test_a_lone_robot_gets_the_shortest_path_of_its_map():
    """Alone on a real map, the space-time search's cheapest arrival is Dijkstra's distance."""
    scene = lt.load_scene(MAPS["random"][0])
    h, w = scene.shape
    moves = _moves(scene)
    queries = lt.load_scenarios(MAPS["random"][1])[:12]
    for q in queries:
        start, goal = np.asarray(q.start), np.asarray(q.goal)
        exact = _dijkstra(scene, start)[goal[0] * w + goal[1]]
        paths = np.full((1, 1), start[0] * w + start[1], dtype=np.int64)
        plan = rf._Plan(paths, np.array([goal[0] * w + goal[1]]), h, w, 4 * (h + w))
        plan.take(0)
        buffers = (np.empty((2, h * w)), np.empty(len(plan.t)), np.empty(plan.occ.shape, np.int8))
        togo = rf.cost_to_go(rf.move_graph(moves, w), [goal[0] * w + goal[1]])[0]
        path, cost = rf._replan(plan, 0, paths[0, 0], moves, togo, 4.0 * (h + w), buffers)
        assert cost == pytest.approx(exact, abs=1e-9)
        assert cost == pytest.approx(q.optimal_length, abs=1e-6)
        cells = np.stack([path // w, path % w], axis=-1)[:, None]
        assert rf.plan_costs(path[:, None], np.array([goal[0] * w + goal[1]]), w)[1][0] == \
            pytest.approx(cost)
        assert illegal_moves(scene, cells) == []


@pytest.mark.parametrize("case, n", [("random", 60), ("warehouse", 40)])
def test_refinement_lowers_the_cost_and_keeps_the_plan_legal(case, n):
    scene = lt.load_scene(MAPS[case][0])
    team = lt.load_scenarios(MAPS[case][1])[:n]
    starts, goals = [q.start for q in team], [q.goal for q in team]
    plain = lt.plan_together(scene, starts, goals)
    r = lt.plan_together(scene, starts, goals, refine=True, time_limit=3.0)
    check_team(scene, r, starts, goals)
    assert r.success
    costs = [c for _, c in r.refinement]
    assert costs[0] == pytest.approx(plain.sum_of_costs)
    assert all(b < a for a, b in zip(costs, costs[1:]))            # never up, each a gain
    assert r.sum_of_costs == pytest.approx(costs[-1])
    assert r.sum_of_costs < plain.sum_of_costs
    assert r.sum_of_costs >= sum(q.optimal_length for q in team) - 1e-6


def test_two_robots_in_an_open_room_end_on_their_bounds():
    """Two robots whose straight rows do not meet: refined, each takes its 5 straight steps
    (PIBT's descent of the field takes a diagonal detour: 10.83)."""
    scene = ascii_scene(["......", "......", "......"])
    starts, goals = [(0, 0), (2, 0)], [(0, 5), (2, 5)]
    r = lt.plan_together(scene, starts, goals, refine=True, time_limit=2.0)
    check_team(scene, r, starts, goals)
    assert r.sum_of_costs == pytest.approx(10.0) and r.refinement[-1][1] == pytest.approx(10.0)
    assert r.refinement[0][1] > 10.0


def test_the_cli_refines_and_reports_the_cost_it_came_from(capsys):
    import json

    from lbbc_taichi.cli import main

    m, s = MAPS["random"]
    assert main(["team", str(m), str(s), "--agents", "30", "--refine", "--time-limit", "1",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)["summary"]
    steps = [c for _, c in data["refinement"]]
    assert data["success"] and data["conflicts"] == {"vertex": 0, "swap": 0, "cross": 0}
    assert data["sum_of_costs"] == pytest.approx(steps[-1]) and steps == sorted(steps, reverse=True)
    assert main(["team", str(m), str(s), "--agents", "3", "--refine", "--time-limit", "-1"]) == 2
    assert "time_limit" in capsys.readouterr().err


def test_a_refinement_that_does_not_fit_in_memory_says_so_and_keeps_the_plan():
    scene = lt.load_scene(MAPS["random"][0])
    team = lt.load_scenarios(MAPS["random"][1])[:30]
    starts, goals = [q.start for q in team], [q.goal for q in team]
    plain = lt.plan_together(scene, starts, goals)
    with pytest.warns(RuntimeWarning, match="refine: .* MiB, more than"):
        r = lt.plan_together(scene, starts, goals, refine=True, memory=600_000)
    assert r.refinement == () and r.sum_of_costs == plain.sum_of_costs
    assert np.array_equal(r.paths, plain.paths)
