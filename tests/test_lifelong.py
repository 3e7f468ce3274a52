"""Lifelong tasks: robots that take the next goal when they finish one, checked against an
independent conflict check and against the tasks' own cells and order."""

import json

import numpy as np
import pytest
from conftest import MAPS

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, load_scene
from lbbc_taichi.agents import illegal_moves, team_conflicts
from lbbc_taichi.cli import main


@pytest.fixture(scope="module")
def warehouse():
    return load_scene(MAPS["warehouse"][0])


def _draw(scene, n, k, seed=0):
    labels = lt.label_regions(scene)
    region = np.argwhere(labels == np.bincount(labels[labels >= 0]).argmax())
    rng = np.random.default_rng(seed)
    return region[rng.choice(len(region), n, replace=False)], region[rng.choice(len(region), k)]


def test_robots_serve_the_queue_without_a_conflict(warehouse):
    starts, tasks = _draw(warehouse, 20, 200)
    r = lt.plan_lifelong(warehouse, starts, tasks, steps=150)
    assert r.paths.shape == (151, 20, 2) and np.array_equal(r.paths[0], starts)
    assert r.conflicts == 0 == sum(len(v) for v in team_conflicts(r.paths).values())
    assert np.all(np.abs(np.diff(r.paths, axis=0)).max(axis=2) <= 1)       # a cell a step
    assert np.all(warehouse.kind[r.paths[..., 0], r.paths[..., 1]] != lt.WALL)
    assert illegal_moves(warehouse, r.paths) == []     # the windows' joins cut no corner
    assert r.tasks_done > 20 and r.throughput == r.tasks_done / 150
    # every robot has a task at the end (200 queued, fewer done); none older than the run
    assert r.waiting.shape == (20,) and np.all((r.waiting >= 0) & (r.waiting <= 150))
    assert r.longest_wait == max(r.service.max(), r.waiting.max())
    for step, robot, goal in r.finished:                   # each finish is where it says
        assert tuple(r.paths[step, robot]) == goal
    # the queue in order: robot i's first task is tasks[i]; each later one the next unused
    first = {}
    for step, robot, goal in r.finished:
        first.setdefault(robot, goal)
    assert all(first[i] == tuple(tasks[i]) for i in first)
    assert len(r.service) == r.tasks_done and (r.service >= 0).all()


def test_per_robot_queues(warehouse):
    starts, _ = _draw(warehouse, 3, 0, seed=1)
    _, cells = _draw(warehouse, 1, 6, seed=2)
    queues = [cells[:2], cells[2:4], cells[4:]]
    r = lt.plan_lifelong(warehouse, starts, queues, steps=400, window=4)
    done = {}
    for _, robot, goal in r.finished:
        done.setdefault(robot, []).append(goal)
    for i, q in enumerate(queues):
        assert done.get(i, []) == [tuple(c) for c in q][:len(done.get(i, []))]
    assert r.tasks_done == 6 and r.conflicts == 0
    assert illegal_moves(warehouse, r.paths) == []


