"""The solver benchmark behind ``lbbc bench``, ``bench/table1.py`` and the demo.

For each arch x input x method x omega x representation it records iterations,
``max_change``, set-up and solve seconds (medians of repeats, round-robin over the cases),
compile seconds, ns per cell-update and peak memory, and -- before a time counts -- checks
the field of every run against a reference independent of the timed methods, one sparse
LU solve (SuperLU, scipy) of the temperature or of the complement (for the log field
compared in ``log w`` where ``w > 1e-250``), each in its own norm (``max |du|``, the
largest relative error of ``w``), and the percent of cells its descent guides.  A field
that is wrong or did not converge, on any repeat, is a failed row with its error, never a
time.  Inputs are scene files
(``.toml``, drawn at each of ``sizes``) and maps (``.map``, ``.yaml``, ``.png``, ``.pgm``:
their own cells, with their goals).  It writes ``bench.csv``, ``bench.json``, ``rows.md``
(every row and its checks), Table I in markdown (the paper's numbers beside ours, on the
paper's scenes and sizes only) and Fig. 2.  The references are computed first, in a CPU
child process; then each arch runs in its own child (``python -m lbbc_taichi.bench ARCH``),
so an arch that is missing or crashes becomes rows saying ``unavailable: reason``.  The
results are rewritten whole after every row, so an interrupted bench keeps every finished
row and never leaves a broken file.
"""

import csv
import functools
import io
import json
import math
import os
import signal
import statistics
import subprocess
import tempfile
import sys
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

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
#: The scenes Table I's numbers are the paper's for (at ``PAPER_SIZES``, omega 1.88).
PAPER_SCENES = DEFAULT_SCENES
#: A run longer than this is not repeated (its one time is the median).
REPEAT_BELOW_SECONDS = 10.0
#: The largest error a field may have against its reference and still be timed, in its
#: representation's norm: ``max |du|`` for the temperature, the largest relative error of
#: ``w`` for the complement and the log field.  Stopping rules bound changes, not errors
#: (the error is about ``rho / (1 - rho)`` times the last change), so these catch wrong
#: fields, not imprecise ones: the error column gives each row's own.
CHECK_BOUND = {"temperature": 1e-6, "complement": 1e-3, "log": 1e-3}
#: The log reference compares ``w`` where the LU solve's is above this: an M-matrix's LU
#: without pivoting (SuperLU keeps the diagonal, the largest of each column) sums terms of
#: one sign, so ``w`` keeps its relative precision while no product underflows.
LOG_REFERENCE_FLOOR = 1e-250
#: A test-only fault: a method named in this variable has its fields spoiled before the
#: check, which must then fail the row (``METHOD@K``: its ``K``-th run only;
#: ``METHOD~S``: each of its runs stalls ``S`` seconds instead).
FAULT_VARIABLE = "LBBC_BENCH_FAULT"
#: Points of a row's convergence history kept (in ``bench.json``) for the figure of its
#: measure against seconds.
HISTORY_POINTS = 64

FIELDS = ("arch", "scene", "size", "goal", "representation", "method", "omega", "omega_used",
          "status", "iterations", "converged", "max_change", "error", "check",
          "percent_valid", "estimate_seconds", "setup_seconds", "seconds", "seconds_min", "seconds_max", "repeats",
          "compile_seconds",
          "ns_per_cell_update", "cell_updates_per_second", "peak_mib", "paper_iterations",
          "paper_max_error", "paper_seconds")


@dataclass(frozen=True)
class Case:
    """One solve of the plan: ``source`` a scene file (drawn at ``size``) or a map (``size``
    None) with ``goal``; ``omega`` a float, ``"auto"``, or ``None`` for a method that does
    not relax."""

    scene: str
    size: object
    method: str
    omega: object
    representation: str = "temperature"
    goal: object = None

    @property
    def key(self):
        return (self.scene, self.size, self.method, str(self.omega), self.representation,
                str(self.goal))

    @property
    def field_key(self):
        """What the reference depends on: the input, its size and goal, the representation,
        and the system the method solves (:attr:`.Method.system`)."""
        from .solvers import get_method

        system = get_method(self.method).system
        return (self.scene, self.size, str(self.goal), self.representation) + \
            ((system,) if system != "five-point" else ())

    def load(self):
        from .scene import load_scene

        scene = load_scene(self.scene, size=self.size)
        return scene.with_goal(tuple(self.goal)) if self.goal is not None else scene


