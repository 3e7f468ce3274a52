"""lbbc suite on a LocalCluster of two worker processes: the rows of lbbc scenarios, resumed
runs, a worker killed mid-suite, bad suite files."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import MAPS

import lbbc_taichi as lt
import lbbc_taichi.suite
from lbbc_taichi import load_scene
from lbbc_taichi.cli import main
from lbbc_taichi.suite import read_rows, read_suite, run_suite, tasks_of

pytest.importorskip("dask.distributed")
KEYS = ("status", "length", "ratio", "turns", "clearance", "steps", "start", "goal", "optimal")


def _suite(tmp_path, body="", maps=(("rmtst01", 24), ("random", 20)), batch=8):
    text = f"batch = {batch}\n"
    for name, limit in maps:
        m, s = MAPS[name]
        text += f'[[maps]]\nmap = "{m}"\nscen = "{s}"\nlimit = {limit}\n'
    path = tmp_path / "suite.toml"
    path.write_text(text + body)
    return path


def test_suite_rows_equal_lbbc_scenarios(tmp_path):
    path = _suite(tmp_path, '[cases]\ncontrollers = ["lbbc", "descent"]\n')
    out = tmp_path / "out"
    summary = run_suite(path, workers=2, out=out)
    maps, cases, batch, _ = read_suite(path)
    rows = read_rows(out, tasks_of(maps, cases, batch))
    assert summary["rows"] == len(rows) == 2 * (24 + 20)
    for name, limit in (("rmtst01", 24), ("random", 20)):
        m, s = MAPS[name]
        for controller in ("lbbc", "descent"):
            expected, _ = lt.run_scenarios(load_scene(m), s, limit=limit, controller=controller)
            got = sorted((r for r in rows if r["map"] == m.name and r["controller"] == controller),
                         key=lambda r: r["query"])
            assert [r["query"] for r in got] == [e["query"] for e in expected] == list(range(limit))
            for g, e in zip(got, expected):
                assert {k: g[k] for k in KEYS} == {k: e[k] for k in KEYS}, (name, controller, g["query"])
    assert (out / "summary.md").is_file() and (out / "ratios.png").stat().st_size > 1000
    data = json.loads((out / "summary.json").read_text())
    assert {e["controller"] for e in data["cases"]} == {"lbbc", "descent"}
    assert all({"reached_percent", "median_ratio", "p90_ratio", "queries_per_second",
                "unreachable_reported"} <= set(e) for e in data["cases"])


def test_suite_curve_cases_equal_lbbc_scenarios_smooth(tmp_path):
    path = _suite(tmp_path, '[cases]\npaths = ["grid", "smooth", "taut"]\n',
                  maps=(("rmtst01", 10),))
    out = tmp_path / "out"
    summary = run_suite(path, workers=1, out=out)
    maps, cases, batch, _ = read_suite(path)
    rows = read_rows(out, tasks_of(maps, cases, batch))
    assert summary["rows"] == len(rows) == 30
    m, s = MAPS["rmtst01"]
    for paths, shorten in (("smooth", False), ("taut", True)):
        expected, totals = lt.run_scenarios(load_scene(m), s, limit=10, smooth=True,
                                            shorten=shorten)
        got = [r for r in rows if r["paths"] == paths]
        for g, e in zip(got, expected):
            assert g["smooth_status"] == e["smooth_status"]
            assert g["smooth_length"] == pytest.approx(e["smooth_length"], rel=1e-12)
            assert g["smooth_ratio"] == e["smooth_ratio"]
        entry = next(e for e in summary["cases"] if e["paths"] == paths)
        assert entry["smooth_median_ratio"] == pytest.approx(totals["smooth_median_ratio"])
    grid = [r for r in rows if r["paths"] == "grid"]
    assert all("smooth_length" not in r for r in grid)
    taut = {r["query"]: r["smooth_length"] for r in rows if r["paths"] == "taut"}
    assert all(taut[r["query"]] <= r["smooth_length"] + 1e-9 for r in rows if r["paths"] == "smooth")
    assert "| taut |" in (out / "summary.md").read_text()


def test_a_rerun_skips_finished_tasks(tmp_path):
    path = _suite(tmp_path)
    out = tmp_path / "out"
    run_suite(path, workers=2, out=out)
    def untimed(folder):                          # every row, less what a clock decides
        return {f.name: [{k: v for k, v in json.loads(ln).items() if "seconds" not in k}
                         for ln in f.read_text().splitlines()] for f in sorted(folder.glob("*.jsonl"))}

    files = sorted((out / "rows").glob("*.jsonl"))
    before = untimed(out / "rows")
    files[1].unlink()
    seen = []
    run_suite(path, workers=2, out=out, progress=lambda event, info: seen.append((event, info)))
    plan = next(info for event, info in seen if event == "plan")
    assert plan["to_run"] == 1 and plan["tasks"] == len(files)
    assert untimed(out / "rows") == before
    seen.clear()
    run_suite(path, workers=2, out=out, progress=lambda event, info: seen.append((event, info)))
    assert next(info for event, info in seen if event == "plan")["to_run"] == 0
    assert not [e for e, _ in seen if e == "cluster"]          # nothing to run: no cluster


def test_a_change_of_the_code_reruns_every_task_and_keeps_the_old_rows_apart(tmp_path,
                                                                              monkeypatch):
    """A task's digest holds the package source's (:func:`.provenance.code_digest`): rows
    that other code wrote are never taken for this code's, however the version reads."""
    import lbbc_taichi.suite as suite

    path = _suite(tmp_path, maps=(("rmtst01", 8),))
    out = tmp_path / "out"
    run_suite(path, workers=1, out=out)
    old = sorted(p.name for p in (out / "rows").glob("*.jsonl"))
    # the workers are this process's code; only the digest the rows are filed under changes
    monkeypatch.setattr(suite, "code_digest", lambda: "0123456789abcdef")
    monkeypatch.setattr(suite, "_check_workers", lambda client: None)
    seen = []
    summary = run_suite(path, workers=1, out=out, progress=lambda e, i: seen.append((e, i)))
    plan = next(i for e, i in seen if e == "plan")
    assert plan["to_run"] == plan["tasks"] == len(old)
    assert summary["stale_files"] == len(old) and summary["rows"] == 8
    assert set(old) < {p.name for p in (out / "rows").glob("*.jsonl")}


