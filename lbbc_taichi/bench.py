"""The solver benchmark behind ``lbbc bench``, ``bench/table1.py`` and the demo.

For each arch x scene x size x method x omega it records iterations,
``max_change``, solve seconds (median of repeats), compile seconds and
cell-updates per second, and writes ``bench.csv``, ``bench.json``, Table I in
markdown (the paper's numbers beside ours) and Fig. 2.  Each arch runs in its
own child process (``python -m lbbc_taichi.bench ARCH``), so an arch that is
missing or crashes becomes rows saying ``unavailable: reason``.  The results
are rewritten whole after every row, so an interrupted bench keeps every
finished row and never leaves a broken file.
"""

import csv
import io
import json
import math
import os
import signal
import statistics
import subprocess
import tempfile
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from .errors import LbbcError
from .files import json_text, write_text
from .progress import Progress

#: The paper's Table I: iterations, "maximum error" and elapsed seconds at 128, 256, 512.
PAPER_SIZES = (128, 256, 512)
PAPER_ITERATIONS = {"gs": (21552, 78522, 281220), "sor": (1314, 5059, 18699),
                    "egsor": (962, 3768, 13982), "4egsor": (640, 2609, 9783)}
PAPER_MAX_ERROR = {"gs": (0.9993e-10, 0.9988e-10, 0.9996e-10),
                   "sor": (0.9952e-10, 0.9985e-10, 0.9998e-10),
                   "egsor": (0.9897e-10, 0.9983e-10, 0.9998e-10),
                   "4egsor": (0.9848e-10, 0.9983e-10, 0.9986e-10)}
PAPER_SECONDS = {"gs": (21.297, 388.235, 2958.032), "sor": (1.344, 24.641, 431.188),
                 "egsor": (1.109, 19.828, 339.250), "4egsor": (0.765, 13.485, 226.328)}
#: The paper's regime: Table I is reproduced by this fixed omega (DESIGN section 3).
PAPER_OMEGA = 1.88

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"
DEFAULT_SCENES = ("empty", "fig3a", "fig3b")
#: A run longer than this is not repeated (its one time is the median).
REPEAT_BELOW_SECONDS = 10.0

FIELDS = ("arch", "scene", "size", "method", "omega", "omega_used", "status", "iterations",
          "converged", "max_change", "seconds", "repeats", "compile_seconds",
          "cell_updates_per_second", "paper_iterations", "paper_max_error", "paper_seconds")


@dataclass(frozen=True)
class Case:
    """One solve of the plan: ``omega`` is a float, ``"auto"``, or ``None`` for a method
    that does not relax."""

    scene: str
    size: int
    method: str
    omega: object

    @property
    def key(self):
        return (self.scene, self.size, self.method, str(self.omega))


def scene_path(name):
    """A scene file, or the name of one in ``scenes/``."""
    p = Path(name)
    if p.suffix == "":
        p = SCENES_DIR / f"{name}.toml"
    if not p.is_file():
        raise LbbcError(f"{name}: no such scene file (expected a .toml file or one of "
                        f"{', '.join(sorted(q.stem for q in SCENES_DIR.glob('*.toml')))})")
    return str(p)


def plan(scenes=DEFAULT_SCENES, sizes=(128, 256), methods=("gs", "sor", "egsor", "4egsor"),
         omegas=(PAPER_OMEGA, "auto"), skip_gs_above=None):
    """The cases of a bench, checked (each scene is drawn at each size once); ``gs`` runs
    once (it has no omega)."""
    from .scene import load_scene
    from .solvers import check_omega, get_method

    for m in methods:
        get_method(m)
    omegas = [check_omega(w) for w in omegas]
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, int) or n < 8:
            raise LbbcError(f"sizes: expected sizes of at least 8 cells, got {n!r}")
    cases = []
    for s in scenes:
        path = scene_path(s)
        for n in sizes:
            load_scene(path, size=n).require_goal()
            for m in methods:
                if m in ("gs", "jacobi"):
                    if skip_gs_above is None or n <= skip_gs_above:
                        cases.append(Case(path, n, m, None))
                    continue
                cases.extend(Case(path, n, m, w) for w in omegas)
    return cases