def scene_path(name):
    """A scene file, or the name of one in ``scenes/``."""
    p = Path(name)
    if p.suffix == "":
        p = SCENES_DIR / f"{name}.toml"
    if not p.is_file():
        raise LbbcError(f"{name}: no such scene file (expected a .toml file or one of "
                        f"{', '.join(sorted(q.stem for q in SCENES_DIR.glob('*.toml')))})")
    return str(p)


def map_goals(scene, path, goal=None, goal_xy=None, goals=None, limit=None, random_goals=None,
              seed=0):
    """The goals of a map for the bench: ``goal``, ``goal_xy`` (metres, ROS maps), the
    distinct goals of the ``.scen`` ``goals`` (the first ``limit``), or ``random_goals``
    random free cells of the largest region (``seed``); one of them, else a one-line
    error."""
    from .scene import largest_region, random_free_cells, scenarios_for

    given = [g is not None for g in (goal, goal_xy, goals, random_goals)]
    if sum(given) != 1:
        raise LbbcError(f"{path}: goal: a map needs its goals: expected one of --goal R C, "
                        "--goal-xy X Y, --goals FILE.scen or --random-goals K")
    if goal is not None:
        return [scene.with_goal(tuple(goal)).goal]
    if goal_xy is not None:
        return [scene.with_goal(scene.cell_at(*goal_xy)).goal]
    if goals is not None:
        cells = list(dict.fromkeys(q.goal for q in scenarios_for(scene, goals)))[:limit]
        if not cells:
            raise LbbcError(f"{goals}: the file holds no queries; expected at least one")
        return [scene.with_goal(g).goal for g in cells]
    probe = scene.with_goal(tuple(int(v) for v in largest_region(scene)[0]))
    return [tuple(int(v) for v in c) for c in random_free_cells(probe, random_goals, seed)]


def plan(scenes=DEFAULT_SCENES, sizes=(128, 256), methods=("gs", "sor", "egsor", "4egsor"),
         omegas=(PAPER_OMEGA, "auto"), skip_gs_above=None, representations=("temperature",),
         **goals):
    """The cases of a bench, checked: each scene file drawn at each of ``sizes`` (``None``:
    its own), each map (``.map``, ``.yaml``, ``.png``, ``.pgm``) with its goals
    (:func:`map_goals`'s ``goals`` options); every method on every representation it solves
    (``representations`` may say ``"all"``), at each omega of ``omegas`` when it relaxes and
    once when it does not."""
    from .representation import REPRESENTATIONS, check_representation
    from .scene import load_scene
    from .solvers import check_omega, get_method

    for m in methods:
        get_method(m)
    reps = list(REPRESENTATIONS) if "all" in representations else list(representations)
    for r in reps:
        check_representation(r)
    omegas = [check_omega(w) for w in omegas]
    for n in sizes or ():
        if isinstance(n, bool) or not isinstance(n, int) or n < 8:
            raise LbbcError(f"sizes: expected sizes of at least 8 cells, got {n!r}")
    cases = []
    for s in scenes:
        is_map = Path(s).suffix.lower() in (".map", ".yaml", ".yml", ".png", ".pgm")
        if is_map:
            if not Path(s).is_file():
                raise LbbcError(f"{s}: no such file; expected a map")
            if sizes:
                raise LbbcError(f"{s}: --sizes: only scene files (.toml) rescale; a map keeps "
                                "its own cells (leave --sizes out)")
            scene = load_scene(s)
            inputs = [(str(s), None, list(g)) for g in map_goals(scene, s, **goals)]
        else:
            path = scene_path(s)
            inputs = []
            for n in sizes or (None,):
                load_scene(path, size=n).require_goal()
                inputs.append((path, n, None))
        for path, n, goal in inputs:
            for rep in reps:
                for m in methods:
                    method = get_method(m)
                    if rep not in method.representations:
                        continue                       # the method does not solve it
                    if m in ("gs", "jacobi", "gs9") and skip_gs_above is not None and n is not None \
                            and n > skip_gs_above:
                        continue
                    for w in (omegas if method.relaxed else [None]):
                        cases.append(Case(path, n, m, w, rep, goal))
    if not cases:
        raise LbbcError(f"methods: none of {', '.join(methods)} solves "
                        f"{', '.join(reps)}; expected a method of that representation")
    return cases