def test_a_changed_suite_reruns_what_changed_and_never_reads_old_rows(tmp_path):
    out = tmp_path / "out"
    m, s = MAPS["rmtst01"]
    path = tmp_path / "suite.toml"

    def run(queries, seed=0):
        path.write_text(f'batch = 4\nseed = {seed}\n[[maps]]\nmap = "{m}"\nscen = "{s}"\n'
                        f"queries = [{queries[0]}, {queries[1]}]\n")
        seen = []
        summary = run_suite(path, workers=1, out=out, progress=lambda e, i: seen.append((e, i)))
        maps, cases, batch, seed = read_suite(path)
        rows = read_rows(out, tasks_of(maps, cases, batch, seed))
        return summary, rows, next(i for e, i in seen if e == "plan")

    _, rows, plan = run((0, 6))
    assert sorted(r["query"] for r in rows) == list(range(6))
    summary, rows, plan = run((6, 12))                   # same folder, another selection
    assert plan["to_run"] == plan["tasks"] and summary["stale_files"] > 0
    assert sorted(r["query"] for r in rows) == list(range(6, 12))
    assert summary["rows"] == 6
    _, _, plan = run((6, 12), seed=3)                    # another seed: every task again
    assert plan["to_run"] == plan["tasks"]
    # a rows file whose contents do not check (an edited query) is run again, not read
    f = max((out / "rows").glob("*.jsonl"), key=lambda p: p.stat().st_mtime)
    lines = f.read_text().splitlines()
    row = json.loads(lines[1])
    lines[1] = json.dumps(row | {"query": row["query"] + 100})
    f.write_text("\n".join(lines) + "\n")
    _, rows, plan = run((6, 12), seed=3)
    assert plan["to_run"] == 1 and sorted(r["query"] for r in rows) == list(range(6, 12))


