"""demo, run, scan and bench through main(argv): files, figures, JSON keys, interrupts."""

import csv
import json

import numpy as np
import pytest
from conftest import DATA, MAPS, SCENES
from PIL import Image

import lbbc_taichi as lt
from lbbc_taichi import bench
from lbbc_taichi.cli import main

ROS = DATA / "ros" / "nav2_tb3_sandbox" / "tb3_sandbox.yaml"


def _png(path, min_side=200):
    with Image.open(path) as im:
        assert im.format == "PNG" and min(im.size) >= min_side, (path, im.size)
        return im.size


def _no_temporaries(folder):
    assert not [p for p in folder.rglob(".*") if p.is_file()], list(folder.rglob(".*"))


def test_demo_quick_writes_the_report_and_every_figure_it_links(tmp_path, capsys):
    assert main(["demo", "--quick", "--quiet", "--out", str(tmp_path), "--json"]) == 0
    report = tmp_path / "report.md"
    assert json.loads(capsys.readouterr().out) == {"report": str(report)}
    text = report.read_text()
    links = [line.split("](", 1)[1].rstrip(")") for line in text.splitlines() if line.startswith("![")]
    assert len(links) >= 8
    for link in links:
        f = tmp_path / link
        assert f.is_file() and f.stat().st_size > 1000, link
        if f.suffix == ".png":
            _png(f)
    with Image.open(tmp_path / "fig3b-swarm.gif") as gif:
        assert gif.n_frames > 10
    # Fig. 3's story: descent stalls on fig3b, LBBC reaches every start
    fig3b = json.loads((tmp_path / "fig3b-summary.json").read_text())
    assert fig3b["controllers"]["descent"]["reached"] < 3 == fig3b["controllers"]["lbbc"]["reached"]
    assert "| 128 | 4egsor | 1.88 | " in text and "| 128 | 4egsor | auto (" in text
    # a real map's continuous paths: every taut curve no longer than its streamline
    real = json.loads((tmp_path / "warehouse-summary.json").read_text())
    assert "![continuous paths](warehouse-curves.png)" in text and len(real["curves"]) == 6
    assert all(c["taut_length"] <= c["smooth_length"] + 1e-9 for c in real["curves"])
    # its page: linked, and showing those six robots' walks, streamlines and taut curves
    from lbbc_taichi.view import read_input

    assert "[view.html](view.html)" in text and (tmp_path / "view.html").is_file()
    page = read_input(tmp_path / "warehouse-summary.json")
    assert [layer["name"] for layer in page["layers"]] == ["grid walk", "streamline", "taut curve"]
    assert page["fleet"]["n"] == 6 and page["kind"] == "plan"
    _no_temporaries(tmp_path)


def test_run_writes_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(SCENES / "fig3a.toml"), "--size", "64", "--swarm", "20", "--out",
                 str(out), "--json", "--quiet", "--method", "ordered-4eg"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert {"scene", "shape", "goal", "solve", "controllers", "swarm", "figures", "field"} <= set(s)
    assert s["solve"]["converged"] and set(s["controllers"]) == {"descent", "lbbc"}
    assert json.loads((out / "summary.json").read_text())["solve"] == s["solve"]
    assert (out / "summary.md").read_text().startswith("# fig3a")
    for name in ("field-descent", "field-lbbc", "surface", "convergence"):
        _png(out / f"{name}.png")
        assert (out / f"{name}.svg").read_text().lstrip().startswith("<?xml")
    _no_temporaries(out)


