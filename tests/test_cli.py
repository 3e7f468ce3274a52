"""The CLI through main(argv): JSON outputs, saved fields, scenarios, errors."""

import json

import numpy as np
import pytest
from conftest import MAPS, SCENES

from lbbc_taichi.cli import main
from lbbc_taichi.fieldio import load_field


def test_solve_json_and_saved_field(tmp_path, capsys):
    out = tmp_path / "f.npz"
    assert main(["solve", str(SCENES / "fig3a.toml"), "--size", "64", "--json", "--save", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"method", "iterations", "converged", "max_change", "omega", "seconds",
            "compile_seconds", "arch", "precision"} <= set(data)
    assert data["converged"] and data["method"] == "direct" and data["representation"] == "log"
    from lbbc_taichi import load_scene

    u, meta = load_field(out, load_scene(SCENES / "fig3a.toml", size=64))
    assert u.shape == (64, 64) and meta["iterations"] == data["iterations"]
    assert main(["plan", str(SCENES / "fig3b.toml"), "--size", "64", "--field", str(out)]) == 2
    assert "other walls" in capsys.readouterr().err


def test_plan_json(capsys):
    assert main(["plan", str(SCENES / "fig3b.toml"), "--controller", "descent", "--json",
                 "--representation", "temperature"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [a["status"] for a in data["agents"]].count("stuck") >= 1
    path = np.array(data["agents"][2]["path"])
    assert path.shape[1] == 2 and data["agents"][2]["status"] == "reached"
    assert main(["plan", str(SCENES / "fig3b.toml"), "--controller", "descent", "--json"]) == 0
    assert [a["status"] for a in json.loads(capsys.readouterr().out)["agents"]] == ["reached"] * 3


def test_scenarios_report_unreachable_queries(capsys):
    m, s = MAPS["rmtst01"]
    assert main(["scenarios", str(m), str(s), "--limit", "40", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["summary"]["queries"] == 40 and len(data["queries"]) == 40
    assert {"reached_percent", "median_ratio", "p90_ratio", "unreachable_reported"} <= set(data["summary"])


def test_a_solve_far_slower_than_the_direct_methods_is_stopped_in_one_line(monkeypatch, capsys):
    """The ordered sweeps on a map where the direct method would be far faster: stopped at
    their first estimate, in one line naming the faster way (the bound lowered to 0 here,
    where it is 10x the direct method's estimate and at least a minute); --force runs them."""
    from lbbc_taichi import progress
    from lbbc_taichi.cli import common

    monkeypatch.setattr(common, "SLOW_FLOOR", 0.0)
    monkeypatch.setattr(common, "SLOW_FACTOR", 0.0)
    monkeypatch.setattr(progress.Remaining, "SETTLE", 0.0)
    m = str(MAPS["maze"][0])
    args = ["solve", m, "--goal", "1", "1", "--method", "ordered-4eg"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "expected --method direct, or --force" in err, err
    assert "iterations, change" in err and "s more" in err
    assert main(args + ["--force", "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["converged"]


def test_the_seconds_left_come_from_the_rate_the_change_falls_at(monkeypatch):
    from lbbc_taichi import progress

    clock = iter([0.0, 1.0, 3.0, 5.0, 10.0, 11.0, 13.0])
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    left = progress.Remaining(1e-6)                     # starts at 0 s
    assert left.add(100, 1e-2) is None                  # 1 s: settling, the baseline
    # 3 s: from 1e-2 to 1e-3 in 100 iterations of 0.02 s: 300 more to 1e-6, 6 s
    assert left.add(200, 1e-3) == pytest.approx(6.0)
    # 5 s: 1e-2 to 1e-3 in 200 iterations since the baseline: 600 more, 12 s
    assert left.add(300, 1e-3) == pytest.approx(12.0)
    stuck = progress.Remaining(1e-6)                    # starts at 10 s
    assert stuck.add(10, 0.5) is None and stuck.add(20, 0.6) == float("inf")
