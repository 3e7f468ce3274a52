"""The CLI through main(argv): JSON outputs, saved fields, scenarios, errors."""

import json

import numpy as np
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