def test_run_smooth_draws_the_curves_and_tables_them(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(MAPS["warehouse"][0]), "--goal", "31", "80", "--random-starts", "4",
                 "--swarm", "0", "--smooth", "--shorten", "--out", str(out), "--json",
                 "--quiet"]) == 0
    s = json.loads(capsys.readouterr().out)
    _png(out / "curves.png")
    assert len(s["curves"]) == 4 and "| start | LBBC walk length (cells) | curve |" in (
        out / "summary.md").read_text()
    for c in s["curves"]:
        assert c["smooth_status"] == "reached" and c["walk_status"] == "reached"
        assert c["taut_length"] <= c["smooth_length"] + 1e-9
        assert c["walk_clearance"] >= 0.5 - 1e-9           # a walk through cell centres
    assert main(["run", str(SCENES / "fig3a.toml"), "--shorten", "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_scan_finds_the_best_omega_and_plots_it(tmp_path, capsys):
    plot = tmp_path / "scan.png"
    assert main(["scan", str(SCENES / "rooms.toml"), "--size", "48", "--method", "sor",
                 "--omegas", "1.5:1.95:0.05", "--plot", str(plot), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["omega"] for p in data["scan"]] == pytest.approx([1.5 + 0.05 * k for k in range(10)])
    its = {p["omega"]: p["iterations"] for p in data["scan"]}
    assert data["best"]["iterations"] == min(its.values())
    assert data["auto"]["iterations"] <= 1.1 * data["best"]["iterations"]
    _png(plot)


def test_scan_rejects_a_bad_range(capsys):
    assert main(["scan", str(SCENES / "rooms.toml"), "--omegas", "1.9:1.5:0.1"]) == 2
    assert "--omegas" in capsys.readouterr().err
    assert main(["scan", str(SCENES / "rooms.toml"), "--omegas", "1.5:2.5:0.5"]) == 2


def test_bench_rows_files_and_unavailable_arch(tmp_path, capsys):
    out = tmp_path / "b"
    code = main(["bench", "fig3a", "--sizes", "32", "40", "--methods", "gs", "4egsor",
                 "--repeats", "2", "--out", str(out), "--json", "--quiet"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    rows = data["rows"]
    assert len(rows) == 2 * 3                        # sizes x (gs, 4egsor 1.88, 4egsor auto)
    assert all(r["status"] == "ok" and r["converged"] and r["max_change"] < 1e-10
               and r["check"] == "ok" and r["error"] < 1e-6 for r in rows)
    assert {r["repeats"] for r in rows} == {2}
    assert set(rows[0]) == set(bench.FIELDS) | {"history"}          # history: JSON only
    _png(out / "seconds-by-method.png")
    _png(out / "residual-vs-seconds.png")
    # the library keeps an arch that does not start as rows that say so; the CLI refuses it
    gl = bench.run(bench.plan(["fig3a"], [32], ["sor"], ["auto"]), ["opengl"], repeats=1,
                   quiet=True)
    assert all(r["status"].startswith("unavailable") or r["status"] == "ok" for r in gl)
    if not any(r["status"] == "ok" for r in gl):
        assert main(["bench", "fig3a", "--sizes", "32", "--arch", "opengl", "--out",
                     str(tmp_path / "gl")]) == 2
        assert not (tmp_path / "gl").exists()
    with open(out / "bench.csv") as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    assert json.loads((out / "bench.json").read_text()) == json.loads(json.dumps(rows))
    assert "## fig3a on cpu" in (out / "table1.md").read_text()
    _png(out / "fig2-paper-omega.png")
    _png(out / "fig2-auto-omega.png")


def test_bench_on_maps_every_representation_checked(tmp_path, capsys):
    """A .map with --goals and a ROS map with --goal-xy, every representation: each row is
    checked against its reference; omega only where a family relaxes; strict JSON."""
    out = tmp_path / "m"
    assert main(["bench", str(MAPS["random"][0]), "--goals", str(MAPS["random"][1]),
                 "--limit", "2", "--representation", "all", "--methods", "sor", "direct",
                 "ordered-4eg", "mgcg", "--omega", "auto", "--repeats", "1", "--out", str(out),
                 "--json", "--quiet"]) == 0
    text = capsys.readouterr().out
    rows = json.loads(text)["rows"]
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads((out / "bench.json").read_text()) == rows
    got = {(r["representation"], r["method"], str(r["omega"])) for r in rows}
    assert got == {("temperature", "sor", "auto"), ("temperature", "direct", "None"),
                   ("temperature", "mgcg", "None"), ("complement", "sor", "auto"),
                   ("complement", "direct", "None"), ("complement", "mgcg", "None"),
                   ("log", "direct", "None"), ("log", "ordered-4eg", "None")}
    assert len(rows) == 2 * len(got) and len({tuple(r["goal"]) for r in rows}) == 2
    for r in rows:
        if r["check"] == "ok":
            assert r["seconds"] is not None and r["error"] <= bench.CHECK_BOUND[r["representation"]]
        else:
            assert r["seconds"] is None and r["status"].startswith("failed: error")
    assert all(r["check"] == "ok" for r in rows if r["method"] != "mgcg")
    assert all(r["setup_seconds"] is not None for r in rows if r["method"] == "direct")
    assert "| log | ordered-4eg |" in (out / "rows.md").read_text()
    ros = tmp_path / "ros"
    assert main(["bench", str(ROS), "--goal-xy", "2.125", "0.025", "--methods", "direct",
                 "--repeats", "1", "--out", str(ros), "--json", "--quiet"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["rows"]
    assert row["check"] == "ok" and row["goal"] == [183, 242] and row["representation"] == "log"


def test_a_wrong_field_is_a_failed_row(monkeypatch):
    monkeypatch.setenv(bench.FAULT_VARIABLE, "4egsor")
    rows = bench.run(bench.plan(["fig3a"], [24], ["sor", "4egsor"], ["auto"]), ["cpu"],
                     repeats=1, quiet=True)
    by = {r["method"]: r for r in rows}
    assert by["4egsor"]["status"].startswith("failed: error")
    assert by["4egsor"]["seconds"] is None and by["4egsor"]["check"] == "failed"
    assert by["sor"]["check"] == "ok" and by["sor"]["seconds"] > 0
    # every row carries its before-run estimate, from the probe of its method
    assert all(r["estimate_seconds"] > 0 for r in rows)


def test_every_repeat_is_checked(monkeypatch):
    """A field spoiled on a later run fails its row too: no repeat goes into the median
    unchecked."""
    monkeypatch.setenv(bench.FAULT_VARIABLE, "4egsor@2")
    rows = bench.run(bench.plan(["fig3a"], [24], ["sor", "4egsor"], ["auto"]), ["cpu"],
                     repeats=3, quiet=True)
    by = {r["method"]: r for r in rows}
    assert by["4egsor"]["status"].startswith("failed: repeat 2: error"), by["4egsor"]["status"]
    assert by["4egsor"]["seconds"] is None and by["4egsor"]["check"] == "failed"
    assert by["sor"]["check"] == "ok" and by["sor"]["repeats"] == 3


def test_the_budget_skips_what_the_probe_says_would_not_fit(capsys):
    rows = bench.run(bench.plan(["fig3a"], [24, 32], ["sor"], ["auto"]), ["cpu"],
                     repeats=1, quiet=False, budget=1e-3)
    err = capsys.readouterr().err
    assert "bench: cpu: about" in err and "--budget 0.001 s skips what would not fit" in err
    assert [r["status"].split(" (")[0] for r in rows] == ["skipped: --budget"] * 2
    assert all(r["seconds"] is None and r["estimate_seconds"] > 0 for r in rows)


def test_bench_bad_input_is_one_line(tmp_path, capsys):
    m = str(MAPS["random"][0])
    for argv, match in ((["bench", m], "a map needs its goals"),
                        (["bench", m, "--goal", "1", "1", "--sizes", "64"], "only scene files"),
                        (["bench", "fig3a", "--methods", "nosuch"], "unknown method"),
                        (["bench", m, "--limit", "3", "--goal", "1", "1"], "--limit"),
                        (["bench", "fig3a", "--representation", "heat"], "invalid choice")):
        assert main(argv + ["--out", str(tmp_path / "x")]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and match in err, (argv, err)
    assert not (tmp_path / "x").exists()


def test_bench_keeps_finished_rows_when_interrupted(tmp_path, monkeypatch):
    written = []
    real = bench.write_results

    def write_then_interrupt(rows, out, figures=True):
        real(rows, out, figures)
        written.append(len(rows))
        if len(rows) == 2 and not figures:
            raise KeyboardInterrupt

    monkeypatch.setattr(bench, "write_results", write_then_interrupt)
    cases = bench.plan(["fig3a"], [32], ["sor", "4egsor"], [1.5, "auto"])
    with pytest.raises(KeyboardInterrupt):
        bench.run(cases, ["cpu"], repeats=1, out=tmp_path, quiet=True)
    with open(tmp_path / "bench.csv") as f:
        assert len(list(csv.DictReader(f))) == 2
    assert len(json.loads((tmp_path / "bench.json").read_text())) == 2
    _no_temporaries(tmp_path)


def test_bench_plan_rejects_bad_input():
    from lbbc_taichi import LbbcError

    with pytest.raises(LbbcError, match="nosuch"):
        bench.plan(["nosuch"], [32], ["sor"], ["auto"])
    with pytest.raises(LbbcError, match="method"):
        bench.plan(["fig3a"], [32], ["multigrid"], ["auto"])
    with pytest.raises(LbbcError, match="omega"):
        bench.plan(["fig3a"], [32], ["sor"], ["2.5"])
    with pytest.raises(LbbcError, match="sizes"):
        bench.plan(["fig3a"], [4], ["sor"], ["auto"])
    with pytest.raises(LbbcError, match="starts"):           # too small for the scene's starts
        bench.plan(["fig3a"], [16], ["sor"], ["auto"])


def test_bench_lists_only_the_files_it_wrote(tmp_path, capsys):
    """A bench on a map writes no Fig. 2 (no sizes): its closing line names no fig2-*.png."""
    out = tmp_path / "m"
    assert main(["bench", str(MAPS["random"][0]), "--goals", str(MAPS["random"][1]), "--limit",
                 "1", "--methods", "direct", "--repeats", "1", "--out", str(out), "--quiet"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    named = line.split("(", 1)[1].rstrip(")").split(", ")
    assert line.startswith(f"Results in {out}/") and "fig2" not in line
    assert set(named) == {p.name for p in out.iterdir()} and "bench.csv" in named


def test_field_figures_call_unreachable_cells_unreachable(tmp_path, monkeypatch):
    from lbbc_taichi import plot

    kind = np.zeros((12, 12), dtype=np.uint8)
    kind[:, 6] = 1                                   # the right half joins no path to the goal
    scene = lt.Scene(kind, kind.astype(float), name="halves").with_goal((3, 3))
    shown = {}
    monkeypatch.setattr(plot, "_save", lambda fig, dest, dpi=110: shown.setdefault("fig", fig))
    plot.save_field_figure(scene, lt.solve(scene), tmp_path / "f.png")
    labels = [t.get_text() for t in shown["fig"].axes[0].get_legend().get_texts()]
    assert any(t.startswith("unreachable (") for t in labels), labels
    assert not any("1 - u lost" in t for t in labels), labels


def test_the_budget_is_a_bound(monkeypatch):
    """A run that takes far longer than its probe said (a stall of 600 s in it) is ended
    when the arch's budget runs out: its row says so, with no time."""
    monkeypatch.setenv(bench.FAULT_VARIABLE, "gs~600")
    rows = bench.run(bench.plan(["fig3a"], [24], ["gs", "sor"], ["auto"]), ["cpu"],
                     repeats=1, quiet=True, budget=5.0)
    by = {r["method"]: r for r in rows}
    assert by["gs"]["status"].startswith("skipped: --budget (the arch's 5 s ran out")
    assert by["gs"]["seconds"] is None and by["sor"]["seconds"] is None