def _worker_pids(scheduler_file):
    from dask.distributed import Client

    with Client(scheduler_file=str(scheduler_file), timeout="30s") as client:
        return sorted(client.run(os.getpid).values())


def test_a_worker_killed_mid_suite_still_gives_every_row_once(tmp_path):
    """A cluster started the usual way (``dask scheduler`` and ``dask worker`` in child
    processes); one worker process is killed once three tasks have written their rows."""
    path = _suite(tmp_path, maps=(("rmtst01", 60), ("random", 40)), batch=1)
    out, info = tmp_path / "out", tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_{}"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen(dask[:2] + [dask[2].format("scheduler"), "--port", "0",
                                          "--dashboard-address", ":0",
                                          "--scheduler-file", str(info)], **quiet)]
    try:
        deadline = time.monotonic() + 120
        while not info.exists():
            assert time.monotonic() < deadline, "dask scheduler did not start"
            time.sleep(0.1)
        procs.append(subprocess.Popen(dask[:2] + [dask[2].format("worker"), "--nworkers", "2",
                                                  "--nthreads", "1", "--scheduler-file",
                                                  str(info)], **quiet))
        pids = _worker_pids(info)
        while len(pids) < 2:
            assert time.monotonic() < deadline, "dask workers did not start"
            time.sleep(0.2)
            pids = _worker_pids(info)
        address = json.loads(info.read_text())["address"]

        def kill_one():
            while not (out / "rows").is_dir() or len(list((out / "rows").glob("*"))) < 3:
                if time.monotonic() > deadline + 600:
                    return
                time.sleep(0.05)
            os.kill(pids[0], signal.SIGKILL)

        killer = threading.Thread(target=kill_one, daemon=True)
        killer.start()
        summary = run_suite(path, scheduler=address, out=out)
        killer.join(timeout=60)
        assert pids[0] not in _worker_pids(info)            # it did die (and was replaced)
    finally:
        for proc in procs[::-1]:
            proc.terminate()
            proc.wait(timeout=30)
    maps, cases, batch, _ = read_suite(path)
    rows = read_rows(out, tasks_of(maps, cases, batch))
    keys = [(r["map"], r["query"], r["controller"]) for r in rows]
    assert len(keys) == len(set(keys)) == 100 == summary["rows"]


