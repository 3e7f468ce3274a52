"""No silent wrong answers: a solve that checks itself, strict JSON from every command,
field files that fail in one line, percent valid of nothing, fields of other goals,
multigrid in float32."""

import json

import numpy as np
import pytest
from conftest import MAPS, SCENES

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, load_scene, solve
from lbbc_taichi.cli import main
from lbbc_taichi.solvers import check


def _strict(text):
    """Parse JSON that may hold no NaN or infinity (Python's json would accept both)."""
    def refuse(name):
        raise AssertionError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def _pocket():
    """A room whose goal sits in a one-cell pocket: no free cell joins it."""
    b = lt.SceneBuilder(16, name="pocket").outer_wall()
    for r, c in ((4, 5), (6, 5), (5, 4), (5, 6)):
        b = b.rectangle((r, c), (r, c))
    return b.goal((5, 5)).build()


def test_a_field_that_is_not_a_solution_is_never_reported_converged():
    s = load_scene(SCENES / "rooms.toml", size=48)
    good = solve(s)
    assert good.residual <= 1e-12 and check.residual(s, good.u, "log") == good.residual
    cut = good.u.copy()
    cut[tuple(np.argwhere(s.kind == 0)[:10].T)] = -np.inf   # w = 0 on ten cells of the region
    assert check.residual(s, cut, "log") == np.inf
    far = np.argwhere(s.kind == 0)[-1]
    cut = good.u.copy()
    cut[tuple(far)] = -np.inf                          # w = 0 beside w > 0, at one far cell
    assert check.residual(s, cut, "log") == np.inf
    off = good.u + np.where(s.kind == 0, 1e-3, 0.0)    # every free value 0.1 % too large
    assert 1e-4 < check.residual(s, off, "log") < 1e-3  # off where the goal's value enters
    t = solve(s, "sor", representation="temperature")
    assert t.criterion == "max change" and t.residual <= check.SWEEP_FACTOR * t.tol
    bad = t.u.copy()
    bad[tuple(far)] = np.nan
    assert check.residual(s, bad, "temperature") == np.inf
    with pytest.raises(LbbcError, match="stopped as converged.*not reported"):
        check.verify(s, type(t)(**{**t.__dict__, "u": bad}), 1e-9, "max change")


def test_criteria_say_what_tol_meant():
    s = load_scene(SCENES / "fig3a.toml", size=32)
    got = {(m, rep): solve(s, m, representation=rep).criterion
           for m, rep in (("direct", "log"), ("ordered-gs", "log"), ("4egsor", "temperature"),
                          ("4egsor", "complement"), ("mgcg", "temperature"))}
    assert got == {("direct", "log"): "exact", ("ordered-gs", "log"): "estimated error",
                   ("4egsor", "temperature"): "max change",
                   ("4egsor", "complement"): "relative change",
                   ("mgcg", "temperature"): "residual"}
    text = solve(s).summary()
    assert "exact" in text and "nan" not in text.lower()


def test_percent_valid_of_a_goal_no_cell_joins_is_nan_and_means_skip_it(capsys):
    pocket = _pocket()
    r = solve(pocket)
    assert np.isnan(lt.percent_valid(pocket, r))
    assert lt.agents.mean_valid([100.0, float("nan"), 50.0]) == 75.0
    assert np.isnan(lt.agents.mean_valid([float("nan")]))


def test_every_json_the_cli_writes_is_strict(tmp_path, capsys):
    fig = str(SCENES / "fig3a.toml")
    m, s = MAPS["rmtst01"]
    runs = [["solve", fig, "--size", "32", "--json"],                       # NaN omega, tol
            ["solve", fig, "--size", "32", "--method", "mgcg", "--representation",
             "temperature", "--json"],
            ["plan", fig, "--size", "32", "--json"],
            ["valid", str(m), "--scen", str(s), "--limit", "2", "--json"],
            ["scenarios", str(m), str(s), "--limit", "3", "--json"],
            ["run", fig, "--size", "32", "--swarm", "5", "--out", str(tmp_path / "run"),
             "--json", "--quiet"],
            ["backends", "--json"]]
    for argv in runs:
        assert main(argv) == 0, argv
        _strict(capsys.readouterr().out)
    files = list((tmp_path / "run").glob("*.json"))
    assert files
    for f in files:
        _strict(f.read_text())


def test_a_pocketed_goal_through_the_cli_writes_null_not_nan(tmp_path, capsys):
    pocket = _pocket()
    lines = ["type octile", f"height {pocket.shape[0]}", f"width {pocket.shape[1]}", "map"]
    lines += ["".join("@" if k == 1 else "." for k in row) for row in pocket.kind]
    f = tmp_path / "pocket.map"
    f.write_text("\n".join(lines) + "\n")
    assert main(["valid", str(f), "--goal", "5", "5", "--json"]) == 0
    data = _strict(capsys.readouterr().out)
    assert data["goals"][0]["percent_valid"] is None and data["mean_percent_valid"] is None


