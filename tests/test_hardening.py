"""Bad input gets one line and exit code 2, never a traceback; starts and goals the way robot
users give them; precision, memory and the paths CI would not otherwise take."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import MAPS, ROS_YAML, SCENES

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, load_scene
from lbbc_taichi.agents import turns
from lbbc_taichi.cli import main

FIG3A = str(SCENES / "fig3a.toml")
MAZE = str(MAPS["maze"][0])


@pytest.fixture
def files(tmp_path):
    empty_scen = tmp_path / "empty.scen"
    empty_scen.write_text("version 1\n")
    bad_png = tmp_path / "bad.png"
    bad_png.write_bytes(b"\x89PNG not really")
    lonely = tmp_path / "lonely.yaml"
    lonely.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                      "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    not_npz = tmp_path / "field.npz"
    not_npz.write_text("not a field")
    comp = tmp_path / "comp.npz"
    assert main(["solve", FIG3A, "--size", "32", "--representation", "complement",
                 "--save", str(comp), "--json"]) == 0
    csv = tmp_path / "starts.csv"
    csv.write_text("row,col\n60,100\n5,8\n")
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("60,100\n5;x\n")
    nostarts = tmp_path / "nostarts.toml"
    nostarts.write_text("size = 16\ngoal = [8, 8]\n")
    return {"empty_scen": empty_scen, "bad_png": bad_png, "lonely": lonely, "not_npz": not_npz,
            "comp": comp, "csv": csv, "bad_csv": bad_csv, "nostarts": nostarts, "tmp": tmp_path}


BAD = [
    (["valid", MAZE, "--scen", "{empty_scen}"], "no queries"),
    (["plan", FIG3A, "--seed", "-1"], "--seed"),
    (["plan", FIG3A, "--seed", str(2**64)], "--seed"),
    (["scenarios", *map(str, MAPS["maze"]), "--limit", "-5"], "--limit"),
    (["scenarios", *map(str, MAPS["maze"]), "--limit", "0"], "--limit"),
    (["plan", FIG3A, "--goal", "0", "0"], "wall"),
    (["plan", FIG3A, "--start", "0", "0"], "wall"),
    (["plan", FIG3A, "--start", "500", "3"], "outside"),
    (["plan", FIG3A, "--start", "5.5", "3"], "--start"),
    (["solve", FIG3A, "--size", "0"], "--size"),
    (["solve", FIG3A, "--size", "-3"], "--size"),
    (["solve", FIG3A, "--method", "sor", "--omega", "2.5", "--representation", "temperature"], "omega"),
    (["solve", FIG3A, "--method", "sor", "--omega", "1.7"], "ordered-4eg"),    # not a log method
    (["solve", FIG3A, "--method", "ordered-gs", "--omega", "1.7"], "does not relax"),
    (["solve", FIG3A, "--method", "gs", "--omega", "1.7", "--representation", "temperature"],
     "does not relax"),
    (["solve", FIG3A, "--method", "nosuch"], "method"),
    (["solve", FIG3A, "--representation", "polar"], "--representation"),
    (["solve", "{bad_png}"], "not a readable image"),
    (["solve", "{lonely}"], "does not exist"),
    (["plan", FIG3A, "--max-steps", "-4"], "--max-steps"),
    (["plan", FIG3A, "--max-steps", "0"], "--max-steps"),
    (["run", FIG3A, "--swarm", "-3", "--out", "{tmp}/run-bad"], "--swarm"),
    (["plan", FIG3A, "--size", "32", "--field", "{not_npz}"], "not a saved field"),
    (["plan", FIG3A, "--size", "32", "--field", "{comp}", "--representation", "temperature"],
     "complement field"),
    (["plan", "{nostarts}"], "starts"),
    (["plan", FIG3A, "--starts", "{bad_csv}"], "line 2"),
    (["plan", FIG3A, "--start-xy", "1", "2"], "ROS map"),
    (["plan", str(ROS_YAML), "--goal-xy", "1000", "0"], "outside the map"),
    (["scenarios", *map(str, MAPS["maze"]), "--queries", "9:3"], "--queries"),
    (["scenarios", *map(str, MAPS["maze"]), "--limit", "3", "--sample", "3"], "--sample"),
    (["bench", "--sizes", "4"], "--sizes"),
    (["plan", FIG3A, "--random-starts", str(2**64)], "count"),
    (["scan", FIG3A, "--omegas", "1.9:1.5:0.1"], "--omegas"),
]


@pytest.mark.parametrize("argv, match", BAD, ids=[" ".join(a[:3]) for a, _ in BAD])
def test_bad_input_is_one_line_and_exit_code_2(files, capsys, argv, match):
    argv = [a.format(**files) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err and match in err, err


def test_run_writes_nothing_when_an_argument_is_bad(files, capsys):
    out = files["tmp"] / "run-nothing"
    assert main(["run", FIG3A, "--size", "32", "--start", "0", "0", "--out", str(out)]) == 2
    assert not out.exists()


def test_a_broken_pipe_ends_quietly(tmp_path):
    cmd = (f"{sys.executable} -c 'import sys; from lbbc_taichi.cli import main; "
           f"sys.exit(main())' plan {FIG3A} --json | head -c 50")
    done = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True)
    assert done.returncode == 0 and "Traceback" not in done.stderr and done.stderr == ""


def test_outputs_respect_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        assert main(["solve", FIG3A, "--size", "32", "--save", str(tmp_path / "f.npz"), "--json"]) == 0
    finally:
        os.umask(old)
    assert (tmp_path / "f.npz").stat().st_mode & 0o777 == 0o644


def test_starts_by_cell_file_random_and_metres(files, capsys):
    assert main(["plan", FIG3A, "--start", "60", "100", "--start", "5", "8", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [a["start"] for a in data["agents"]] == [[60, 100], [5, 8]]
    assert main(["plan", FIG3A, "--starts", str(files["csv"]), "--json"]) == 0
    assert [a["start"] for a in json.loads(capsys.readouterr().out)["agents"]] == [[60, 100], [5, 8]]
    assert main(["plan", FIG3A, "--random-starts", "7", "--seed", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["agents"]) == 7 and data["reached"] == 7
    # a ROS map: goal and start in metres, the path back in metres
    ros = load_scene(ROS_YAML)
    free = np.argwhere(ros.kind == 0)
    goal, start = ros.point_of(free[len(free) // 2]), ros.point_of(free[len(free) // 3])
    assert ros.cell_at(*goal) == tuple(free[len(free) // 2])
    assert main(["plan", str(ROS_YAML), "--goal-xy", *map(str, goal), "--start-xy",
                 *map(str, start), "--json"]) == 0
    agent = json.loads(capsys.readouterr().out)["agents"][0]
    assert agent["start_xy"] == pytest.approx(list(start))
    assert len(agent["path_xy"]) == len(agent["path"])
    assert agent["path_xy"][-1] == pytest.approx(list(goal)) or agent["status"] != "reached"


def test_scenario_selection(capsys):
    m, s = map(str, MAPS["rmtst01"])
    every = lt.load_scenarios(s)
    assert main(["scenarios", m, s, "--queries", "10:20", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [q["query"] for q in data["queries"]] == list(range(10, 20))
    assert main(["scenarios", m, s, "--buckets", "5:6", "--json"]) == 0
    qs = json.loads(capsys.readouterr().out)["queries"]
    assert qs and all(every[q["query"]].bucket in (5, 6) for q in qs)
    assert main(["scenarios", m, s, "--sample", "8", "--seed", "4", "--json"]) == 0
    picked = [q["query"] for q in json.loads(capsys.readouterr().out)["queries"]]
    assert len(picked) == 8 and picked != list(range(8)) and picked == sorted(picked)


def test_plan_refuses_paths_past_the_memory_budget():
    s = load_scene(SCENES / "rooms.toml", size=64)
    f = lt.solve(s)
    starts = lt.random_free_cells(s, 200, seed=1)
    with pytest.raises(LbbcError, match="memory"):
        lt.plan(s, f, starts=starts, memory=1000)
    r = lt.plan(s, f, starts=starts, memory=1000, record_paths=False)
    assert r.paths == [] and len(r.status) == 200
    for bad in ({"seed": -1}, {"seed": 2**64}, {"max_steps": 0}, {"starts": [(5.5, 3)]},
                {"params": lt.Params(turn_prob=2.0)}):
        with pytest.raises(LbbcError):
            lt.plan(s, f, **bad)


def test_the_kernels_turns_are_the_paths_turns():
    s = load_scene(SCENES / "fig3b.toml")
    f = lt.solve(s, representation="temperature")
    for controller in lt.CONTROLLERS:
        r = lt.plan(s, f, controller=controller, starts=lt.random_free_cells(s, 20, seed=2))
        assert [turns(p) for p in r.paths] == r.turns.tolist()


def test_float32_complement_agents_and_percent_valid():
    s = load_scene(SCENES / "rooms.toml", size=48)
    ref = lt.solve(s, "4egsor", representation="complement")
    try:
        lt.init("cpu", "f32")
        w = lt.solve(s, "4egsor", representation="complement", tol=1e-5)
        p = lt.solve(s)
        r = lt.plan(s, p, controller="descent")
        valid = lt.percent_valid(s, p)
    finally:
        lt.init("cpu", "f64")
    assert w.converged and not np.isnan(w.u).any() and np.abs(w.u - ref.u).max() < 1e-5
    assert r.status == ["reached"] * len(s.starts) and valid == 100.0


def test_ros_yaml_is_read_by_a_yaml_parser(tmp_path):
    src = ROS_YAML.parent
    (tmp_path / "a #b.pgm").write_bytes((src / "tb3_sandbox.pgm").read_bytes())
    (tmp_path / "m.yaml").write_text('image: "a #b.pgm"   # quoted, with a hash\nresolution: 0.05\n'
                                     "origin:\n  - -10.0\n  - -10.0\n  - 0.0\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    s = load_scene(tmp_path / "m.yaml")
    assert np.array_equal(s.kind, load_scene(ROS_YAML).kind)
    (tmp_path / "bad.yaml").write_text("image: [unclosed\n")
    with pytest.raises(LbbcError, match="line"):
        load_scene(tmp_path / "bad.yaml")


def test_sixteen_bit_images_scale_by_their_format(tmp_path):
    a = np.array([[0, 100, 200, 700]], dtype=">u2")
    (tmp_path / "m.pgm").write_bytes(b"P5\n4 1\n1023\n" + a.tobytes())
    s = load_scene(tmp_path / "m.pgm")
    # 200 of maxval 1023 is dark (50 of 255), though not far below the brightest pixel
    assert s.kind.tolist() == [[1, 1, 1, 0]]


def test_segmented_parallel_loops_give_the_serial_fields(monkeypatch):
    from lbbc_taichi.solvers import kernels
    from lbbc_taichi.solvers.grid import tile

    s = load_scene(SCENES / "rooms.toml", size=96)
    serial = {m: lt.solve(s, m, representation="temperature") for m in ("sor", "4egsor", "jacobi")}
    monkeypatch.setattr(kernels, "SERIAL_CELLS", 0)
    assert kernels.loop_form("cpu", tile(s, 2, 2))[1] > 1
    for m, ref in serial.items():
        r = lt.solve(s, m, representation="temperature")
        assert r.iterations == ref.iterations and np.abs(r.u - ref.u).max() <= 1e-12, m
        assert r.omega == pytest.approx(ref.omega, abs=1e-9)


def test_every_public_name_has_a_docstring():
    import inspect

    for name in lt.__all__:
        obj = getattr(lt, name)
        if callable(obj) and not isinstance(obj, type(lt.FREE)):
            doc = inspect.getdoc(obj) or ""
            # a dataclass without a docstring gets its signature as one: that is no docstring
            assert doc.strip() and not doc.startswith(f"{getattr(obj, '__name__', '')}("), name


def test_random_starts_are_distinct_until_the_map_runs_out():
    s = load_scene(SCENES / "rooms.toml", size=32)
    joined = lt.scene.goal_connected(s)
    few = lt.random_free_cells(s, 50, seed=5)
    assert len({tuple(c) for c in few}) == 50 and joined[few[:, 0], few[:, 1]].all()
    many = lt.random_free_cells(s, 3 * int(joined.sum()), seed=5)
    assert len(many) == 3 * joined.sum() and len({tuple(c) for c in many}) == joined.sum()
    assert np.array_equal(lt.random_free_cells(s, 50, seed=5), few)
    with pytest.raises(LbbcError, match="seed"):
        lt.random_free_cells(s, 5, seed=-1)


def _one_line(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and all(n in err for n in needles), err
    return err


def test_outputs_are_refused_before_any_work(tmp_path, capsys, monkeypatch):
    """A missing folder, a file where a folder must be, a suffix the help does not offer:
    one line naming the option, exit 2, nothing made and nothing planned (the planner is
    replaced by one that fails the test)."""
    import lbbc_taichi.agents.team as team

    def never(*a, **k):
        raise AssertionError("planned before the output was checked")

    monkeypatch.setattr(team, "plan_together", never)
    m, s = MAPS["random"]
    afile = tmp_path / "afile"
    afile.write_text("x")
    missing = tmp_path / "nonexistent" / "dir"
    cases = [
        (["team", str(m), str(s), "--agents", "2", "--gif", str(missing / "x.gif")],
         ("--gif", "no such folder")),
        (["team", str(m), str(s), "--agents", "2", "--gif", str(afile / "x.gif")],
         ("--gif", "is a file")),
        (["team", str(m), str(s), "--agents", "2", "--out", str(missing / "r.txt")],
         ("--out", "no such folder")),
        (["lifelong", str(m), "--agents", "2", "--steps", "5", "--random-tasks", "4", "--gif",
          str(missing / "x.gif")], ("--gif", "no such folder")),
        (["solve", FIG3A, "--size", "32", "--save", str(tmp_path / "field.txt")],
         ("--save", "ending in .npz")),
        (["scene", "show", FIG3A, "--out", str(tmp_path / "x.jpg")],
         ("--out", "ending in .png or .svg")),
        (["prepare", str(m), "--out", str(missing / "p.npz")], ("--out", "no such folder")),
        (["bench", str(m), "--out", str(afile)], ("--out", "is a file")),
        (["run", FIG3A, "--out", str(afile / "sub")], ("--out", "is a file")),
        (["suite", "s.toml", "--out", str(afile)], ("--out", "is a file")),
    ]
    for argv, needles in cases:
        assert main(argv) == 2, argv
        _one_line(capsys, *needles)
    assert not (tmp_path / "nonexistent").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_a_huge_random_task_count_is_one_line(capsys):
    m, _ = MAPS["random"]
    assert main(["lifelong", str(m), "--agents", "2", "--steps", "5",
                 "--random-tasks", "100000000000"]) == 2
    _one_line(capsys, "--random-tasks", "100,000,000,000 tasks need", "GiB", "expected at most")


@pytest.mark.parametrize("body, needles", [
    ("1e9,1e9,2,2\n", ("line 1", "expected 4 integers", "'1e9,1e9,2,2'")),
    ("a,b,c,d\n", ("line 1", "'a,b,c,d' taken for a header, and no lines after it")),
    ("start_row,start_col,goal_row,goal_col\n1,x,2,2\n", ("line 2", "'1,x,2,2'")),
])
def test_csv_lines_that_hold_no_cell_are_named(tmp_path, capsys, body, needles):
    m, _ = MAPS["random"]
    robots = tmp_path / "robots.csv"
    robots.write_text(body)
    assert main(["team", str(m), "--robots", str(robots)]) == 2
    _one_line(capsys, str(robots), *needles)


def test_cell_at_takes_only_finite_numbers():
    scene = load_scene(ROS_YAML)
    x, y = scene.point_of((10, 10))
    assert scene.cell_at(x, y) == (10, 10)
    for bad in ((float("nan"), 1.0), (1.0, float("inf")), ("a", 1.0), (None, 1.0)):
        with pytest.raises(LbbcError, match="x, y: expected"):
            scene.cell_at(*bad)


def test_run_refuses_smooth_on_a_scene_whose_map_changes(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(SCENES / "door.toml"), "--smooth", "--out", str(out)]) == 2
    _one_line(capsys, "smooth", "[[events]]")
    assert not out.exists()


def test_robots_that_share_a_goal_are_told_at_the_start(tmp_path, capsys):
    m, _ = MAPS["random"]
    scene = load_scene(m)
    free = [tuple(int(v) for v in c) for c in np.argwhere(scene.kind == 0)[:3]]
    robots = tmp_path / "robots.csv"
    robots.write_text("".join(f"{a},{b},{free[2][0]},{free[2][1]}\n" for a, b in free[:2]))
    assert main(["team", str(m), "--robots", str(robots), "--max-steps", "50",
                 "--patience", "10", "--incomplete", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"robots 0 and 1 share the goal {list(free[2])}" in err.splitlines()[0], err


def test_plan_text_gives_units_and_the_time_apart(capsys):
    """``lbbc plan``: lengths and clearances in cells on a grid map (metres on a ROS map),
    and the time of the field's solve and of the set-up beside the stepping's, which alone
    was printed before (a 13 s command said "reached in 0.3 s")."""
    assert main(["plan", FIG3A, "--size", "48", "--random-starts", "2"]) == 0
    text = capsys.readouterr().out
    head, *rows = text.strip().splitlines()
    assert "s of stepping (the map and its field" in head and "solved" in head, head
    assert "the plan's set-up" in head
    assert rows and all(" cells, " in r and r.endswith(" cells") for r in rows), rows
    assert main(["plan", str(ROS_YAML), "--random-starts", "1"]) == 2     # no goal: the hint
    _one_line(capsys, "no goal", "--goal-xy X Y in metres")
    ros = load_scene(ROS_YAML)
    free = np.argwhere(ros.kind == 0)
    x, y = ros.point_of(tuple(int(v) for v in free[len(free) // 2]))
    goal = ["--goal-xy", str(x), str(y)]
    assert main(["plan", str(ROS_YAML), "--random-starts", "1", "--json"] + goal) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["field_seconds"] > 0 and data["setup_seconds"] >= 0
    assert main(["plan", str(ROS_YAML), "--random-starts", "1"] + goal) == 0
    row = capsys.readouterr().out.strip().splitlines()[1]
    assert " m: " in row and row.endswith(" m") and "cells" not in row, row


@pytest.mark.parametrize("suffix", [".csv", ".yaml", ".json"])
def test_exported_paths_round_trip_with_the_curves_heading(tmp_path, capsys, suffix):
    """``lbbc plan --export``: on a ROS map the taut curves in metres in the map frame (the
    frame id as given), on a Moving AI map the walks in cells; read back, every waypoint is
    the curve's point and its yaw the heading of the curve's next leg."""
    from lbbc_taichi.export import read_paths

    ros = load_scene(ROS_YAML)
    free = np.argwhere(ros.kind == 0)
    goal = ros.point_of(tuple(int(v) for v in free[len(free) // 2]))
    out = tmp_path / f"paths{suffix}"
    argv = ["plan", str(ROS_YAML), "--random-starts", "2", "--goal-xy", str(goal[0]),
            str(goal[1]), "--smooth", "--shorten", "--export", str(out), "--frame-id", "odom"]
    assert main(argv + ["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    frame, paths = read_paths(out)
    assert frame == "odom" and len(paths) == 2
    for agent, way in zip(data["agents"], paths):
        curve = np.asarray(agent["curve"], dtype=float)
        assert np.allclose(way[:, :2], np.asarray(ros.poses_of(curve))[:, :2], atol=1e-9)
        legs = np.diff(curve, axis=0)                  # (row, col): x along +col, y along -row
        heading = np.arctan2(-legs[:, 0], legs[:, 1]) + ros.meta["origin"][2]
        moved = np.hypot(legs[:, 0], legs[:, 1]) > 1e-9
        assert moved.sum() >= 1
        assert np.allclose(np.angle(np.exp(1j * (way[:-1, 2] - heading)))[moved], 0, atol=2e-6)
    grid = tmp_path / f"walks{suffix}"
    assert main(["plan", MAZE, "--goal", "1", "1", "--random-starts", "2", "--export",
                 str(grid), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    _, walks = read_paths(grid)
    for agent, way in zip(data["agents"], walks):
        cells = np.asarray(agent["path"], dtype=float)
        assert np.array_equal(way[:, 0], cells[:, 1]) and np.array_equal(way[:, 1], cells[:, 0])
    assert main(["plan", MAZE, "--goal", "1", "1", "--export", str(tmp_path / "p.txt")]) == 2
    _one_line(capsys, "--export", "ending in .csv or .yaml or .yml or .json")


def test_teams_and_lifelong_take_a_body(tmp_path, capsys):
    """``--radius-cells`` on ``lbbc team`` and ``lbbc lifelong``: every cell of every plan
    keeps the body's radius from the walls (free in ``Scene.with_radius``); a start the body
    cannot take is one line; ``--radius`` is metres on a ROS map only, and one too large is
    refused in metres."""
    from lbbc_taichi.agents.plan_file import read_plan

    path = tmp_path / "open.toml"
    path.write_text('name = "open"\nsize = 32\nouter_wall = 1\n')
    body = load_scene(path).with_radius(2.5)
    robots = tmp_path / "robots.csv"
    robots.write_text("4,4,27,27\n27,27,4,4\n4,27,27,4\n")
    out = tmp_path / "plan.txt"
    assert main(["team", str(path), "--robots", str(robots), "--radius-cells", "2.5", "--moves",
                 "4", "--out", str(out), "--quiet"]) == 0
    _, _, _, paths, _ = read_plan(out)
    cells = paths.reshape(-1, 2)
    assert (body.kind[cells[:, 0], cells[:, 1]] != lt.WALL).all()
    assert (paths[-1] == [[27, 27], [4, 4], [27, 4]]).all()
    assert main(["lifelong", str(path), "--agents", "3", "--steps", "30", "--random-tasks",
                 "6", "--radius-cells", "2.5", "--json"]) == 0
    capsys.readouterr()
    robots.write_text("1,1,27,27\n")
    assert main(["team", str(path), "--robots", str(robots), "--radius-cells", "2.5"]) == 2
    _one_line(capsys, "closer than 2.5 cells to a wall")
    assert main(["team", str(path), "--robots", str(robots), "--radius", "0.3"]) == 2
    _one_line(capsys, "--radius: metres need a ROS map")
    assert main(["plan", str(ROS_YAML), "--radius", "150", "--random-starts", "1"]) == 2
    _one_line(capsys, "--radius: 150 m leaves no room on the 19.2 x 19.2 m map",
              "expected less than 9.6 m")


def test_robots_and_tasks_in_metres_on_a_ros_map(tmp_path, capsys):
    """``lbbc team --robots-xy`` and ``lbbc lifelong --tasks-xy``: metres in the map frame,
    each the cell that holds it (the same plan as the cells' CSV); a point off the map names
    its line; metres on a grid map are refused in one line."""
    from lbbc_taichi.agents.plan_file import read_plan

    ros = load_scene(ROS_YAML)
    free = np.argwhere(ros.kind == 0)
    pick = [tuple(int(v) for v in free[k]) for k in np.linspace(0, len(free) - 1, 4).astype(int)]
    cells_csv, xy_csv = tmp_path / "cells.csv", tmp_path / "xy.csv"
    cells_csv.write_text(f"{pick[0][0]},{pick[0][1]},{pick[1][0]},{pick[1][1]}\n"
                         f"{pick[2][0]},{pick[2][1]},{pick[3][0]},{pick[3][1]}\n")
    xy = [ros.point_of(c) for c in pick]
    xy_csv.write_text("start_x,start_y,goal_x,goal_y\n"
                      f"{xy[0][0]},{xy[0][1]},{xy[1][0]},{xy[1][1]}\n"
                      f"{xy[2][0]},{xy[2][1]},{xy[3][0]},{xy[3][1]}\n")
    plans = []
    for flag, f in (("--robots", cells_csv), ("--robots-xy", xy_csv)):
        out = tmp_path / f"{flag[2:]}.txt"
        assert main(["team", str(ROS_YAML), flag, str(f), "--out", str(out), "--quiet"]) == 0
        plans.append(read_plan(out)[3])
    assert np.array_equal(*plans)
    tasks = tmp_path / "tasks.csv"
    tasks.write_text("".join(f"{x},{y}\n" for x, y in xy))
    capsys.readouterr()
    assert main(["lifelong", str(ROS_YAML), "--agents", "2", "--steps", "20", "--tasks-xy",
                 str(tasks), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["conflicts"] == 0
    tasks.write_text(f"{xy[0][0]},{xy[0][1]}\n500.0,2.0\n")
    assert main(["lifelong", str(ROS_YAML), "--agents", "2", "--steps", "5", "--tasks-xy",
                 str(tasks)]) == 2
    _one_line(capsys, f"{tasks}: line 2: x, y: (500, 2) m is outside the map")
    assert main(["team", MAZE, "--robots-xy", str(xy_csv)]) == 2
    _one_line(capsys, "metres need a ROS map")


def test_run_tables_and_plan_rows_are_in_metres_on_a_ros_map(tmp_path):
    """``lbbc run`` on a ROS map: its summary's tables give lengths and clearances in metres
    (the cells' times the resolution), a grid map's in cells; ``PlanResult.rows()`` on a ROS
    map carries metres and map-frame starts without being asked."""
    ros = load_scene(ROS_YAML)
    res = float(ros.meta["resolution"])
    free = np.argwhere(ros.kind == 0)
    x, y = ros.point_of(tuple(int(v) for v in free[len(free) // 2]))
    sx, sy = ros.point_of(tuple(int(v) for v in free[len(free) // 3]))
    out = tmp_path / "run"
    assert main(["run", str(ROS_YAML), "--goal-xy", str(x), str(y), "--start-xy", str(sx),
                 str(sy), "--smooth", "--shorten", "--swarm", "0", "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    text = (out / "summary.md").read_text()
    assert summary["resolution"] == res
    assert "| length (m) |" in text and "| clearance (m) |" in text and "(cells)" not in text
    agent = summary["controllers"]["lbbc"]["agents"][0]
    assert agent["length_m"] == pytest.approx(agent["length"] * res, abs=1e-4)
    row = next(r for r in text.splitlines() if r.startswith("| lbbc |"))
    assert f"| {agent['length'] * res:.3f} |" in row, row
    assert "curve length (m)" in text and "taut length (m)" in text
    goal = ros.with_goal(ros.cell_at(x, y))
    plan = lt.plan(goal, lt.solve(goal), starts=[ros.cell_at(sx, sy)], smooth=True)
    (r,) = plan.rows()
    assert r["start_xy"] == [sx, sy] and r["length_m"] == pytest.approx(r["length"] * res, abs=1e-4)
    assert r["smooth_length_m"] == pytest.approx(r["smooth_length"] * res, abs=1e-4)
    grid = tmp_path / "grid"
    assert main(["run", FIG3A, "--size", "32", "--swarm", "0", "--out", str(grid), "--quiet"]) == 0
    assert "| length (cells) |" in (grid / "summary.md").read_text()
    assert "length_m" not in lt.plan(*_fig3a_and_field(), starts=[(20, 5)]).rows()[0]


def _fig3a_and_field():
    scene = load_scene(FIG3A, size=32)
    return scene, lt.solve(scene)


def test_plan_figure_draws_that_plan_in_metres_with_its_body(tmp_path, monkeypatch, capsys):
    """``lbbc plan --figure``: the plan just made, over its field -- each robot's walk,
    streamline and taut curve, the body's outline at each start and its margin -- with
    axes in metres on a ROS map, framed on the goal's region; a bad suffix is refused
    before any work."""
    from matplotlib.patches import Circle

    from lbbc_taichi import plot

    seen, real = [], plot._save
    monkeypatch.setattr(plot, "_save", lambda fig, dest, dpi=110: (seen.append(fig),
                                                                   real(fig, dest, dpi))[1])
    ros = load_scene(ROS_YAML)
    free = np.argwhere(ros.kind == 0)
    x, y = ros.point_of(tuple(int(v) for v in free[len(free) // 2]))
    out = tmp_path / "plan.png"
    assert main(["plan", str(ROS_YAML), "--goal-xy", str(x), str(y), "--random-starts", "3",
                 "--smooth", "--shorten", "--radius", "0.15", "--figure", str(out)]) == 0
    assert f"Figure in {out}" in capsys.readouterr().out and out.read_bytes()[:4] == b"\x89PNG"
    ax = seen[-1].axes[0]
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert sum(isinstance(p, Circle) for p in ax.patches) == 3          # a body a start
    styles = [line.get_linestyle() for line in ax.get_lines() if len(line.get_xdata()) > 1]
    assert styles.count("--") == 3 and styles.count("-") == 3 and styles.count(":") == 3
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "body margin (r 0.15 m)" in labels and "taut" in labels
    c0, c1 = ax.get_xlim()
    assert c1 - c0 < 0.6 * ros.shape[1]               # framed on the region, not the whole map
    bad = tmp_path / "plan.jpg"
    assert main(["plan", str(ROS_YAML), "--goal-xy", str(x), str(y), "--random-starts", "1",
                 "--figure", str(bad)]) == 2
    assert ".png" in capsys.readouterr().err and not bad.exists()


def test_team_and_scenarios_texts_give_their_units(capsys):
    """Every length a text prints carries its unit: ``lbbc scenarios``' lengths and
    clearances in cells, ``lbbc team``'s makespan in steps and its sum of costs in cells on
    the 8-connected model (a wait costs 1), in steps on the 4-connected one."""
    m, s = MAPS["random"]
    assert main(["scenarios", str(m), str(s), "--limit", "2", "--quiet"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[:-1]
    assert rows and all("cells, optimal " in r and r.endswith(" cells") for r in rows), rows
    for moves, unit in (("8", "cells (a wait 1)"), ("4", "steps")):
        assert main(["team", str(m), str(s), "--agents", "3", "--moves", moves, "--quiet"]) == 0
        text = capsys.readouterr().out
        assert " steps, sum of costs " in text and f" {unit} " in text, text