def _paper(table, method, size):
    row = table.get(method)
    return row[PAPER_SIZES.index(size)] if row and size in PAPER_SIZES else None


def row_for(case, arch, **measured):
    """A result row: the case, the paper's numbers (on its scenes and sizes) and what was
    measured."""
    row = dict.fromkeys(FIELDS)
    row.update(arch=arch, scene=Path(case.scene).stem, size=case.size, method=case.method,
               omega=case.omega, representation=case.representation, goal=case.goal)
    paper = (Path(case.scene).stem in PAPER_SCENES and case.representation == "temperature"
             and (case.omega == PAPER_OMEGA or case.method in ("gs", "jacobi")))
    if paper:
        row.update(paper_iterations=_paper(PAPER_ITERATIONS, case.method, case.size),
                   paper_max_error=_paper(PAPER_MAX_ERROR, case.method, case.size),
                   paper_seconds=_paper(PAPER_SECONDS, case.method, case.size))
    row.update(measured)
    return row


def reference(case):
    """The reference field of ``case`` (on the CPU, float64), independent of every method
    the bench times: one sparse LU solve (scipy's SuperLU) of the 5-point equations, of the
    temperature or of the complement ``w`` (walls 0, goal 1: the same equations with the
    fixed values ``1 - u``); for the log field ``log w`` where ``w`` is above
    ``LOG_REFERENCE_FLOOR``, ``-inf`` on the cells no path joins to the goal (a labelling,
    :func:`.label_regions`), and NaN -- not compared -- between."""
    from .scene import label_regions
    from .scene.regions import goal_connected

    from .solvers import get_method

    scene = case.load()
    if case.representation == "temperature":
        return _superlu(scene.kind, scene.values, scene.outside, get_method(case.method).system)
    w = _superlu(scene.kind, 1.0 - scene.values, 1.0 - scene.outside)
    if case.representation == "complement":
        return w
    joined = goal_connected(scene, label_regions(scene)) | (scene.kind != 0)
    with np.errstate(divide="ignore"):
        out = np.where(w > LOG_REFERENCE_FLOOR, np.log(np.maximum(w, 1e-300)), np.nan)
    return np.where(joined, out, -np.inf)


def _superlu(kind, values, outside, system="five-point"):
    """The field of ``system``'s equations (default the 5-point ones, :func:`.sparse.system_matrix`) by
    one sparse LU solve (scipy's SuperLU): free cells (``kind`` 0) the weighted mean of
    their neighbours, fixed cells and the outside at ``values`` and ``outside``."""
    from scipy.sparse.linalg import spsolve

    from .solvers.sparse import system_matrix

    a, rhs, index = system_matrix(kind, values, outside, system)
    free = index >= 0
    u = np.array(values, dtype=np.float64)
    u[free] = spsolve(a.tocsc(), rhs)
    return u