@pytest.mark.parametrize("body, match", [
    ("[cases]\ncolour = ['red']\n", "cases.colour: unknown key"),
    ("bogus = 1\n", "bogus: unknown key"),
    ("[cases]\ncontrollers = ['astar']\n", "unknown controller"),
    ("[cases]\nrepresentations = []\n", "non-empty list"),
    ("[cases]\npaths = ['spline']\n", "cases.paths: unknown paths 'spline'"),
    ("[cases]\nmoves = [6]\n", "cases.moves: expected 4"),
])
def test_bad_suite_files_are_one_line_and_exit_2(tmp_path, capsys, body, match):
    assert main(["suite", str(_suite(tmp_path, body)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and match in err, err


def test_bad_maps_scheduler_and_workers(tmp_path, capsys, monkeypatch):
    m, s = MAPS["random"]
    other = MAPS["rmtst01"][1]
    cases = {
        f'[[maps]]\nmap = "nosuch.map"\nscen = "{s}"\n': "does not exist",
        f'[[maps]]\nmap = "{m}"\nscen = "{other}"\n': "expected 'random-32-32-20.map'",
        f'[[maps]]\nmap = "{m}"\nscen = "{s}"\nqueries = [5000, 6000]\n': "selection is empty",
        f'[[maps]]\nmap = "{m}"\nscen = "{s}"\nlimit = 5\nsurprise = 1\n': "maps[0].surprise",
        "batch = 0\n": "batch",
    }
    for body, match in cases.items():
        path = tmp_path / "s.toml"
        path.write_text(body)
        assert main(["suite", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and match in err, (body, err)
    good = _suite(tmp_path, maps=(("random", 3),))
    assert main(["suite", str(good), "--scheduler", "tcp://127.0.0.1:9", "--out",
                 str(tmp_path / "o")]) == 2
    assert "cannot reach" in capsys.readouterr().err
    monkeypatch.setattr(lbbc_taichi.suite, "__version__", "0.0.0-not-here")   # the workers: the real one
    assert main(["suite", str(good), "--workers", "1", "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "expected 0.0.0-not-here" in err


def test_moves_4_cases_walk_the_standard_model_against_its_own_optimum(tmp_path, capsys):
    """``cases.moves = [8, 4]``: the 8-connected rows are the plain suite's; the 4-connected
    rows are ``plan(moves=4)``'s walks, each measured against an independent BFS distance;
    ``lbbc suite --moves 4`` plans every case on 4; ``--moves 6`` is one line, exit 2."""
    from conftest import bfs_steps

    path = _suite(tmp_path, '[cases]\nmoves = [8, 4]\n', maps=(("random", 16),))
    out = tmp_path / "out"
    run_suite(path, workers=2, out=out)
    maps, cases, batch, _ = read_suite(path)
    assert [c.moves for c in cases] == [8, 4]
    rows = read_rows(out, tasks_of(maps, cases, batch))
    m, s = MAPS["random"]
    scene = load_scene(m)
    eight, _ = lt.run_scenarios(scene, s, limit=16)
    by = {(r["moves"], r["query"]): r for r in rows}
    for e in eight:
        assert {k: by[8, e["query"]][k] for k in KEYS} == {k: e[k] for k in KEYS}
    for q, (k, r) in zip(lt.load_scenarios(s)[:16], sorted((k, r) for k, r in by.items()
                                                          if k[0] == 4)):
        goal = scene.with_goal(q.goal)
        alone = lt.plan(goal, lt.solve(goal), starts=[q.start], controller="lbbc", moves=4)
        assert r["optimal"] == bfs_steps(scene, q.start, q.goal)
        assert r["status"] == alone.status[0] and r["length"] == alone.lengths[0]
        if r["status"] == "reached":
            assert r["ratio"] == r["length"] / r["optimal"] >= 1.0
            assert r["length"] == round(r["length"])         # unit steps only
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(e["moves"] for e in summary["cases"]) == [4, 8]
    assert "| 4 |" in (out / "summary.md").read_text()
    capsys.readouterr()
    assert main(["suite", str(path), "--out", str(tmp_path / "o4"), "--moves", "4", "--quiet",
                 "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert [e["moves"] for e in got["cases"]] == [4] and got["rows"] == 16
    assert main(["suite", str(path), "--out", str(tmp_path / "o6"), "--moves", "6"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "moves: expected 4" in err, err


def test_ctrl_c_stops_a_suite_in_one_line_and_keeps_its_rows(tmp_path):
    """Ctrl-C as a terminal sends it (SIGINT to the whole process group) once a task's rows
    are written: exit 130, "interrupted" and no worker's traceback; the rows written stay,
    and a rerun resumes from them."""
    path = _suite(tmp_path, maps=(("rmtst01", 60), ("random", 40)), batch=1)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from lbbc_taichi.cli import main; "
                             "sys.exit(main())", "suite", str(path), "--out", str(out),
                             "--workers", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    while not (out / "rows").is_dir() or not list((out / "rows").glob("*.jsonl")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.rstrip().split("\n")[-1].split("\r")[-1] == "lbbc suite: interrupted", err
    assert "Traceback" not in err and "Error" not in err, err
    kept = list((out / "rows").glob("*.jsonl"))
    assert kept and all(json.loads(f.read_text().splitlines()[0])["task"] for f in kept)