def test_lifelong_cli_and_bad_input(warehouse, tmp_path, capsys):
    m = str(MAPS["warehouse"][0])
    assert main(["lifelong", m, "--agents", "10", "--random-tasks", "50", "--steps", "60",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["conflicts"] == 0 and out["tasks_done"] == len(out["finished"])
    wall = tuple(int(v) for v in np.argwhere(warehouse.kind == lt.WALL)[0])
    free = tuple(int(v) for v in np.argwhere(warehouse.kind == lt.FREE)[0])
    bad = tmp_path / "tasks.csv"              # a header, a comment, a free cell, then a wall
    bad.write_text(f"row,col\n# the queue\n{free[0]},{free[1]}\n{wall[0]},{wall[1]}\n")
    empty = tmp_path / "empty.csv"
    empty.write_text("row,col\n")
    for argv, match in ((["--tasks", str(bad)], "line 4: "),
                        (["--tasks", str(empty)], "no lines"),
                        (["--random-tasks", "5", "--agents", "100000"], "--agents 100000")):
        base = ["lifelong", m, "--steps", "5"] + (["--agents", "3"] if "--agents" not in argv else [])
        assert main(base + argv) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and match in err, err
    with pytest.raises(LbbcError, match="steps"):
        lt.plan_lifelong(warehouse, [(1, 1)], [(2, 2)], steps=0)


def test_a_search_window_gets_distinct_goals_the_longest_waiting_first():
    from lbbc_taichi.lifelong import _parked

    here = [(0, 0), (0, 1), (0, 2), (0, 3)]
    goals = [(5, 5), (5, 5), (0, 0), (0, 2)]        # 0 and 1 share a goal; 2 heads for 0's cell
    out = _parked(here, goals, waited=[1, 9, 3, 0])
    assert len(set(out)) == 4
    assert out[1] == (5, 5) and out[0] == (0, 0)    # 1 waited longer; 0 stays, so 2 waits too
    assert out[2] == (0, 2) and out[3] == (0, 3)    # 2 on its own cell: 3, heading there, waits


def _rooms():
    """An open 16x16 room, and the same room with a wall down column 8 (a gap at row 14)."""
    room = np.zeros((16, 16), dtype=np.uint8)
    wall = room.copy()
    wall[:, 8] = 1
    wall[14, 8] = 0
    return (lt.Scene(room, room.astype(float), name="open-room"),
            lt.Scene(wall, wall.astype(float), name="walled-room"))


def test_a_planner_or_a_field_of_another_map_is_refused():
    """With the open room's planner, the walled room's robot went through the wall (step 11
    against 26 with its own planner, 0 conflicts reported): every function that takes a
    planner or fields refuses one of other walls in one line."""
    room, walled = _rooms()
    own = lt.plan_lifelong(walled, [(2, 2)], [(2, 13)], steps=60, planner=lt.Planner(walled))
    assert own.tasks_done == 1 and own.finished[0][0] == 26
    assert all(walled.kind[r, c] != lt.WALL for step in own.paths for r, c in step)
    for other in (room, walled.with_radius(0.6)):
        with pytest.raises(LbbcError, match="planner: of another map") as e:
            lt.plan_lifelong(walled, [(2, 2)], [(2, 13)], steps=60, planner=lt.Planner(other))
        assert "\n" not in str(e.value)
    with pytest.raises(LbbcError, match="radius 0.6 cells"):
        lt.plan_lifelong(walled, [(2, 2)], [(2, 13)], steps=60,
                         planner=lt.Planner(walled.with_radius(0.6)))
    field = lt.Planner(room).field((2, 13))
    with pytest.raises(LbbcError, match=r"fields\[0\]: of another map"):
        lt.plan_together(walled, [(2, 2)], [(2, 13)], fields=[field])
    with pytest.raises(LbbcError, match="field: of another map"):
        lt.plan(walled.with_goal((2, 13)), field, starts=[(2, 2)])
    # a goal is no part of a map: the field of the goal's scene is taken for the map's team
    same = lt.solve(walled.with_goal((2, 13)))
    assert lt.plan_together(walled, [(2, 2)], [(2, 13)], fields=[same]).status == ["reached"]


def test_open_tasks_follow_the_queue_and_the_gif_shows_them(warehouse, tmp_path):
    """``open_tasks(t)``: a robot's task from the step it is given to the step it is
    finished, none between (the robot waits on its goal for the next window) or once the
    queue runs dry; the lifelong GIF has one frame a step up to ``--gif-frames``, and no
    more than that cap on a longer run."""
    from PIL import Image

    starts, tasks = _draw(warehouse, 6, 14, seed=3)
    r = lt.plan_lifelong(warehouse, starts, tasks, steps=120, window=8)
    assert [g[2] for g in sorted(r.given, key=lambda g: g[0])][:6] == [tuple(c) for c in tasks[:6]]
    assert len(r.given) == min(14, 6 + r.tasks_done) and r.tasks_done >= 6
    for step, robot, cell in r.finished:
        assert tuple(r.open_tasks(step - 1)[robot]) == cell        # open until it is done
        now = r.open_tasks(step)[robot]
        assert np.isnan(now).all() or tuple(now) != cell          # then not that one
    assert all(tuple(r.open_tasks(0)[i]) == tuple(tasks[i]) for i in range(6))
    for steps, cap, frames in ((40, 300, 41), (120, 50, 50)):
        gif = tmp_path / f"l{steps}.gif"
        assert main(["lifelong", str(MAPS["warehouse"][0]), "--agents", "6", "--steps",
                     str(steps), "--random-tasks", "14", "--gif", str(gif), "--gif-frames",
                     str(cap), "--quiet"]) == 0
        assert Image.open(gif).n_frames == frames


def test_team_gif_gives_each_robot_its_colour_and_its_goal_that_colour(tmp_path):
    """``lbbc team --gif``: the robots (and their goals' squares) in as many colours as
    there are robots, not one red for all."""
    from PIL import Image

    m, s = MAPS["random"]
    gif = tmp_path / "team.gif"
    assert main(["team", str(m), str(s), "--agents", "12", "--gif", str(gif), "--quiet"]) == 0
    im = Image.open(gif)
    im.seek(0)
    hsv = np.asarray(im.convert("RGB").convert("HSV")).reshape(-1, 3).astype(int)
    vivid = hsv[(hsv[:, 1] > 150) & (hsv[:, 2] > 100)]              # saturated pixels
    hues = np.unique(vivid[:, 0] * 12 // 256)                        # 30-degree bins
    assert len(hues) >= 7, hues