def field_error(u, ref, representation, scene):
    """``u`` against ``ref`` in the representation's norm: ``max |du|`` for the temperature,
    the largest relative error of ``w`` for the complement and the log field (cells where
    one is zero and the other not: infinite; the log reference's NaN cells, where ``w`` is
    too small for the LU solve's relative precision, are not compared)."""
    free = scene.kind == 0
    if representation == "log":
        free &= ~np.isnan(ref)
    u, ref = np.asarray(u, dtype=np.float64)[free], np.asarray(ref, dtype=np.float64)[free]
    if representation == "temperature":
        return float(np.abs(u - ref).max(initial=0.0))
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        if representation == "complement":
            zero = (u == 0) != (ref == 0)
            rel = np.where(ref > 0, np.abs(u - ref) / ref, 0.0)
        else:
            zero = np.isfinite(u) != np.isfinite(ref)
            rel = np.where(np.isfinite(ref), np.abs(np.expm1(u - ref)), 0.0)
    if zero.any() or np.isnan(rel).any():
        return float("inf")
    return float(rel.max(initial=0.0))


def _timed(case, scene, quiet, label):
    """One solve of ``case``: ``(result, set-up seconds)`` -- for the direct method a cold
    set-up, then the same goal again, whose time is the solve alone (None otherwise)."""
    from .solvers import direct, solve

    if case.method == "direct":
        direct.FACTORS.clear()
    with Progress(label, quiet=quiet) as bar:
        r = solve(scene, case.method, omega=case.omega, progress=bar.solver_callback(),
                  representation=case.representation)
    setup = None
    if case.method == "direct":
        again = solve(scene, "direct", representation=case.representation)
        setup = max(r.seconds - again.seconds, 0.0)
    return r, setup


def _fault(case, u, run):
    """Test-only: ``u`` spoiled where :data:`FAULT_VARIABLE` names the case's method (every
    run) or ``METHOD@K`` (its ``K``-th run only)."""
    fault = os.environ.get(FAULT_VARIABLE, "")
    method, _, at = fault.partition("@")
    if "~" in fault or method != case.method or (at and int(at) != run):
        return u
    return u * 1.5 if case.representation != "log" else u + 1.0


def _stall(case):
    """Test-only: ``METHOD~S`` in :data:`FAULT_VARIABLE` makes each run of that method take
    ``S`` seconds longer (a run its probe misjudged)."""
    import time

    method, _, seconds = os.environ.get(FAULT_VARIABLE, "").partition("~")
    if seconds and method == case.method:
        time.sleep(float(seconds))


def verdict(case, scene, r, ref, run=1):
    """``(error, why)`` of the result ``r`` of ``case``'s ``run``-th solve: its error against
    ``ref`` (:func:`reference`), and why it fails (``None`` when it passes): not converged,
    no reference, or an error above :data:`CHECK_BOUND`."""
    u = _fault(case, r.u, run)
    error = field_error(u, ref, case.representation, scene) if ref is not None else None
    bound = CHECK_BOUND[case.representation]
    if not r.converged:
        return error, f"not converged ({r.iterations} iterations, {r.criterion} {r.measure:.3g})"
    if error is None:
        return None, "no reference"
    if not error <= bound:
        return error, f"error {error:.3g} against the reference, more than {bound:g}"
    return error, None


