"""How the temperature solvers scale: 4EGSOR, mg, mgcg, pyamg (Ruge-Stuben and smoothed
aggregation), CHOLMOD and SuperLU from 256^2 up.

    pip install -e '.[bench]'
    python bench/scaling.py [--sizes 256 512 1024 2048 4096] [--repeats 3]
                            [--skip 4egsor:2048 superlu:1024] [--out bench/results]

Scenes: ``scenes/peers.toml`` at each ``--sizes``, every Moving AI map in
``tests/data/movingai`` with the goal of its last query, and the ROS warehouse beside the
project (``../shared/maps/ros/nav2_warehouse``, where present) with a goal in the middle of
its largest free region.  CHOLMOD (scikit-sparse 0.4 on the system's SuiteSparse) is
skipped, with a line on stderr, where it is not installed.  Each size runs in its own child process, round-robin: every repeat runs every
contender once.  Per contender: median seconds (set-up apart where there is one: our
level hierarchy and tiling are inside ``seconds``, pyamg's Ruge-Stuben hierarchy is not),
iterations or cycles, the largest error against SuperLU where SuperLU fits, and the peak
resident memory of a separate child that runs only that contender once, beside that of
a child that only loads the scene and builds its matrix (``base MiB``).  ``--skip NAME:N`` leaves NAME out above N cells a side.
Work units: a solve's seconds over those of one 4EGSOR sweep (400 sweeps at omega 1.9
launched back to back, as ``bench/profile.py`` times them, in the same child, round-robin
with the rest; the median of the repeats), so ``WU/cycle``
is what one cycle costs in sweeps of the paper's method.  The bandwidth bound: the bytes a
cycle must move at the least, ``BYTES`` per cell (the V-cycle's 80: reading and writing
about 15 of its float32 values a fine cell, times 4/3 for the coarse levels; CG's float64
vector updates add ``q = A p``, ``x += a p``, ``r -= a q``, ``r . z`` and ``p = z + b p``:
104 more; ``mg`` adds ``x += e`` and the residual: 40), over the bandwidth of a numpy copy
of 256 MiB measured in the same child (read + write); ``of bound`` is that time over the
measured one.
Writes scaling.md and scaling.json.
"""

import argparse
import functools
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
CONTENDERS = ("4egsor", "mg", "mgcg", "pyamg", "pyamg-sa", "cholmod", "superlu")
PEERS = ("pyamg", "pyamg-sa", "cholmod")
#: Bytes per fine cell a cycle must move at the least (see the module's docstring).
BYTES = {"mg": 80 + 40, "mgcg": 80 + 104}
MAPS = tuple(sorted(p.stem for p in (ROOT / "tests" / "data" / "movingai").glob("*.map")))
WAREHOUSE = ROOT.parent / "shared" / "maps" / "ros" / "nav2_warehouse"


def has_cholmod():
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