def _paper(table, method, size):
    row = table.get(method)
    return row[PAPER_SIZES.index(size)] if row and size in PAPER_SIZES else None


def row_for(case, arch, **measured):
    """A result row: the case, the paper's numbers and what was measured."""
    row = dict.fromkeys(FIELDS)
    row.update(arch=arch, scene=Path(case.scene).stem, size=case.size, method=case.method,
               omega=case.omega, paper_iterations=_paper(PAPER_ITERATIONS, case.method, case.size),
               paper_max_error=_paper(PAPER_MAX_ERROR, case.method, case.size),
               paper_seconds=_paper(PAPER_SECONDS, case.method, case.size))
    if case.omega != PAPER_OMEGA and case.method not in ("gs", "jacobi"):
        row.update(paper_iterations=None, paper_max_error=None, paper_seconds=None)
    row.update(measured)
    return row


def measure(case, arch, repeats=3, quiet=False):
    """Solve ``case`` on the current arch ``repeats`` times (fewer when a run is long)."""
    from .scene import load_scene
    from .solvers import solve

    scene = load_scene(case.scene, size=case.size)
    label = f"{arch} {Path(case.scene).stem} {case.size} {case.method} omega={case.omega}"
    runs = []
    for _ in range(max(1, repeats)):
        with Progress(label, quiet=quiet) as bar:
            runs.append(solve(scene, case.method, omega=case.omega, progress=bar.solver_callback(),
                              representation="temperature"))
        if runs[-1].seconds > REPEAT_BELOW_SECONDS:
            break
    r = runs[0]
    seconds = statistics.median(x.seconds for x in runs)
    return row_for(case, arch, omega_used=r.omega, status="ok", iterations=r.iterations,
                   converged=r.converged, max_change=r.max_change, seconds=seconds,
                   repeats=len(runs), compile_seconds=r.compile_seconds,
                   cell_updates_per_second=r.iterations * r.free_cells / seconds if seconds else None)


def _worker(arch):
    """Child process: read ``{"cases", "repeats", "quiet"}`` on stdin, print ``ROW`` lines."""
    from . import backend

    job = json.load(sys.stdin)
    backend.init(arch)
    for c in job["cases"]:
        case = Case(**c)
        try:
            row = measure(case, arch, job["repeats"], job["quiet"])
        except LbbcError as e:
            row = row_for(case, arch, status=f"failed: {e}")
        print("ROW " + json.dumps(row), flush=True)


def _run_arch(arch, cases, repeats, quiet, on_row):
    """Run ``cases`` in a child process for ``arch``; rows of what it could not finish
    say why.  Interrupting kills the child and re-raises."""
    from .backend import probe

    info = probe(arch)
    if not info["available"]:
        for c in cases:
            on_row(row_for(c, arch, status=f"unavailable: {info['reason']}"))
        return
    job = json.dumps({"cases": [asdict(c) for c in cases], "repeats": repeats, "quiet": quiet})
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # stderr goes to a file, never a pipe: a pipe nobody reads while stdout streams would
    # fill and stall the child (and so this loop) once it held 64 KiB of progress lines
    with tempfile.TemporaryFile("w+") as log:
        child = subprocess.Popen([sys.executable, "-m", "lbbc_taichi.bench", arch],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=log if quiet else None, text=True, env=env)
        done = 0
        try:
            child.stdin.write(job)
            child.stdin.close()
            for line in child.stdout:
                if line.startswith("ROW "):
                    on_row(json.loads(line[4:]))
                    done += 1
            code = child.wait()
        except BaseException:
            child.kill()
            child.wait()
            raise
        log.seek(0)
        err = log.read() if quiet else ""
    if done < len(cases):
        if code < 0:
            why = f"crashed ({signal.Signals(-code).name})"
        else:
            last = [ln for ln in err.strip().splitlines() if ln.strip()][-1:] or [f"exit code {code}"]
            why = f"failed ({last[0].strip()[:200]})"
        for c in cases[done:]:
            on_row(row_for(c, arch, status=f"unavailable: {why}"))


