"""Robots that see each other: the independent conflict check on hand-made paths, zero
conflicts and legal moves on every shared MAPF map, corridors, a lone robot against
``plan``, bad input."""

import json

import numpy as np
import pytest
import taichi as ti
from conftest import LARGE_MAPS, MAPS, bfs_steps

import lbbc_taichi as lt
from lbbc_taichi import WALL, LbbcError, Scene, load_scenarios, load_scene
from lbbc_taichi.agents import illegal_moves, octile_length, team_conflicts
from lbbc_taichi.agents.rules import target
from lbbc_taichi.agents.team_resolve import _direction
from lbbc_taichi.cli import main


def ascii_scene(rows):
    kind = np.array([[WALL if ch == "#" else 0 for ch in row] for row in rows], dtype=np.uint8)
    return Scene(kind, np.where(kind == WALL, 1.0, 0.0), name="ascii")


def synchronous(*robots):
    """``(T+1, n, 2)`` from each robot's list of cells (all of one length)."""
    return np.stack([np.asarray(r) for r in robots], axis=1)


def test_the_checker_finds_hand_made_conflicts_and_nothing_else():
    vertex = synchronous([(0, 0), (0, 1)], [(0, 2), (0, 1)])
    swap = synchronous([(0, 0), (0, 1)], [(0, 1), (0, 0)])
    cross = synchronous([(0, 0), (1, 1)], [(0, 1), (1, 0)])
    assert team_conflicts(vertex) == {"vertex": [(1, 0, 1)], "swap": [], "cross": []}
    assert team_conflicts(swap) == {"vertex": [], "swap": [(0, 0, 1)], "cross": []}
    assert team_conflicts(cross) == {"vertex": [], "swap": [], "cross": [(0, 0, 1)]}
    three = synchronous([(0, 0), (1, 1)], [(2, 2), (1, 1)], [(1, 0), (1, 1)])
    assert len(team_conflicts(three)["vertex"]) == 2
    # following into a cell left in the same step, parallel diagonals, a rotation of three
    fine = [synchronous([(0, 0), (0, 1)], [(0, 1), (0, 2)]),
            synchronous([(0, 0), (1, 1)], [(0, 1), (1, 2)]),
            synchronous([(0, 0), (0, 1)], [(0, 1), (1, 1)], [(1, 1), (0, 0)]),
            synchronous([(3, 3), (3, 3), (3, 4)], [(5, 5), (4, 4), (3, 3)])]
    for paths in fine:
        assert not any(team_conflicts(paths).values()), paths.tolist()


@pytest.mark.parametrize("corner", [(0, 0), (5, 3)])
def test_the_checker_finds_every_crossing_of_a_block(corner):
    r, c = corner
    main = [(r, c), (r + 1, c + 1)]                    # the block's two diagonals
    anti = [(r, c + 1), (r + 1, c)]
    for a in (main, main[::-1]):
        for b in (anti, anti[::-1]):
            for first, second in ((a, b), (b, a)):    # either robot first
                found = team_conflicts(synchronous(first, second))
                assert found == {"vertex": [], "swap": [], "cross": [(0, 0, 1)]}, (first, second)
    # one diagonal move beside an orthogonal one, or two diagonals in neighbouring blocks
    for other in ([(r, c + 1), (r + 1, c + 1)], [(r + 1, c + 1), (r + 2, c + 2)],
                  [(r, c + 2), (r + 1, c + 1)], [(r + 1, c + 2), (r + 2, c + 1)]):
        found = team_conflicts(synchronous(main, other))
        assert not found["cross"], other