def measure(case, arch, quiet=False, ref=None):
    """Solve ``case`` once on the current arch and check its field against ``ref``
    (:func:`reference`) before its time counts: ``(row, result, set-up seconds)``, a field
    that is wrong or did not converge a failed row with its error (and no time)."""
    import resource

    from .agents import percent_valid

    scene = case.load()
    r, setup = _timed(case, scene, quiet, _label(case, arch))
    common = dict(omega_used=r.omega, iterations=r.iterations, converged=r.converged,
                  max_change=r.max_change, compile_seconds=r.compile_seconds,
                  peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    error, why = verdict(case, scene, r, ref)
    if why is not None:
        return row_for(case, arch, status=f"failed: {why}", error=error, check="failed",
                       **common), r, setup
    history = np.asarray(r.history, dtype=np.float64)
    if len(history) > HISTORY_POINTS:            # for the figure: at most HISTORY_POINTS
        history = history[np.unique(np.geomspace(1, len(history), HISTORY_POINTS).astype(int) - 1)]
    row = row_for(case, arch, status="ok", error=error, check="ok",
                  percent_valid=percent_valid(scene, r.u, case.representation),
                  history=[float(v) for v in history], **common)
    return _with_times(row, [(r.seconds, setup)], r), r, setup


def _label(case, arch):
    return f"{arch} {Path(case.scene).stem} {case.size or ''} {case.method} omega={case.omega}"


def _with_times(row, samples, r):
    """``row`` with the medians (and spread) of its ``samples`` ``(seconds, set-up)``."""
    import resource

    seconds = statistics.median(t for t, _ in samples)
    setups = [u for _, u in samples if u is not None]
    setup = statistics.median(setups) if setups else None
    solve_seconds = seconds - (setup or 0.0)
    per = (1e9 * solve_seconds / (r.iterations * r.free_cells)
           if r.iterations and r.free_cells else None)
    return row | dict(seconds=seconds, seconds_min=min(t for t, _ in samples),
                      seconds_max=max(t for t, _ in samples), setup_seconds=setup,
                      repeats=len(samples), ns_per_cell_update=per,
                      cell_updates_per_second=(r.iterations * r.free_cells / seconds
                                               if seconds and r.iterations else None),
                      peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def _worker(arch):
    """Child process: read ``{"cases", "repeats", "quiet", "references", "budget"}`` on
    stdin and print ``ROW`` lines, round-robin: every case once (checked), then again for
    each further repeat, each time the case's row with its times so far (``index`` says
    which case; a later line replaces an earlier one).  ``arch`` ``reference``: compute the
    references and save them, one ``.npy`` per field, under the job's ``references``
    folder."""
    import time

    from . import backend

    job = json.load(sys.stdin)
    cases = [Case(**c) for c in job["cases"]]
    folder = Path(job["references"])
    if arch == "reference":
        backend.init("cpu")
        for k, c in enumerate(cases):
            f = folder / f"{_field_name(c)}.npy"
            if not f.exists():
                np.save(f, reference(c))
            print("ROW " + json.dumps({"index": k}), flush=True)
        return
    backend.init(arch)
    t0, spent = time.perf_counter(), {}
    rows, samples = [None] * len(cases), [[] for _ in cases]
    ahead, probe_seconds = _probe(cases)
    runs = [e * (job["repeats"] if e <= REPEAT_BELOW_SECONDS else 1) for e in ahead]
    print("EST " + json.dumps({"seconds": sum(runs) + probe_seconds, "runs": len(cases),
                               "probe_seconds": probe_seconds, "estimates": ahead}), flush=True)
    for rep in range(job["repeats"]):
        for k, c in enumerate(cases):
            if rep and (rows[k]["status"] != "ok" or rows[k]["seconds"] > REPEAT_BELOW_SECONDS):
                continue                             # failed, skipped, or too long to repeat
            left = job["budget"] - (time.perf_counter() - t0) if job["budget"] else None
            guess = _estimate(spent, c)
            guess = ahead[k] if guess is None else guess
            if left is not None and guess is not None and guess > left:
                if not rep:
                    rows[k] = row_for(c, arch, status=f"skipped: --budget (estimated "
                                                      f"{guess:.3g} s, {max(left, 0):.3g} s left)",
                                      estimate_seconds=ahead[k])
                    print("ROW " + json.dumps(rows[k] | {"index": k}), flush=True)
                continue
            try:
                f = folder / f"{_field_name(c)}.npy"
                ref = np.load(f) if f.exists() else None
                _stall(c)
                if not rep:
                    rows[k], r, setup = measure(c, arch, job["quiet"], ref)
                    rows[k]["estimate_seconds"] = ahead[k]
                else:                                # every repeat checked as the first
                    scene = c.load()
                    r, setup = _timed(c, scene, job["quiet"], _label(c, arch))
                    error, why = verdict(c, scene, r, ref, run=rep + 1)
                    if why is not None:                  # no time: a failed row
                        rows[k] = row_for(c, arch, status=f"failed: repeat {rep + 1}: {why}",
                                          check="failed", error=error, omega_used=r.omega,
                                          iterations=r.iterations, converged=r.converged,
                                          max_change=r.max_change, estimate_seconds=ahead[k])
                if rows[k]["status"] == "ok":
                    samples[k].append((r.seconds, setup))
                    rows[k] = _with_times(rows[k], samples[k], r)
                    spent[(c.method, c.representation)] = (r.seconds, _cells(c))
            except LbbcError as e:
                rows[k] = row_for(c, arch, status=f"failed: {e}", estimate_seconds=ahead[k])
            print("ROW " + json.dumps(rows[k] | {"index": k}), flush=True)


def _cells(case):
    return _open_cells(case.scene, case.size)


@functools.lru_cache(maxsize=None)
def _open_cells(path, size):
    """The open cells of an input at a size (loaded once per worker: a goal changes none)."""
    from .scene import WALL, load_scene

    return int(np.count_nonzero(load_scene(path, size=size).kind != WALL))


def _estimate(spent, case):
    """Seconds one run of ``case`` may take, from the last run of its method and
    representation (scaled by its method's growth, :attr:`.Method.growth`); None when none
    ran."""
    if (case.method, case.representation) not in spent:
        return None
    seconds, cells = spent[(case.method, case.representation)]
    return _scaled(seconds, case, _cells(case) / max(cells, 1))


def _scaled(seconds, case, ratio):
    from .solvers import get_method

    return seconds * ratio ** get_method(case.method).growth


#: The side of the open square map on which each method, representation and omega of a
#: bench is solved once before the runs: what the before-run estimate scales up.
PROBE_SIZE = 48


def _probe(cases):
    """Before-run estimates: the seconds of each case, from its method, representation and
    omega solved on a ``PROBE_SIZE``^2 open map (twice: the first compiles their kernels,
    the second is timed), scaled to the case's cells by its method's growth; and the
    probe's seconds."""
    import time

    from .scene import WALL, SceneBuilder

    t0 = time.perf_counter()
    scene = SceneBuilder(PROBE_SIZE).outer_wall().build().with_goal((PROBE_SIZE // 2,) * 2)
    cells = int(np.count_nonzero(scene.kind != WALL))
    seconds = {}
    for c in cases:
        key = (c.method, c.representation, str(c.omega))
        if key not in seconds:                       # the second of two: warm
            seconds[key] = min(_timed(c, scene, True, "probe")[0].seconds for _ in range(2))
    out = [_scaled(seconds[(c.method, c.representation, str(c.omega))], c, _cells(c) / cells)
           for c in cases]
    return out, time.perf_counter() - t0


def _field_name(case):
    import hashlib

    return hashlib.sha1(json.dumps(case.field_key).encode()).hexdigest()[:20]


def _run_arch(arch, cases, job, quiet, on_row, on_estimate=None):
    """Run ``cases`` in a child process for ``arch`` (``reference``: the CPU child that
    computes the references); rows of what it could not finish say why; its before-run
    estimate goes to ``on_estimate``.  Interrupting kills the child and re-raises."""
    from .backend import probe

    info = probe("cpu" if arch == "reference" else arch)
    if not info["available"]:
        for c in cases:
            on_row(row_for(c, arch, status=f"unavailable: {info['reason']}"))
        return
    job = json.dumps(job | {"cases": [asdict(c) for c in cases], "quiet": quiet})
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # stderr goes to a file, never a pipe: a pipe nobody reads while stdout streams would
    # fill and stall the child (and so this loop) once it held 64 KiB of progress lines
    budget = json.loads(job).get("budget")
    with tempfile.TemporaryFile("w+") as log:
        child = subprocess.Popen([sys.executable, "-m", "lbbc_taichi.bench", arch],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=log if quiet else None, text=True, env=env)
        seen, stopped, timer, ahead = set(), threading.Event(), None, [None] * len(cases)

        def stop():                         # the budget is a bound: a run past it is ended
            stopped.set()
            child.kill()
        try:
            child.stdin.write(job)
            child.stdin.close()
            for line in child.stdout:
                if not line.endswith("\n"):         # cut short: the budget ended the child
                    continue
                if line.startswith("ROW "):
                    row = json.loads(line[4:])
                    seen.add(row["index"])
                    on_row(row)
                elif line.startswith("EST "):
                    est = json.loads(line[4:])
                    ahead = est.get("estimates", ahead)
                    if budget:                  # the budget counts from the probe's start
                        timer = threading.Timer(max(budget - est["probe_seconds"], 0.0), stop)
                        timer.daemon = True
                        timer.start()
                    if on_estimate is not None:
                        on_estimate(arch, est)
            code = child.wait()
        except BaseException:
            child.kill()
            child.wait()
            raise
        finally:
            if timer is not None:
                timer.cancel()
        log.seek(0)
        err = log.read() if quiet else ""
    done = len(seen)
    if done < len(cases):
        if stopped.is_set():
            for k, c in enumerate(cases[done:], done):
                on_row(row_for(c, arch, status=f"skipped: --budget (the arch's {budget:g} s ran "
                                               "out during its runs)", estimate_seconds=ahead[k]))
            return
        if code < 0:
            why = f"crashed ({signal.Signals(-code).name})"
        else:
            last = [ln for ln in err.strip().splitlines() if ln.strip()][-1:] or [f"exit code {code}"]
            why = f"failed ({last[0].strip()[:200]})"
        for c in cases[done:]:
            on_row(row_for(c, arch, status=f"unavailable: {why}"))


def run(cases, archs=("cpu",), repeats=3, out=None, quiet=False, budget=None):
    """Run the bench: the references first (a CPU child), then each arch's child; with
    ``out``, results are (re)written there after every row.  Each arch's child first probes
    every method (:func:`_probe`) and says on stderr how long its runs should take;
    ``budget`` (seconds per arch, the probe included) skips a case whose estimate (from the
    probe, then from its method's last run) would not fit, in a row that says so, and is a
    bound: a child still running when it runs out is ended, the cases it had not finished
    once are rows that say so, and those it had keep the repeats they had.

    Returns
    -------
    list of dict
        One row per arch and case (see ``FIELDS``).
    """
    rows = []
    total = len(cases) * len(archs)
    bar = Progress("bench", total=total * repeats, quiet=quiet, delay=0.0)
    lines = [0]
    distinct = list({c.field_key: c for c in cases}.values())
    refs = Progress("bench: references", total=len(distinct), quiet=quiet, delay=0.0)
    made = []

    def on_reference(row):
        if row.get("status", "").startswith("unavailable"):
            raise LbbcError(f"bench: the references: {row['status']}")
        made.append(row)
        refs.update(len(made))

    where = {}

    def on_estimate(arch, est):
        if not quiet:
            fits = ("" if budget is None else
                    f"; --budget {budget:g} s" + (" skips what would not fit"
                                                  if est["seconds"] > budget else ""))
            print(f"bench: {arch}: about {est['seconds']:.3g} s for {est['runs']} runs "
                  f"(estimated from each method solved on a {PROBE_SIZE}x{PROBE_SIZE} "
                  f"map, {est['probe_seconds']:.2g} s){fits}", file=sys.stderr, flush=True)

    def on_row(row):                             # a later row of a case replaces its earlier
        key = (row["arch"], row.pop("index", None))
        if key[1] is not None and key in where:
            rows[where[key]] = row
        else:
            where[key] = len(rows)
            rows.append(row)
        if out is not None:
            write_results(rows, out, figures=False)
        lines[0] += 1
        bar.update(lines[0], f"{row['arch']} {row['scene']} {row['size'] or ''} "
                              f"{row['representation']} {row['method']} {row['omega']}: "
                              f"{row['iterations'] if row['status'] == 'ok' else row['status']}")

    with tempfile.TemporaryDirectory(prefix="lbbc-bench-") as folder:
        try:
            _run_arch("reference", distinct, {"references": folder, "repeats": 1,
                                              "budget": None}, quiet, on_reference)
            refs.close()
            for arch in archs:
                _run_arch(arch, cases, {"references": folder, "repeats": repeats,
                                        "budget": budget}, quiet, on_row, on_estimate)
        finally:
            refs.close()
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
    rows = [r for r in rows if r["size"] is not None and r["representation"] == "temperature"]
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


def rows_markdown(rows):
    """Every row of a bench and its checks, one table per arch."""
    out = ["# Bench rows, each checked before it was timed", "",
           "*error*: against the reference (one SuperLU solve of the temperature or the "
           "complement; the log field's compared where w > 1e-250), every run's, `max |du|` "
           "or the largest relative error of "
           f"`w`; a row counts only below {', '.join(f'{k} {v:g}' for k, v in CHECK_BOUND.items())}. "
           "*% valid*: the cells whose plain descent reaches the goal. Seconds are medians of "
           "the runs a row counts, its *repeats* (fewer than asked where a run took over "
           f"{REPEAT_BELOW_SECONDS:g} s or --budget left no room for another); "
           "*set-up*: the direct method's factorization, apart from its solve; compile apart. "
           "Repeats run round-robin: every case once, then again. Omega only for the families "
           "that relax; every other method runs once.", ""]
    for arch in dict.fromkeys(r["arch"] for r in rows):
        out += [f"## {arch}", "",
                "| input | goal | representation | method | omega | status | iterations | "
                "error | check | % valid | set-up s | solve s | seconds min-max (repeats) | "
                "compile s | ns / cell-update | peak MiB |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["arch"] != arch:
                continue
            name = r["scene"] + (f" {r['size']}" if r["size"] else "")
            goal = "-" if r["goal"] is None else f"({r['goal'][0]}, {r['goal'][1]})"
            w = ("-" if r["omega"] is None else
                 f"auto ({_fmt(r['omega_used'], '.4f')})" if r["omega"] == "auto" else r["omega"])
            status = r["status"] if r["status"] == "ok" else r["status"].replace("|", "/")
            solve = (r["seconds"] - (r["setup_seconds"] or 0.0)) if r["seconds"] is not None else None
            spread = (f"{r['seconds_min']:.3f}-{r['seconds_max']:.3f} ({r['repeats']})"
                      if r.get("seconds_min") is not None else "-")
            out.append(f"| {name} | {goal} | {r['representation']} | {r['method']} | {w} | "
                       f"{status} | {_fmt(r['iterations'], 'd')} | {_fmt(r['error'], '.2g')} | "
                       f"{r['check'] or '-'} | {_fmt(r['percent_valid'], '.1f')} | "
                       f"{_fmt(r['setup_seconds'], '.3f')} | {_fmt(solve, '.3f')} | {spread} | "
                       f"{_fmt(r['compile_seconds'], '.2f')} | {_fmt(r['ns_per_cell_update'], '.1f')} | "
                       f"{_fmt(r['peak_mib'], '.0f')} |")
        out.append("")
    return "\n".join(out)


def fig2_rows(rows, omega):
    """``{method, size, iterations}`` of the ok rows at ``omega`` (gs at any), first arch and scene."""
    ok = [r for r in rows if r["status"] == "ok" and r["size"] is not None
          and r["representation"] == "temperature"]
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
    written = [out / "bench.csv", out / "bench.json", out / "table1.md", out / "rows.md"]
    write_text(written[0], to_csv(rows))
    write_text(written[1], json_text(rows))
    write_text(written[2], table1_markdown(rows))
    write_text(written[3], rows_markdown(rows))
    if figures and any(r["status"] == "ok" for r in rows):
        for ext in ("png", "svg"):
            written.append(plot.save_seconds_by_method(rows, out / f"seconds-by-method.{ext}"))
            written.append(plot.save_residual_vs_seconds(rows, out / f"residual-vs-seconds.{ext}"))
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
