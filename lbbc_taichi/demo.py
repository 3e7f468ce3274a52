"""``lbbc demo``: the paper's story on fig3a and fig3b, written to a folder with ``report.md``.

Table I in both omega regimes and Fig. 2 (from :mod:`.bench`, in a child
process), Fig. 3(a)-(d) with descent against LBBC (:mod:`.pipeline`), the
convergence of every method, and a swarm of LBBC agents.
"""

import time
from pathlib import Path

from . import bench
from .files import write_text
from .pipeline import run_scene
from .scene import random_free_cells

FIGURE_SIZE = 128
METHODS = ("gs", "sor", "egsor", "4egsor")


def settings(quick):
    """Scenes and sizes of the solver table: ``--quick`` keeps it under 30 s."""
    if quick:
        return {"scenes": ("fig3a", "fig3b"), "sizes": (64, 128), "gs_up_to": 64, "swarm": 100}
    return {"scenes": bench.DEFAULT_SCENES, "sizes": (128, 256), "gs_up_to": 128, "swarm": 300}


def convergence(scene, out, quiet):
    """Every method's max change per iteration on ``scene``, at omega 1.88 and auto."""
    from . import plot
    from .solvers import solve

    histories = {}
    for m in METHODS:
        for w in ((None,) if m == "gs" else (bench.PAPER_OMEGA, "auto")):
            r = solve(scene, m, omega=w, representation="temperature")
            histories[f"{m} omega {r.omega:.3f}" + (" (auto)" if w == "auto" else "")] = r.history
    for ext in ("png", "svg"):
        plot.save_convergence(histories, out / f"convergence.{ext}",
                              title=f"{scene.name} {scene.shape[0]}x{scene.shape[1]}: "
                                    "max change per iteration")
    return "convergence.png"


def flat_free(scene, out):
    """Percent valid per representation on ``scene``, and plain descent on the log field."""
    from . import plot
    from .agents import label_regions, percent_valid, plan
    from .representation import REPRESENTATIONS
    from .solvers import solve

    labels = label_regions(scene)
    rows = []
    for rep in REPRESENTATIONS:
        field = solve(scene, representation=rep)
        r = plan(scene, field, controller="descent", regions=labels)
        rows.append({"representation": rep, "percent_valid": percent_valid(scene, field, regions=labels),
                     "iterations": field.iterations, "seconds": field.seconds,
                     "descent": list(r.status)})
        if rep == "log":
            for ext in ("png", "svg"):
                plot.save_field_figure(scene, field, out / f"fig3b-log-descent.{ext}", paths=r.paths,
                                statuses=r.status, title=f"{scene.name}: plain descent on the log "
                                f"field ({r.status.count('reached')}/{len(r.status)} reached)")
    return rows


#: The real map of the demo's continuous paths, its goal and the number of starts.
REAL_MAP, REAL_GOAL, REAL_STARTS = "maps/warehouse-10-20-10-2-1.map", (31, 80), 6


def real_map(out, quiet):
    """Grid walks, streamlines and taut curves on a real warehouse map (:mod:`.pipeline`
    with ``smooth`` and ``shorten``), under ``out/warehouse/``."""
    from .bench import SCENES_DIR
    from .scene import load_scene

    scene = load_scene(SCENES_DIR / REAL_MAP).with_goal(REAL_GOAL)
    scene = scene.with_starts(random_free_cells(scene, REAL_STARTS, seed=0))
    return run_scene(scene, out, seed=0, swarm=0, quiet=quiet, prefix="warehouse-",
                     smooth=True, shorten=True)


def demo(out, quick=False, quiet=False):
    """Write the demo to ``out``; returns the path of ``report.md``."""
    from . import backend
    from .scene import load_scene

    t0 = time.perf_counter()
    cfg = settings(quick)
    out = Path(out)
    backend.init("cpu")
    scenes = {name: load_scene(bench.scene_path(name), size=FIGURE_SIZE) for name in ("fig3a", "fig3b")}
    runs = {name: run_scene(s, out, "4egsor", seed=0, representation="temperature",
                            swarm=cfg["swarm"] if name == "fig3b" else 0,
                            quiet=quiet, prefix=f"{name}-") for name, s in scenes.items()}
    conv = convergence(load_scene(bench.scene_path("fig3b"), size=cfg["sizes"][0]), out, quiet)
    flat = flat_free(scenes["fig3b"], out)
    real = real_map(out, quiet)
    cases = bench.plan(cfg["scenes"], cfg["sizes"], METHODS, (bench.PAPER_OMEGA, "auto"),
                       skip_gs_above=cfg["gs_up_to"])
    rows = bench.run(cases, ("cpu",), repeats=1, out=out / "bench", quiet=quiet)
    from .view import write_view

    write_view(out / "warehouse-summary.json", out / "view.html")
    report = out / "report.md"
    write_text(report, report_markdown(cfg, runs, rows, conv, flat, time.perf_counter() - t0, quick,
                                          real))
    return report


def _fig3_table(runs):
    lines = ["| scene | start | descent | LBBC | LBBC length |", "|---|---|---|---|---|"]
    for name, s in runs.items():
        d, l = (s["controllers"][c]["agents"] for c in ("descent", "lbbc"))
        for a, b in zip(d, l):
            lines.append(f"| {name} | {tuple(a['start'])} | {a['status']} | {b['status']} | "
                         f"{b['length']:.1f} |")
    return lines


def _reached(run, controller):
    """``"k/n reached"`` of a controller in a run's summary, and the statuses of the others."""
    agents = run["controllers"][controller]["agents"]
    others = sorted({a["status"] for a in agents} - {"reached"})
    done = sum(a["status"] == "reached" for a in agents)
    return f"{done}/{len(agents)} reached" + (f"; the others {', '.join(others)}" if others else "")