def test_the_checker_finds_illegal_moves():
    scene = ascii_scene(["...", ".#.", "..."])
    assert illegal_moves(scene, synchronous([(0, 0), (0, 1), (0, 2)])) == []
    assert illegal_moves(scene, synchronous([(0, 0), (0, 2)])) == [
        (0, 0, "a jump of more than one cell")]
    assert illegal_moves(scene, synchronous([(0, 1), (1, 1)])) == [(1, 0, "on a wall")]
    assert illegal_moves(scene, synchronous([(0, 0), (-1, 0)])) == [(1, 0, "outside the grid")]
    assert illegal_moves(scene, synchronous([(0, 1), (1, 2)])) == [
        (0, 0, "a diagonal that cuts a wall's corner")]


def check_team(scene, r, starts, goals):
    """Everything a TeamResult says, recomputed from its paths."""
    p = r.paths
    n = len(starts)
    assert p.shape == (r.steps + 1, n, 2)
    assert (p[0] == np.asarray(starts)).all()
    assert not any(team_conflicts(p).values())
    assert r.conflicts == {"vertex": 0, "swap": 0, "cross": 0}
    assert illegal_moves(scene, p) == []
    at_goal = (p == np.asarray(goals)[None]).all(axis=2)          # (T+1, n)
    for i in range(n):
        assert (r.status[i] == "reached") == bool(at_goal[-1, i])
        if r.status[i] == "reached":
            a = int(r.arrival[i])
            assert at_goal[a:, i].all() and (a == 0 or not at_goal[a - 1, i])
            steps = np.abs(np.diff(p[:a + 1, i], axis=0)).sum(axis=1)   # 0 wait, 1, 2 diagonal
            assert r.cost[i] == pytest.approx(np.where(steps == 2, np.sqrt(2), 1.0).sum())
        moved = p[:, i][np.r_[True, np.abs(np.diff(p[:, i], axis=0)).sum(axis=1) > 0]]
        assert r.length[i] == pytest.approx(octile_length(moved))          # waits are free
    # the team's figures, recomputed from the paths alone
    home = at_goal[::-1].cumprod(axis=0)[::-1].astype(bool)        # on the goal from t on
    arrive = np.where(home[-1], home.shape[0] - home.sum(axis=0), -1)
    steps = np.abs(np.diff(p, axis=0)).sum(axis=2)                    # (T, n)
    per_step = np.where(steps == 2, np.sqrt(2), 1.0)
    upto = np.where(arrive >= 0, arrive, p.shape[0] - 1)
    assert r.sum_of_costs == pytest.approx(sum(per_step[:upto[i], i].sum() for i in range(n)))
    assert np.array_equal(r.arrival, arrive)
    assert r.success == bool(at_goal[-1].all())
    assert r.makespan == (int(arrive.max()) if at_goal[-1].all() else r.steps)


@pytest.mark.parametrize("name", ["random", "warehouse", "maze"])
def test_a_hundred_robots_on_every_shared_mapf_map(name):
    m, s = MAPS[name]
    scene = load_scene(m)
    team = load_scenarios(s)[:100]
    starts, goals = [q.start for q in team], [q.goal for q in team]
    r = lt.plan_together(scene, starts, goals)
    check_team(scene, r, starts, goals)
    assert r.success                                      # every one of them, on this code
    assert r.sum_of_costs >= sum(q.optimal_length for q in team) - 1e-9


def test_head_on_in_a_corridor_one_backs_into_the_pocket():
    scene = ascii_scene(["#####.####",
                         ".........."])
    starts, goals = [(1, 0), (1, 9)], [(1, 9), (1, 0)]
    r = lt.plan_together(scene, starts, goals)
    check_team(scene, r, starts, goals)
    assert r.success
    assert any(tuple(c) == (0, 5) for c in r.paths[:, :, :].reshape(-1, 2))   # the pocket


def test_a_deadlock_ends_stuck_before_max_steps():
    scene = ascii_scene(["......"])                       # no room to pass
    starts, goals = [(0, 0), (0, 5)], [(0, 5), (0, 0)]
    r = lt.plan_together(scene, starts, goals, max_steps=500, patience=20, complete=False)
    check_team(scene, r, starts, goals)
    assert r.status == ["stuck", "stuck"] and r.steps < 500
    # the search goes on from there and proves that no plan exists
    r = lt.plan_together(scene, starts, goals, max_steps=500, patience=20)
    check_team(scene, r, starts, goals)
    assert r.status == ["unsolvable", "unsolvable"]