def run(cases, archs=("cpu",), repeats=3, out=None, quiet=False):
    """Run the bench; with ``out``, results are (re)written there after every row.

    Returns
    -------
    list of dict
        One row per arch and case (see ``FIELDS``).
    """
    rows = []
    total = len(cases) * len(archs)
    bar = Progress("bench", total=total, quiet=quiet, delay=0.0)

    def on_row(row):
        rows.append(row)
        if out is not None:
            write_results(rows, out, figures=False)
        bar.update(len(rows), f"{row['arch']} {row['scene']} {row['size']} {row['method']} "
                              f"{row['omega']}: {row['iterations'] or row['status']}")

    try:
        for arch in archs:
            _run_arch(arch, cases, repeats, quiet, on_row)
    finally:
        bar.close()
        if out is not None and rows:
            write_results(rows, out)
    return rows


def to_csv(rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k) for k in FIELDS})
    return buf.getvalue()


def _fmt(x, spec):
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def table1_markdown(rows):
    """Table I: ours beside the paper's, one table per arch and scene."""
    out = ["# Table I: iterations, maximum change and seconds, ours beside the paper's",
           "",
           f"The paper's numbers (Intel Core 2 Duo, 3 GHz) stand beside ours at omega = "
           f"{PAPER_OMEGA} (its regime); auto omega has no paper counterpart. Stopping rule: "
           "the first iteration whose max change is below 1e-10.", ""]
    groups = list(dict.fromkeys((r["arch"], r["scene"]) for r in rows))
    for arch, scene in groups:
        out += [f"## {scene} on {arch}", "",
                "| size | method | omega | iterations | paper | max change | paper | seconds "
                "| paper s | compile s | Mcell-updates/s |",
                "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if (r["arch"], r["scene"]) != (arch, scene):
                continue
            w = (f"auto ({_fmt(r['omega_used'], '.4f')})" if r["omega"] == "auto"
                 else "-" if r["omega"] is None else r["omega"])
            if r["method"] in ("gs", "jacobi"):
                w = "1"
            if r["status"] != "ok":
                out.append(f"| {r['size']} | {r['method']} | {w} | {r['status']} | "
                           f"{_fmt(r['paper_iterations'], 'd')} | | | | | | |")
                continue
            mcu = r["cell_updates_per_second"]
            out.append(
                f"| {r['size']} | {r['method']} | {w} | {r['iterations']}"
                f"{'' if r['converged'] else ' (not converged)'} | "
                f"{_fmt(r['paper_iterations'], 'd')} | {_fmt(r['max_change'], '.4g')} | "
                f"{_fmt(r['paper_max_error'], '.4g')} | {_fmt(r['seconds'], '.3f')} | "
                f"{_fmt(r['paper_seconds'], '.3f')} | {_fmt(r['compile_seconds'], '.2f')} | "
                f"{_fmt(mcu / 1e6 if mcu else None, '.0f')} |")
        out.append("")
    return "\n".join(out)


def fig2_rows(rows, omega):
    """``{method, size, iterations}`` of the ok rows at ``omega`` (gs at any), first arch and scene."""
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return []
    arch, scene = ok[0]["arch"], ok[0]["scene"]
    return [r for r in ok if r["arch"] == arch and r["scene"] == scene
            and (r["omega"] == omega or r["method"] in ("gs", "jacobi"))]


def write_results(rows, out, figures=True):
    """``bench.csv``, ``bench.json``, ``table1.md`` and (``figures``) Fig. 2 as PNG and SVG
    in ``out``; returns the paths written."""
    from . import plot

    out = Path(out)
    written = [out / "bench.csv", out / "bench.json", out / "table1.md"]
    write_text(written[0], to_csv(rows))
    write_text(written[1], json_text(rows))
    write_text(written[2], table1_markdown(rows))
    for omega, tag in ((PAPER_OMEGA, "paper-omega"), ("auto", "auto-omega")):
        pts = fig2_rows(rows, omega)
        if figures and pts:
            for ext in ("png", "svg"):
                dest = out / f"fig2-{tag}.{ext}"
                plot.save_iterations_vs_size(
                    pts, dest, title=f"Fig. 2: iterations against size ({pts[0]['scene']}, "
                                     f"omega {omega})")
                written.append(dest)
    return written


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m lbbc_taichi.bench ARCH  (reads the cases as JSON on stdin)",
              file=sys.stderr)
        return 2
    _worker(argv[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