@pytest.mark.parametrize("content, match", [
    (b"", "empty"),
    (b"PK\x03\x04 not really a zip", "truncated"),
    (b"just text", "not an .npz"),
])
def test_broken_field_files_are_one_line_and_exit_2(tmp_path, capsys, content, match):
    f = tmp_path / "f.npz"
    f.write_bytes(content)
    assert main(["plan", str(SCENES / "fig3a.toml"), "--size", "32", "--field", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err and match in err and str(f) in err


def test_field_files_with_wrong_arrays_or_another_map_are_refused(tmp_path, capsys):
    fig = SCENES / "fig3a.toml"
    good = tmp_path / "good.npz"
    assert main(["solve", str(fig), "--size", "32", "--save", str(good), "--json"]) == 0
    capsys.readouterr()
    z = dict(np.load(good))
    cases = {"nou": {k: v for k, v in z.items() if k != "u"},
             "shape": z | {"u": z["u"][:-1]},
             "meta": z | {"meta": np.array('{"representation": "polar"}')},
             "kind": z | {"kind": z["kind"].astype(np.float64)}}
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    paths = [trunc]
    for name, arrays in cases.items():
        p = tmp_path / f"{name}.npz"
        np.savez(p, **arrays)
        paths.append(p)
    for p in paths:
        assert main(["plan", str(fig), "--size", "32", "--field", str(p)]) == 2, p
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "Traceback" not in err and str(p) in err, err
    assert main(["plan", str(fig), "--size", "48", "--field", str(good)]) == 2   # another map
    assert "48x48" in capsys.readouterr().err


def test_plan_together_checks_each_robots_field():
    m, s = MAPS["random"]
    scene = load_scene(m)
    team = lt.load_scenarios(s)[:3]
    starts, goals = [q.start for q in team], [q.goal for q in team]
    fields = lt.solve_many(scene, list(dict.fromkeys(goals)))
    by_goal = dict(zip(dict.fromkeys(goals), fields))
    right = [by_goal[g] for g in goals]
    assert lt.plan_together(scene, starts, goals, fields=right).success
    wrong = right[:1] + right[:1] + right[2:]          # robot 1 gets robot 0's field
    if goals[0] != goals[1]:
        with pytest.raises(LbbcError, match=r"fields\[1\].*robot 1's goal"):
            lt.plan_together(scene, starts, goals, fields=wrong)
    with pytest.raises(LbbcError, match="one per robot"):
        lt.plan_together(scene, starts, goals, fields=right[:2])
    small = solve(_pocket())
    with pytest.raises(LbbcError, match=r"fields\[0\]: expected shape"):
        lt.plan_together(scene, starts, goals, fields=[small] * 3)


def test_multigrid_runs_in_float32_with_its_compile_apart():
    s = load_scene(SCENES / "fig3b.toml", size=64)
    ref = solve(s, "mgcg", representation="temperature")
    assert ref.compile_seconds > 0
    try:
        lt.init("cpu", "f32")
        got = {m: solve(s, m, representation="temperature") for m in ("mg", "mgcg")}
        with pytest.raises(LbbcError, match="float32"):
            solve(s, "mg", representation="temperature", tol=1e-9)
    finally:
        lt.init("cpu", "f64")
    for m, r in got.items():
        assert r.converged and r.precision == "f32" and r.tol >= 1e-6, m
        assert r.residual <= r.tol and np.abs(r.u - ref.u).max() <= 1e-2, m   # |A^-1| |r|
        assert r.compile_seconds > 0, m


@pytest.mark.parametrize("broken", ["positive entry", "pivot at 0"])
def test_a_factor_that_breaks_its_sign_property_raises_even_under_python_O(broken):
    """QDLDL's factor with one entry of ``L`` made positive, or a pivot made 0, in a child
    running ``python -O`` (no asserts): the set-up raises, naming the property."""
    import subprocess
    import sys

    change = ("L.data[0] = abs(L.data[0]) + 0.1" if broken == "positive entry" else "d[3] = 0.0")
    code = f"""
import numpy as np, qdldl
import lbbc_taichi as lt
from lbbc_taichi.solvers import direct
real = qdldl.Solver
class Broken:
    def __init__(self, a):
        self.s = real(a)
    def factors(self):
        L, d, p = self.s.factors()
        L, d = L.copy(), d.copy()
        {change}
        return L, d, p
qdldl.Solver = Broken
lt.init("cpu")
try:
    direct.Factor(np.ones((8, 8), dtype=bool))
    print("no error")
except RuntimeError as e:
    print("raised:", e)
"""
    run = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-500:]
    assert "raised: direct: the factor of an M-matrix has a positive entry" in run.stdout


def test_the_public_examples_run_as_written(monkeypatch):
    """Every ``Examples`` section of the public API, run as doctests from the root."""
    import doctest

    from conftest import ROOT

    monkeypatch.chdir(ROOT)
    finder, runner = doctest.DocTestFinder(), doctest.DocTestRunner(
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    ran = 0
    for name in lt.__all__:
        obj = getattr(lt, name)
        if not callable(obj) or isinstance(obj, type(lt.FREE)):
            continue
        for test in finder.find(obj, name):
            if test.examples:
                runner.run(test)
                ran += 1
    assert ran >= 11
    assert runner.summarize(verbose=False).failed == 0


def test_memory_is_checked_before_random_starts_are_drawn(monkeypatch, capsys):
    from lbbc_taichi.scene import model

    monkeypatch.setattr(model, "available_memory", lambda: 1 << 20)      # 1 MiB free
    m, _ = MAPS["random"]
    assert main(["plan", str(m), "--goal", "0", "0", "--random-starts", "100000"]) == 2
    err = capsys.readouterr().err.strip()
    assert "100,000 agents need" in err and "\n" not in err


def test_a_solve_out_of_iterations_warns_in_one_line(capsys):
    s = load_scene(SCENES / "fig3b.toml", size=48)
    with pytest.warns(lt.errors.NotConvergedWarning, match="did not converge in 5 iterations"):
        r = solve(s, "ordered-gs", max_iter=5)
    assert not r.converged
    assert main(["solve", str(SCENES / "fig3b.toml"), "--size", "48", "--method", "4egsor",
                 "--representation", "temperature", "--max-iter", "5"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning: 4egsor did not converge" in err[0]


def test_a_scen_of_another_map_is_refused_or_warned(tmp_path, capsys):
    from conftest import LARGE_MAPS

    maze, maze_scen = LARGE_MAPS["maze512"]
    rnd, _ = LARGE_MAPS["random512"]
    assert main(["scenarios", str(rnd), str(maze_scen), "--limit", "2"]) == 2
    err = capsys.readouterr().err
    assert "'maze512-1-1.map', not 'random512-20-0.map'" in err and "on a wall" in err
    twin = tmp_path / "twin.map"                      # the same map under another name
    twin.write_bytes(maze.read_bytes())
    assert main(["scenarios", str(twin), str(maze_scen), "--limit", "2", "--json"]) == 0
    out = capsys.readouterr()
    assert "warning" in out.err and "not 'twin.map'" in out.err
    assert _strict(out.out)["summary"]["queries"] == 2


def test_ros_maps_speak_metres(capsys):
    from conftest import ROS_YAML

    assert main(["plan", str(ROS_YAML), "--goal-xy", "1.5", "-0.5", "--start-xy", "0.2", "0.3",
                 "--json"]) == 0
    agent = _strict(capsys.readouterr().out)["agents"][0]
    res = 0.05
    assert agent["length_m"] == pytest.approx(agent["length"] * res, abs=1e-4)
    assert agent["clearance_m"] == pytest.approx(agent["clearance"] * res, abs=1e-4)
    for x, y in agent["path_xy"]:                     # cell centres: multiples of res/2 exactly
        assert round(x, 3) == x and round(y, 3) == y
    assert main(["plan", str(ROS_YAML), "--goal-xy", "1.5", "-0.5", "--start-xy", "9", "9"]) == 2
    assert "m, y 9.025 m) is on a wall" in capsys.readouterr().err


def test_team_robots_from_a_csv(tmp_path, capsys):
    m, _ = MAPS["random"]
    f = tmp_path / "robots.csv"
    f.write_text("start_row,start_col,goal_row,goal_col\n1,1,20,20\n20,20,1,1\n")
    assert main(["team", str(m), "--robots", str(f), "--patience", "50", "--json"]) == 0
    data = _strict(capsys.readouterr().out)
    assert data["summary"]["success"] and data["summary"]["lower_bound"] is None
    assert [r["start"] for r in data["robots"]] == [[1, 1], [20, 20]]
    f.write_text("1,1,20\n")
    assert main(["team", str(m), "--robots", str(f)]) == 2
    assert "line 1: expected 4 integers" in capsys.readouterr().err
    assert main(["team", str(m)]) == 2                  # neither a .scen nor --robots


def _figures_saved(monkeypatch):
    """Each figure :mod:`lbbc_taichi.plot` saves, kept (a list) as it is written."""
    from lbbc_taichi import plot

    seen, real = [], plot._save

    def keep(fig, dest, dpi=110):
        seen.append(fig)
        return real(fig, dest, dpi)

    monkeypatch.setattr(plot, "_save", keep)
    return seen


def _labels(fig):
    """Every legend's texts in ``fig`` (a second legend of an axes is one of its artists)."""
    legends = [leg for ax in fig.axes
               for leg in [ax.get_legend(), *[a for a in ax.artists if hasattr(a, "get_texts")]]
               if leg]
    return [t.get_text() for leg in legends for t in leg.get_texts()]


def test_a_plan_figure_names_each_path_or_each_status(monkeypatch, tmp_path):
    """Up to ``LEGEND_PATHS`` paths, each has its own legend entry (its start, its status):
    three paths in three colours had one entry; more paths, one entry a status."""
    from lbbc_taichi import plot

    seen = _figures_saved(monkeypatch)
    s = load_scene(SCENES / "fig3b.toml", size=48)
    field = solve(s)
    r = lt.plan(s, field, starts=lt.random_free_cells(s, 12, seed=1))
    plot.save_field_figure(s, field, tmp_path / "f.png", paths=r.paths[:6],
                           statuses=r.status[:5] + ["stuck"])
    labels = _labels(seen[-1])
    assert len(labels) == 7 and labels.count("goal") == 1
    assert [t.endswith(": stuck") for t in labels if t != "goal"] == [False] * 5 + [True]
    assert f"from ({r.paths[0][0][0]}, {r.paths[0][0][1]}): reached" in labels
    plot.save_field_figure(s, field, tmp_path / "g.png", paths=r.paths,
                           statuses=r.status[:11] + ["stuck"])
    assert sorted(_labels(seen[-1])) == ["goal", "reached", "stuck"]


def _bench_row(method, size, seconds, setup=None, status="ok", history=(1e-2, 1e-5, 1e-9)):
    return {"arch": "cpu", "scene": "fig3a", "size": size, "goal": [1, 1],
            "representation": "temperature", "method": method, "omega": None,
            "status": status, "seconds": seconds if status == "ok" else None,
            "setup_seconds": setup, "history": list(history)}


def test_bench_charts_tell_methods_sizes_and_failures_apart(monkeypatch, tmp_path):
    """``residual-vs-seconds``: one colour a method, one line style a size, each in its own
    legend (14 curves shared 10 colours).  ``seconds-by-method``: the set-up's bar beside
    the solve's, the tallest bar under the top of the axis, and a row that failed or was
    skipped named in its slot."""
    from lbbc_taichi import plot

    seen = _figures_saved(monkeypatch)
    rows = [_bench_row(m, n, 0.1 * k + 0.01 * n + 0.1, setup=0.05 if m == "mgcg" else None)
            for k, m in enumerate(("sor", "4egsor", "mgcg", "gs", "jacobi", "egsor", "mg"))
            for n in (32, 64)]
    plot.save_residual_vs_seconds(rows, tmp_path / "r.png")
    lines = seen[-1].axes[0].get_lines()
    assert len(lines) == 14
    colour, style = {}, {}
    for r, line in zip(rows, lines):
        colour.setdefault(r["method"], set()).add(line.get_color())
        style.setdefault(r["size"], set()).add(str(line.get_linestyle()))
    assert all(len(v) == 1 for v in colour.values()) and len(set.union(*colour.values())) == 7
    assert all(len(v) == 1 for v in style.values()) and style[32] != style[64]
    assert sorted(_labels(seen[-1])) == sorted(
        ["sor", "4egsor", "mgcg", "gs", "jacobi", "egsor", "mg", "fig3a 32 cpu temperature",
         "fig3a 64 cpu temperature"])
    bars = [_bench_row("direct", 32, 2.0, setup=1.5), _bench_row("sor", 32, 0.4),
            _bench_row("jacobi", 32, None, status="failed: not converged"),
            _bench_row("gs", 32, None, status="skipped: --budget (estimated 90 s)")]
    plot.save_seconds_by_method(bars, tmp_path / "s.png")
    ax = seen[-1].axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert sorted(heights) == pytest.approx(sorted([0.5, 1.5, 0.4]))
    solve_bar, setup_bar = ax.patches[0], ax.patches[1]
    assert setup_bar.get_x() >= solve_bar.get_x() + solve_bar.get_width() - 1e-9   # beside
    assert solve_bar.get_y() == 0 and setup_bar.get_y() == 0                       # not stacked
    assert ax.get_ylim()[1] > 2 * max(heights)
    assert [t.get_text() for t in ax.texts] == ["failed", "skipped"]