def test_one_robot_alone_walks_as_plan_descends():
    m, s = MAPS["random"]
    scene = load_scene(m)
    for q in load_scenarios(s)[:5]:
        field = lt.solve(scene.with_goal(q.goal))
        alone = lt.plan(scene.with_goal(q.goal), field, starts=[q.start], controller="descent")
        r = lt.plan_together(scene, [q.start], [q.goal], fields=[field])
        assert r.status == alone.status == ["reached"]
        a = int(r.arrival[0])
        assert (r.paths[:a + 1, 0] == alone.paths[0]).all()
        assert r.length[0] == pytest.approx(alone.lengths[0])


def test_a_team_already_home_takes_no_step():
    scene = ascii_scene(["...", "...", "..."])
    r = lt.plan_together(scene, [(0, 0), (2, 2)], [(0, 0), (2, 2)])
    assert r.success and r.steps == r.makespan == 0 and r.sum_of_costs == 0
    assert r.paths.shape == (1, 2, 2)


def test_same_seed_same_paths_and_a_shared_goal_and_an_unreachable_one():
    scene = ascii_scene(["....#...",
                         "....#...",
                         "....#..."])
    starts = [(0, 0), (2, 0), (1, 1), (0, 6)]
    goals = [(1, 3), (1, 3), (0, 2), (2, 0)]                 # two share one goal; one is walled off
    a = lt.plan_together(scene, starts, goals, seed=3)
    b = lt.plan_together(scene, starts, goals, seed=3)
    assert (a.paths == b.paths).all() and a.status == b.status
    check_team(scene, a, starts, goals)
    assert a.status[3] == "unreachable" and a.status[2] == "reached"
    assert sorted(a.status[:2]) in (["livelock", "reached"], ["reached", "stuck"])
    # the one not home: still (stuck) or moving (livelock) over the last patience = H + W steps
    k = a.status.index("reached") ^ 1
    window = {tuple(c) for c in a.paths[-(3 + 8) - 1:, k]}
    assert (len(window) > 1) == (a.status[k] == "livelock")


@pytest.mark.parametrize("starts, goals, match", [
    ([(0, 0), (0, 0)], [(0, 1), (0, 2)], r"starts\[1\]: \[0, 0\] repeats starts\[0\]"),
    ([(1, 1)], [(0, 1)], r"starts\[0\]: \[1, 1\] is on a wall"),
    ([(0, 0)], [(1, 1)], r"goals\[0\]: \[1, 1\] is on a wall"),
    ([(0, 0), (0, 1)], [(0, 2)], r"goals: expected one per start \(2\), got 1"),
    ([(0, 0)] * 9, [(0, 1)] * 9, r"9 robots on 8 free cells; expected at most 8"),
    ([(0, 9)], [(0, 1)], r"starts\[0\]: \[0, 9\] is outside the 3x3 grid"),
    ([], [], r"starts: none given"),
])
def test_bad_teams_are_one_line_errors(starts, goals, match):
    scene = ascii_scene(["...", ".#.", "..."])
    with pytest.raises(LbbcError, match=match) as e:
        lt.plan_together(scene, starts, goals)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("option, match", [
    ({"controller": "astar"}, "unknown controller"), ({"seed": -1}, "seed"),
    ({"max_steps": 0}, "max_steps"), ({"patience": 0}, "patience"),
    ({"memory": 10}, "more than memory"), ({"fields": []}, "one per robot"),
    ({"omega": 3.0}, "omega"), ({"fields": [None], "tol": 1e-3}, "beside fields="),
    ({"priorities": [-1]}, "priorities"), ({"priorities": [1, 2]}, "one per robot"),
])
def test_bad_options_are_one_line_errors(option, match):
    scene = ascii_scene(["...", "...", "..."])
    with pytest.raises(LbbcError, match=match) as e:
        lt.plan_together(scene, [(0, 0)], [(2, 2)], **option)
    assert "\n" not in str(e.value)