def load(case):
    import lbbc_taichi as lt

    if case.startswith("peers-"):
        return lt.load_scene(ROOT / "scenes" / "peers.toml", size=int(case.split("-")[1]))
    if case == "warehouse":
        from lbbc_taichi.scene import largest_region

        scene = lt.load_scene(sorted(WAREHOUSE.glob("*.yaml"))[0])
        cells = largest_region(scene)
        return scene.with_goal(tuple(int(v) for v in cells[len(cells) // 2]))
    m = ROOT / "tests" / "data" / "movingai" / f"{case}.map"
    scen = sorted(m.parent.glob(m.stem + "*.scen"))[0]
    return lt.load_scene(m).with_goal(lt.load_scenarios(scen)[-1].goal)


def run_one(name, scene, system):
    """``(field, iterations, setup seconds, solve seconds)`` of one contender."""
    import lbbc_taichi as lt

    if name in ("4egsor", "mg", "mgcg"):
        r = lt.solve(scene, name, representation="temperature")
        return r.u, r.iterations, 0.0, r.seconds
    a, b, fr, fc = system
    t0 = time.perf_counter()
    if name == "superlu":
        import scipy.sparse.linalg as spl

        x = spl.spsolve(a.tocsc(), b)
        setup, its = 0.0, 0
    elif name == "cholmod":
        from sksparse.cholmod import cholesky

        factor = cholesky(a.tocsc())
        setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        x, its = factor(b), 0
    else:
        import pyamg

        ml = pyamg.ruge_stuben_solver(a) if name == "pyamg" else pyamg.smoothed_aggregation_solver(a)
        setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = []
        x = ml.solve(b, tol=1e-12, accel="cg", residuals=res)
        its = len(res) - 1
    seconds = time.perf_counter() - t0
    u = scene.values.copy()
    u[fr, fc] = x
    return u, its, setup, seconds


def copy_bandwidth():
    """Bytes a second a numpy copy of 256 MiB moves (read + write), the best of 5."""
    a = np.ones(1 << 25)
    b = np.empty_like(a)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t0)
    return 2 * a.nbytes / best


@functools.cache
def _profile():
    """``bench/profile.py`` (not the standard library's ``profile``), loaded once."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_profile",
                                                  Path(__file__).with_name("profile.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sweep_seconds(scene):
    """The seconds of one 4EGSOR sweep on ``scene``: ``bench/profile.py``'s sweeps alone
    (400 launched back to back at omega 1.9, no read-back), over their count."""
    from lbbc_taichi.solvers import get_method

    profile = _profile()
    return profile.sweeps_only(scene, get_method("4egsor"), False, 1) / profile.ITERS


def child(case, names, repeats, memory_only):
    import lbbc_taichi as lt
    from peers import system

    lt.init("cpu")
    scene = load(case)
    sysm = system(scene)
    if memory_only:
        for name in names:
            run_one(name, scene, sysm)
        print(json.dumps({"maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
        return
    for name in names:                                 # warm-up: compile, import
        if name in ("4egsor", "mg", "mgcg"):
            lt.solve(scene, name, representation="temperature", max_iter=2)
    sweep_seconds(scene)
    runs = {n: [] for n in names}
    fields, sweeps = {}, []
    for _ in range(repeats):
        sweeps.append(sweep_seconds(scene))
        for name in names:
            u, its, setup, seconds = run_one(name, scene, sysm)
            runs[name].append((its, setup, seconds))
            fields[name] = u
    exact = fields.get("superlu")
    out = {"case": case, "shape": list(scene.shape),
           "free_cells": int(np.count_nonzero(scene.kind == 0)), "rows": [],
           "sweep_seconds": statistics.median(sweeps), "bandwidth": copy_bandwidth()}
    for name in names:
        its, setup, seconds = (statistics.median(v[k] for v in runs[name]) for k in range(3))
        err = float(np.abs(fields[name] - exact).max()) if exact is not None else None
        out["rows"].append({"solver": name, "iterations": its, "setup_seconds": setup,
                            "seconds": seconds, "error_vs_superlu": err})
    print(json.dumps(out))


def spawn(args):
    done = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True,
                          text=True)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode or not lines:
        raise SystemExit(f"child {args} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(lines[-1])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024, 2048, 4096])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip", nargs="*", default=["4egsor:2048", "superlu:2048"])
    ap.add_argument("--maps", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--memory", action=argparse.BooleanOptionalAction, default=True,
                    help="measure each contender's peak memory in a child of its own")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        case, names, repeats, mem = a.child
        return child(case, [n for n in names.split(",") if n], int(repeats), mem == "1")
    skip = {s.split(":")[0]: int(s.split(":")[1]) for s in a.skip}
    cases = [f"peers-{n}" for n in a.sizes] + (list(MAPS) if a.maps else [])
    cases += ["warehouse"] if a.maps and WAREHOUSE.is_dir() else []
    contenders = CONTENDERS
    if not has_cholmod():
        print("scaling: CHOLMOD (scikit-sparse) is not installed: its rows are left out",
              file=sys.stderr)
        contenders = tuple(n for n in CONTENDERS if n != "cholmod")
    report = []
    for case in cases:
        side = int(case.split("-")[1]) if case.startswith("peers-") else \
            1674 if case == "warehouse" else 512
        names = [n for n in contenders if side <= skip.get(n, 1 << 30)]
        entry = spawn([case, ",".join(names), str(a.repeats), "0"])
        entry["base_mib"] = spawn([case, "", "1", "1"])["maxrss_kib"] / 1024 if a.memory else None
        for row in entry["rows"]:
            row["peak_mib"] = spawn([case, row["solver"], "1", "1"])["maxrss_kib"] / 1024 \
                if a.memory else None
        report.append(entry)
        print(json.dumps(entry), file=sys.stderr, flush=True)
    out = Path(a.out)
    from lbbc_taichi.files import write_text

    write_text(out / "scaling.json", json.dumps(report, indent=1))
    write_text(out / "scaling.md", markdown(report, a))
    print(markdown(report, a))


def mib(v):
    return "-" if v is None else f"{v:.0f}"


def markdown(report, a):
    lines = ["# Scaling of the temperature solvers", "",
             f"`python bench/scaling.py --sizes {' '.join(map(str, a.sizes))} --repeats {a.repeats}"
             f" --skip {' '.join(a.skip)}{'' if a.memory else ' --no-memory'}` on this 2-core machine, cpu backend, float64. Medians "
             "of round-robin repeats in one child process per scene; peak memory: the "
             "peak resident set of a child that runs one contender once, and of one that only "
             "loads the scene and builds its sparse matrix (base); error: the largest difference "
             "from SuperLU's field. Ours stop at their default tolerances (4EGSOR: max change "
             "1e-10; mg, mgcg: max |r|/4 < 1e-12, their set-up inside `solve s`); pyamg "
             "(Ruge-Stuben `pyamg`, smoothed aggregation `pyamg-sa`, both with CG) at a relative "
             "residual of 1e-12; CHOLMOD: factor (set-up) and one solve. `ns/cell/cycle`: all "
             "seconds over cells and cycles. `x best peer`: the fastest of pyamg, pyamg-sa and "
             "CHOLMOD in the same child (set-up + solve) over this row's. `WU`: set-up + solve "
             "in 4EGSOR sweeps of the same scene, `WU/cycle` per cycle; `of bound`: the bandwidth "
             f"bound ({BYTES['mg']} bytes a cell a cycle for mg, {BYTES['mgcg']} for mgcg, at the "
             "copy bandwidth of the scene's child, second table) over the measured seconds.", "",
             "| scene | cells | solver | cycles | set-up s | solve s | ns/cell | ns/cell/cycle "
             "| WU | WU/cycle | of bound | x best peer | error | peak MiB | base MiB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in report:
        cells = e["shape"][0] * e["shape"][1]
        totals = {r["solver"]: r["setup_seconds"] + r["seconds"] for r in e["rows"]}
        best = min((totals[n] for n in PEERS if n in totals), default=None)
        for r in e["rows"]:
            total = totals[r["solver"]]
            err = "-" if r["error_vs_superlu"] is None else f"{r['error_vs_superlu']:.1e}"
            per = f"{1e9 * total / cells / r['iterations']:.0f}" if r["iterations"] else "-"
            ratio = "-" if best is None else f"{best / total:.2f}"
            wu = total / e["sweep_seconds"]
            per_wu = f"{wu / r['iterations']:.1f}" if r["iterations"] else "-"
            bound = "-" if r["solver"] not in BYTES else \
                f"{BYTES[r['solver']] * cells * r['iterations'] / e['bandwidth'] / total:.0%}"
            lines.append(f"| {e['case']} | {cells:,} | {r['solver']} | {r['iterations']:.0f} | "
                         f"{r['setup_seconds']:.3f} | {r['seconds']:.3f} | {1e9 * total / cells:.0f} | "
                         f"{per} | {wu:.0f} | {per_wu} | {bound} | {ratio} | {err} | "
                         f"{mib(r['peak_mib'])} | {mib(e['base_mib'])} |")
    lines += ["", "| scene | 4EGSOR sweep ms | copy GB/s |", "|---|---|---|"]
    lines += [f"| {e['case']} | {1e3 * e['sweep_seconds']:.2f} | {e['bandwidth'] / 1e9:.1f} |"
              for e in report]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