def report_markdown(cfg, runs, rows, conv, flat, seconds, quick, real=None):
    a, b = runs["fig3a"], runs["fig3b"]
    table = bench.table1_markdown(rows).split("\n", 1)[1].replace("\n## ", "\n### ")
    lines = [
        "# lbbc demo: harmonic fields by 4EGSOR and robots by LBBC",
        "",
        f"Made by `lbbc demo{' --quick' if quick else ''}` in {seconds:.0f} s on the CPU backend. "
        "Every number below was measured in this run.",
        "",
        "## Table I: the solvers, in the paper's regime (omega 1.88) and with auto omega",
        "",
        f"Scenes {', '.join(cfg['scenes'])}; sizes {', '.join(map(str, cfg['sizes']))}; "
        f"Gauss-Seidel up to {cfg['gs_up_to']}. One run each (`lbbc bench` takes medians and "
        "goes to 512 and other backends). Also in `bench/table1.md`, `bench/bench.csv` and "
        "`bench/bench.json`.",
        table,
        "## Fig. 2: iterations against size",
        "",
        "![Fig. 2, omega 1.88](bench/fig2-paper-omega.png)",
        "",
        "![Fig. 2, auto omega](bench/fig2-auto-omega.png)",
        "",
        "## Fig. 3: plain descent against LBBC",
        "",
        *_fig3_table(runs),
        "",
        f"(a) fig3a, plain descent ({_reached(a, 'descent')})",
        "",
        f"![Fig. 3(a)]({a['figures']['field-descent']})",
        "",
        f"(b) fig3b, the wall extended: plain descent ({_reached(b, 'descent')}: stuck is "
        "stopped on the flat, where 1 - u is lost)",
        "",
        f"![Fig. 3(b)]({b['figures']['field-descent']})",
        "",
        f"(c) fig3b with LBBC ({_reached(b, 'lbbc')})",
        "",
        f"![Fig. 3(c)]({b['figures']['field-lbbc']})",
        "",
        "(d) the temperature surface, walls raised, with the LBBC paths",
        "",
        f"![Fig. 3(d)]({b['figures']['surface']})",
        "",
        "The colour is log10(1 - u): the paper's field is within 1e-10 of 1 in most of the "
        "room, which is why descent stalls there.",
        "",
        "## Convergence on fig3b",
        "",
        f"![convergence]({conv})",
        "",
    ]
    lines += _flat_section(flat) + _swarm_section(b) + (_real_section(real) if real else [])
    lines += ["## Per scene", "", "Summaries: `fig3a-summary.md`, `fig3b-summary.md`; fields: "
              "`fig3a-field.npz`, `fig3b-field.npz` (load with `lbbc plan SCENE --field FILE`).", ""]
    return "\n".join(lines)


def _flat_section(flat):
    """The report's section on the representations: the field that never goes flat."""
    lines = []
    lines += ["## Beyond the paper: a field that never goes flat", "",
              "A harmonic field has no local minima, so the flat that stops plain descent in "
              "Fig. 3(b) is float64's: there `u` lies within about 1e-16 of 1.0 and neighbours "
              "compare equal. Stored as `w = 1 - u` or as `log w` (`--representation`), the "
              "same field keeps its slope everywhere.", "",
              "| representation | % of cells descent gets home from | plain descent from the starts "
              "| iterations | seconds |", "|---|---|---|---|---|"]
    lines += [f"| {r['representation']} | {r['percent_valid']:.1f} | {', '.join(r['descent'])} | "
              f"{r['iterations']} | {r['seconds']:.3f} |" for r in flat]
    lines += ["", "![plain descent on the log field](fig3b-log-descent.png)", ""]
    return lines


def _swarm_section(b):
    """The report's swarm section (none without a swarm)."""
    lines = []
    if b["swarm"]:
        sw = b["swarm"]
        lines += ["## A swarm", "",
                  f"{sw['agents']} LBBC agents from random free cells of fig3b, all stepped "
                  f"together by one kernel: {sw['reached']} reached the goal.", "",
                  f"![swarm]({b['figures']['swarm']})", ""]
    return lines


def _real_section(real):
    """The report's section on the continuous paths on a real map."""
    lines = []
    lines += ["## Continuous paths on a real map", "",
              f"The Moving AI warehouse map ({real['shape'][1]}x{real['shape'][0]}), the "
              "default (log) field, and from each start LBBC's grid walk (dashed), the "
              "streamline down the field (solid) and that curve pulled taut by exact line "
              "of sight (dotted). Clearance is the exact smallest distance to a wall square, "
              "turning the sum of |change of heading|.", "",
              "| start | walk length | curve length | taut length | clearance walk / curve / "
              "taut | turning walk / curve / taut (rad) |", "|---|---|---|---|---|---|"]
    lines += [f"| {tuple(c['start'])} | {c['walk_length']:.1f} | {c['smooth_length']:.1f} | "
              f"{c['taut_length']:.1f} | {c['walk_clearance']:.2f} / "
              f"{c['smooth_clearance']:.2f} / {c['taut_clearance']:.2f} | "
              f"{c['walk_turning']:.2f} / {c['smooth_turning']:.2f} / "
              f"{c['taut_turning']:.2f} |" for c in real["curves"]]
    lines += ["", f"![continuous paths]({real['figures']['curves']})", "",
              "To zoom, pan, hover the field and toggle each kind of path, open "
              "[view.html](view.html) in any browser (offline; `lbbc view` makes one for "
              "any field, plan, team or lifelong run).", ""]
    return lines