def test_cli_team_json_gif_and_bad_input(tmp_path, capsys):
    m, s = MAPS["random"]
    gif = tmp_path / "team.gif"
    assert main(["team", str(m), str(s), "--agents", "20", "--json", "--gif", str(gif)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["robots"] == 20 and out["summary"]["conflicts"]["vertex"] == 0
    assert out["summary"]["lower_bound"] == pytest.approx(
        sum(q.optimal_length for q in load_scenarios(s)[:20]))
    assert gif.read_bytes()[:3] == b"GIF"
    other = MAPS["warehouse"][1]
    for argv, match in [(["--agents", "100000"], "expected at most"),
                        (["--agents", "0"], "expected an integer >= 1"),
                        (["--agents", "5", "--gif", str(tmp_path / "x.png")], "ending in .gif"),
                        (["--agents", "5", "--max-steps", "-4"], "expected an integer >= 1")]:
        assert main(["team", str(m), str(s), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and match in err, err
    assert main(["team", str(m), str(other), "--agents", "5"]) == 2
    assert "expected 32x32" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_cli_team_robots_file_errors_name_the_line(tmp_path, capsys):
    m, _ = MAPS["random"]
    scene = load_scene(m)
    free = [tuple(int(v) for v in c) for c in np.argwhere(scene.kind != WALL)[:3]]
    wall = tuple(int(v) for v in np.argwhere(scene.kind == WALL)[0])
    cases = {"wall.csv": (f"# robots\n{free[0][0]},{free[0][1]},{free[1][0]},{free[1][1]}\n"
                          f"{free[2][0]},{free[2][1]},{wall[0]},{wall[1]}\n", "line 3: the goal"),
             "twice.csv": (f"start_row,start_col,goal_row,goal_col\n"
                           f"{free[0][0]},{free[0][1]},{free[1][0]},{free[1][1]}\n\n"
                           f"{free[0][0]},{free[0][1]},{free[2][0]},{free[2][1]}\n",
                           "line 4: the start")}
    for name, (text, match) in cases.items():
        (tmp_path / name).write_text(text)
        assert main(["team", str(m), "--robots", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and match in err, err


def _busy_team(n, seed=1):
    """``n`` robots on distinct random cells of random512-20-0 for 64 shared goals."""
    scene = load_scene(LARGE_MAPS["random512"][0])
    cells = np.unique(np.asarray(lt.random_free_cells(scene, 2 * n, seed=seed)), axis=0)
    np.random.default_rng(seed).shuffle(cells)
    return scene, cells[:n], cells[n:n + 64][np.arange(n) % 64]


def test_robots_that_contend_with_none_move_in_parallel_as_the_serial_resolution_moves_them(
        monkeypatch):
    """The parallel pass first (``UNCONTENDED_FIRST``): every plan is the serial
    resolution's, step for step -- 20,000 robots on a 512^2 map, and LaCAM's search on a
    32^2 map at 29 % density -- and the share in contention is measured."""
    from lbbc_taichi.agents import team_resolve

    scene, starts, goals = _busy_team(20_000)
    small = load_scene(MAPS["random"][0])
    cells = np.asarray(lt.random_free_cells(small, 400, seed=8))
    for case in ((scene, starts, goals, dict(max_steps=40, patience=40, complete=False)),
                 (small, cells[:240], cells[160:400], dict(max_steps=200, complete=True))):
        plans = {}
        for flag in (False, True):
            monkeypatch.setattr(team_resolve, "UNCONTENDED_FIRST", flag)
            plans[flag] = lt.plan_together(*case[:3], **case[3], memory=2 << 30)
        assert np.array_equal(plans[True].paths, plans[False].paths)
        assert plans[True].total_conflicts == 0 and 0.0 < plans[True].contended < 1.0
        assert np.isnan(plans[False].contended) and plans[False].summary()["contended"] is None


@ti.kernel
def _directions(w: ti.i32, out: ti.types.ndarray()):
    for d in range(8):
        a = 5 * w + 5
        out[d] = _direction(a, target(a, d, w), w)


def test_the_direction_of_a_step_inverts_the_move_tables():
    out = np.zeros(8, dtype=np.int32)
    _directions(17, out)
    assert out.tolist() == list(range(8))


def test_the_checker_knows_which_model_a_plan_is_on():
    """Vertex, swap and follow cases on both models; a diagonal step is a move of the
    8-connected model only."""
    open_ = ascii_scene(["....", "....", "...."])
    follow = synchronous([(0, 0), (0, 1)], [(0, 1), (0, 2)])
    vertex = synchronous([(0, 0), (0, 1)], [(0, 2), (0, 1)])
    swap = synchronous([(0, 0), (0, 1)], [(0, 1), (0, 0)])
    diagonal = synchronous([(0, 0), (1, 1)])
    for moves in (4, 8):
        assert illegal_moves(open_, follow, moves) == [] and not any(team_conflicts(follow).values())
        assert team_conflicts(vertex)["vertex"] == [(1, 0, 1)]
        assert team_conflicts(swap)["swap"] == [(0, 0, 1)]
    assert illegal_moves(open_, diagonal, 8) == []
    assert illegal_moves(open_, diagonal, 4) == [(0, 0, "a diagonal step on the 4-connected model")]
    with pytest.raises(LbbcError, match="moves: expected 4"):
        illegal_moves(open_, follow, 6)


def test_the_lower_bound_is_each_models_own():
    """``moves=4``: the sum of 4-connected BFS distances; 8: of the .scen's octile optima."""
    m, s = MAPS["random"]
    scene = load_scene(m)
    team = lt.load_scenarios(s)[:40]
    starts, goals = [q.start for q in team], [q.goal for q in team]
    four = lt.plan_together(scene, starts, goals, moves=4)
    assert four.lower_bound == sum(bfs_steps(scene, a, b) for a, b in zip(starts, goals))
    assert four.success and four.sum_of_costs >= four.lower_bound
    eight = lt.plan_together(scene, starts, goals)
    assert eight.lower_bound == pytest.approx(sum(q.optimal_length for q in team), rel=1e-6)


def test_moves_on_the_team_and_lifelong_clis(capsys):
    m, s = MAPS["random"]
    assert main(["team", str(m), str(s), "--agents", "20", "--moves", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["summary"]
    assert out["moves"] == 4 and out["success"] and out["lower_bound"] > 0
    assert main(["lifelong", str(m), "--agents", "8", "--random-tasks", "30", "--steps", "40",
                 "--moves", "4", "--json"]) == 0
    capsys.readouterr()
    for args in (["team", str(m), str(s), "--agents", "5"], ["lifelong", str(m), "--agents", "3",
                                                             "--random-tasks", "5", "--steps", "5"]):
        assert main(args + ["--moves", "6"]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "moves: expected 4" in err


def test_a_team_plan_round_trips_through_the_mapf_result_format(tmp_path, capsys):
    """``lbbc team --out`` writes LaCAM's format; ``lbbc check-plan`` reads it back, checks
    it and gives the same figures, on both models."""
    m, s = MAPS["random"]
    for moves in (4, 8):
        out = tmp_path / f"result-{moves}.txt"
        assert main(["team", str(m), str(s), "--agents", "30", "--moves", str(moves), "--out",
                     str(out), "--json"]) == 0
        said = json.loads(capsys.readouterr().out)["summary"]
        text = out.read_text()
        assert text.startswith("agents=30\nmap_file=random-32-32-20.map\n") and "solution=" in text
        assert main(["check-plan", str(m), str(out), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        assert got["moves"] == moves and got["solved"] == said["success"]
        assert got["soc"] == pytest.approx(said["sum_of_costs"])
        assert got["makespan"] == said["makespan"]
        assert got["soc_lb"] == pytest.approx(said["lower_bound"], rel=1e-6)


def _result(steps, starts=None, goals=None, **header):
    """A hand-written result file: ``steps`` as lists of ``(x, y)``."""
    def cells(c):
        return "".join(f"({x},{y})," for x, y in c)
    head = {"agents": len(steps[0]), "map_file": "ascii.map", "solver": "by-hand",
            "solved": 1, "soc": 4, "soc_lb": 4, "makespan": 2, "comp_time": 0} | header
    lines = [f"{k}={v}" for k, v in head.items()]
    lines += [f"starts={cells(starts or steps[0])}", f"goals={cells(goals or steps[-1])}",
              "solution="] + [f"{t}:{cells(c)}" for t, c in enumerate(steps)]
    return "\n".join(lines) + "\n"


# robot 0 right twice, robot 1 up then left: 4 steps in all, as the lower bound
GOOD = [[(0, 0), (2, 2)], [(1, 0), (2, 1)], [(2, 0), (1, 1)]]


@pytest.mark.parametrize("text, why", [
    (_result(GOOD), None),
    (_result([[(0, 0), (2, 2)], [(1, 0), (2, 1)], [(2, 0), (2, 0)]], goals=[(2, 0), (1, 1)]),
     "line 14: step 2: robots 0 and 1: a vertex conflict"),
    (_result([[(1, 0), (2, 0)], [(2, 0), (1, 0)]], soc=2, soc_lb=2, makespan=1),
     "line 12: step 0: robots 0 and 1: a swap conflict"),
    (_result([[(0, 0), (2, 2)], [(1, 0), (3, 1)], [(2, 0), (3, 1)]]),
     "line 13: steps 0 to 1: robot 1: a diagonal step on the 4-connected model"),
    (_result([[(0, 0), (2, 2)], [(0, 1), (2, 1)], [(0, 0), (1, 1)]]),
     "line 13: step 1: robot 0: on a wall"),
    (_result([[(0, 0), (2, 2)], [(2, 0), (2, 1)], [(2, 0), (1, 1)]]),
     "line 13: steps 0 to 1: robot 0: a jump of more than one cell"),
    (_result(GOOD).replace("1:(1,0),(2,1),", "1:(1,0),"), "line 13: 1 robots at step 1; expected 2"),
    (_result(GOOD, starts=[(3, 3), (2, 2)]), "line 12: step 0: robot 0 at (0,0), not its start (3,3)"),
    (_result(GOOD, goals=[(3, 3), (1, 1)]), "robot 0 is not on its goal, and the file says solved=1"),
    (_result(GOOD, soc=3), "soc=3, but the plan's is 4"),
    (_result(GOOD, map_file="other.map"), "a plan of 'other.map'; expected one of"),
    (_result([[(0, 0), (2, 2)], [(0, 9), (2, 1)], [(2, 0), (1, 1)]]),
     "line 13: step 1: robot 0: outside the grid"),
])
def test_check_plan_finds_each_kind_of_violation_in_a_hand_written_file(tmp_path, capsys,
                                                                          text, why):
    rows = ["....", "#...", "....", "...."]
    path = tmp_path / "ascii.map"
    path.write_text("type octile\nheight 4\nwidth 4\nmap\n" + "\n".join(
        r.replace("#", "@") for r in rows) + "\n")
    result = tmp_path / "result.txt"
    result.write_text(text)
    code = main(["check-plan", str(path), str(result)])
    out, err = capsys.readouterr()
    if why is None:
        assert code == 0 and "a valid plan of 2 robots" in out and "sum of costs 4" in out, err
    else:
        assert code == 2 and "\n" not in err.strip() and why in err, err
