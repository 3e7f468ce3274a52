"""Benchmark suites on a Dask cluster: many maps' scenarios, several cases, rows never lost.

A suite file (TOML; paths relative to it)::

    batch = 64                             # optional: goals per task (default 64)
    seed = 0                               # optional: the agents' seed

    [[maps]]
    map = "maps/arena2.map"
    scen = "maps/arena2.map.scen"
    limit = 50                             # optional: the first K queries
    # queries = [0, 500]                   # or: indices first <= i < stop
    # sample = 100                         # or: K queries drawn with seed
    # buckets = [10, 20]                   # optional: buckets low..high

    [cases]                                # optional
    controllers = ["lbbc", "descent"]      # default ["lbbc"]
    representations = ["log"]              # default: the planning default
    methods = ["direct"]                   # default: the representation's
    paths = ["grid", "smooth", "taut"]     # default ["grid"]: the walk only; "smooth" adds
                                           # each query's streamline, "taut" it shortened
    moves = [8, 4]                         # default [8]: the walk's model; 4 (up, down,
                                           # left, right) is measured against 4-connected
                                           # shortest paths, not the .scen's octile ones

One task is one map, one batch of its goals and one case (controller, representation,
method, paths, moves): it solves the batch's fields with :func:`solve_many`, plans their queries and
returns one row per query.  The client writes each finished task's rows atomically to
``DIR/rows/<task>-<digest>.jsonl``; a rerun skips the tasks whose file is there and checks,
so an interrupted suite resumes, and a task is idempotent, so when a worker dies and Dask
runs its task again elsewhere, no row is duplicated.  Maps travel as arrays, never as paths.

A task's digest names everything its rows depend on (:func:`task_digest`): the map's
content, the queries (their indices, starts, goals and optimal lengths), the case, the plan
and solve parameters (the seed) and the package version.  A rows file is taken only when
its header holds the task's digest and its rows are exactly the task's queries, in order.
A changed suite therefore reruns what changed and keeps the old rows apart: files of other
digests stay in ``rows/`` and are never read (the summary counts them as ``stale_files``).
"""

import hashlib
import json
import math
import os
import signal
import threading
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .errors import LbbcError
from .files import atomic_path, json_text, write_text
from .representation import DEFAULT, check_representation
from .provenance import code_digest
from .scene.model import map_digest
from .validation import SEED_LIMIT, is_integer, positive
from .version import __version__

TOP_KEYS = {"maps", "cases", "batch", "seed"}
MAP_KEYS = {"map", "scen", "limit", "queries", "sample", "buckets"}
CASE_KEYS = {"controllers", "representations", "methods", "paths", "moves"}
#: The ``paths`` a case may ask for: the grid walk alone, or with its streamline, or with
#: the streamline pulled taut (rows gain ``smooth_*`` and ``smooth_ratio``).
PATHS = ("grid", "smooth", "taut")
#: A row's keys that name its case (:attr:`Case.columns`).
CASE_COLUMNS = ("controller", "representation", "method", "paths", "moves")
#: Goals per task unless the suite says otherwise.
BATCH = 64
#: Times a task the scheduler cancelled (its worker died with its map's data) is resubmitted.
TASK_RETRIES = 3
#: The keys every row holds first.
ROW_KEYS = ("map", "query", "controller", "representation", "method", "paths", "moves", "status",
            "length",
            "ratio", "optimal", "clearance", "turns", "steps", "seconds")


class Case(NamedTuple):
    """What a task plans with: the controller, the field's representation and method (None:
    the representation's default), the paths kept (:data:`PATHS`) and the walk's model."""

    controller: str
    representation: str
    method: str | None
    paths: str
    moves: int = 8

    @property
    def columns(self):
        """The case as its rows name it (``method`` "default" for None)."""
        return (self.controller, self.representation, self.method or "default", self.paths,
                self.moves)


@dataclass(frozen=True)
class Task:
    """One map's batch of goals under one case; ``groups`` as :func:`.scenarios.by_goal`."""

    key: str
    map_name: str
    case: tuple
    groups: tuple
    digest: str = ""

    @property
    def queries(self):
        return sum(len(members) for _, members in self.groups)

    @property
    def indices(self):
        """The task's query indices, in the order of its rows."""
        return [k for _, members in self.groups for k, _ in members]


def read_suite(path, moves=None):
    """``(maps, cases, batch, seed)`` of a suite file, every key checked: ``maps`` a list of
    ``(name, scene, [(index, Scenario), ...])``, ``cases`` of :class:`Case`; ``moves``, when
    given, replaces the file's ``cases.moves`` (``lbbc suite --moves``).  Errors name the
    file and the key."""
    path = Path(path)
    data = _read_toml(path)

    def fail(key, expected):
        raise LbbcError(f"{path}: {key}: {expected}")

    for key in set(data) - TOP_KEYS:
        fail(key, f"unknown key; expected one of {', '.join(sorted(TOP_KEYS))}")
    batch, seed = data.get("batch", BATCH), data.get("seed", 0)
    for key, value, low in (("batch", batch, 1), ("seed", seed, 0)):
        if not is_integer(value) or not low <= value < SEED_LIMIT:
            fail(key, f"expected an integer >= {low}, got {value!r}")
    entries = data.get("maps")
    if not isinstance(entries, list) or not entries or not all(isinstance(m, dict) for m in entries):
        fail("maps", "expected at least one [[maps]] table")
    lists = _case_lists(data.get("cases", {}), moves, fail)
    maps = [_map_entry(path, f"maps[{k}]", entry, seed, fail) for k, entry in enumerate(entries)]
    names = [m[0] for m in maps]
    if len(set(names)) != len(names):
        fail("maps", "a map appears twice; expected each map once (merge its selections)")
    cases = [Case(c, r, m, p, v) for c in lists["controllers"] for r in lists["representations"]
             for m in lists["methods"] for p in lists["paths"] for v in lists["moves"]]
    return maps, cases, batch, seed


def _read_toml(path):
    """The suite file's tables, or a one-line error naming the file."""
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise LbbcError(f"{path}: no such file; expected a suite file (TOML)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise LbbcError(f"{path}: cannot read the file ({e}); expected a suite file (TOML)") from None
    except tomllib.TOMLDecodeError as e:
        raise LbbcError(f"{path}: not valid TOML ({e}); expected a suite file") from None


def _case_lists(cases, moves, fail):
    """The ``[cases]`` table's lists (``controllers``, ``representations``, ``methods``,
    ``paths``, ``moves``), each checked; ``moves`` given replaces the file's."""
    from .agents import CONTROLLERS
    from .agents.conflicts import check_moves
    from .solvers import get_method

    if not isinstance(cases, dict):
        fail("cases", "expected a [cases] table")
    for key in set(cases) - CASE_KEYS:
        fail(f"cases.{key}", f"unknown key; expected one of {', '.join(sorted(CASE_KEYS))}")
    lists = {}
    for key, default in (("controllers", ["lbbc"]), ("representations", [DEFAULT]),
                         ("methods", [None]), ("paths", ["grid"]), ("moves", [8])):
        value = cases.get(key, default)
        if not isinstance(value, list) or not value:
            fail(f"cases.{key}", f"expected a non-empty list, got {value!r}")
        lists[key] = value
    for c in lists["controllers"]:
        if c not in CONTROLLERS:
            fail("cases.controllers", f"unknown controller {c!r}; expected {', '.join(CONTROLLERS)}")
    for v in lists["paths"]:
        if v not in PATHS:
            fail("cases.paths", f"unknown paths {v!r}; expected {', '.join(PATHS)}")
    if moves is not None:
        lists["moves"] = [moves]
    try:
        lists["moves"] = [check_moves(v) for v in lists["moves"]]
    except LbbcError as e:
        fail("cases.moves", str(e).removeprefix("moves: "))
    try:
        for r in lists["representations"]:
            check_representation(r)
        for m in lists["methods"]:
            if m is not None:
                get_method(m)
    except LbbcError as e:
        fail("cases", str(e))
    return lists


def _map_entry(path, where, entry, seed, fail):
    """One ``[[maps]]`` table read: ``(name, scene, [(index, Scenario), ...])``, its files
    relative to the suite file's folder, its selection of queries checked."""
    from .scenarios import select_queries
    from .scene import load_scenarios, load_scene

    for key in set(entry) - MAP_KEYS:
        fail(f"{where}.{key}", f"unknown key; expected one of {', '.join(sorted(MAP_KEYS))}")
    for key in ("map", "scen"):
        if not isinstance(entry.get(key), str):
            fail(f"{where}.{key}", "expected a path relative to the suite file")
    map_path, scen_path = path.parent / entry["map"], path.parent / entry["scen"]
    if not map_path.is_file():
        fail(f"{where}.map", f"{entry['map']!r} does not exist (looked for {map_path})")
    scene = load_scene(map_path)
    other = {q.map_name for q in load_scenarios(scen_path)} - {map_path.name}
    if other:
        fail(f"{where}.scen", f"its queries are for {sorted(other)[0]!r}; expected {map_path.name!r}")
    every = load_scenarios(scen_path, shape=scene.shape)
    spans = {}
    for key in ("queries", "buckets"):
        value = entry.get(key)
        if value is not None and (not isinstance(value, list) or len(value) != 2
                                  or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            fail(f"{where}.{key}", f"expected [first, stop] integers, got {value!r}")
        spans[key] = tuple(value) if value is not None else None
    if not every:
        fail(f"{where}.scen", "the file holds no queries; expected at least one")
    try:
        picked = select_queries(every, limit=entry.get("limit"), sample=entry.get("sample"),
                                seed=seed, buckets=spans["buckets"], index=spans["queries"])
    except LbbcError as e:
        fail(where, str(e))
    return map_path.name, scene, [(int(i), every[i]) for i in picked]


def task_digest(map_hash, case, groups, seed):
    """A hex digest of everything a task's rows depend on: the map's cells (``map_hash``,
    :func:`map_digest`), each query (index, start, goal, optimal length), the case, the seed,
    the package version and its source's digest (:func:`.provenance.code_digest`)."""
    h = hashlib.sha256(map_hash.encode())
    h.update(json.dumps({"case": list(case), "seed": seed, "version": __version__,
                         "code": code_digest(),
                         "queries": [[k, list(q.start), list(q.goal), q.optimal_length]
                                     for _, members in groups for k, q in members]}).encode())
    return h.hexdigest()


def tasks_of(maps, cases, batch, seed=0):
    """Every task of a suite, keyed
    ``<map>-<controller>-<representation>-<method>-<paths>-m<moves>-bNNNN``,
    each with its :func:`task_digest`."""
    from .scenarios import by_goal

    out = []
    for name, scene, selected in maps:
        groups = by_goal([k for k, _ in selected], [q for _, q in selected])
        map_hash = map_digest(scene.kind)
        for case in cases:
            for b in range(0, len(groups), batch):
                key = "-".join([Path(name).stem, *case.columns[:4], f"m{case.moves}",
                                f"b{b // batch:04d}"])
                part = tuple(groups[b:b + batch])
                out.append(Task(key, name, case, part,
                                task_digest(map_hash, case, part, seed)))
    return out


def run_task(kind, name, task, seed, threads=None):
    """A task's rows (runs on a worker): ``kind`` the map's cell kinds."""
    from . import backend
    from .scenarios import plan_groups
    from .scene import WALL, Scene

    backend.init("cpu", threads=threads)
    t0 = time.perf_counter()
    scene = Scene(kind, np.where(kind == WALL, 1.0, 0.0), name=Path(name).stem)
    case = task.case
    rows = plan_groups(scene, list(task.groups), controller=case.controller, method=case.method,
                       seed=seed, representation=case.representation,
                       smooth=case.paths != "grid", shorten=case.paths == "taut",
                       moves=case.moves)
    seconds = (time.perf_counter() - t0) / max(len(rows), 1)
    return [{"map": name, **dict(zip(CASE_COLUMNS, case.columns)), "seconds": seconds} | row
            for row in rows]


def _rows_file(out, task):
    return Path(out) / "rows" / f"{task.key}-{task.digest[:16]}.jsonl"


def _checked_rows(out, task):
    """``task``'s rows from its file, or ``None`` unless the file is there whole (it is
    written whole or not at all), its header holds the task's digest and its rows are the
    task's queries, in order, under the task's case."""
    f = _rows_file(out, task)
    if not f.is_file():
        return None
    try:
        with open(f) as fh:
            header, *rows = [json.loads(line) for line in fh]
    except (ValueError, OSError):
        return None
    case = (task.map_name, *task.case.columns)
    if (not isinstance(header, dict) or header.get("digest") != task.digest
            or [r.get("query") for r in rows] != task.indices
            or any(tuple(r.get(k) for k in ("map",) + CASE_COLUMNS) != case for r in rows)):
        return None
    return rows


def _done(out, task):
    """Whether ``task``'s rows are all on disk and check (:func:`_checked_rows`)."""
    return _checked_rows(out, task) is not None


def _write_rows(out, task, rows):
    with atomic_path(_rows_file(out, task)) as tmp:
        with open(tmp, "w") as fh:
            fh.write(json_text({"task": task.key, "digest": task.digest,
                                "queries": task.indices}, indent=None) + "\n")
            for row in rows:
                fh.write(json_text({k: row.get(k) for k in ROW_KEYS} | row, indent=None) + "\n")


def _client(scheduler, workers):
    """``(client, cluster or None, threads)``: a LocalCluster of ``workers`` processes, or a
    running scheduler's address; ``threads`` is Taichi's thread count per local worker."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise LbbcError("scheduler: lbbc suite needs dask[distributed]; expected "
                        "pip install 'lbbc-taichi[suite]'") from None
    if scheduler == "local":
        workers = workers or max(1, (os.cpu_count() or 1))
        # The worker processes start with Ctrl-C ignored (a disposition a child inherits, and
        # Python keeps): the terminal's SIGINT reaches the whole process group, and only this
        # process is to stop, closing the cluster, not every worker with its traceback.
        main = threading.current_thread() is threading.main_thread()   # (signals: there only)
        before = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=50)
        finally:
            if main:
                signal.signal(signal.SIGINT, before)
        return Client(cluster), cluster, max(1, (os.cpu_count() or 1) // workers)
    if not scheduler.startswith("tcp://"):
        raise LbbcError(f"scheduler: expected 'local' or tcp://HOST:PORT, got {scheduler!r}")
    try:
        return Client(scheduler, timeout="10s"), None, None
    except (OSError, TimeoutError) as e:
        raise LbbcError(f"scheduler: cannot reach {scheduler} ({str(e).splitlines()[0][:120]}); "
                        "expected a running 'dask scheduler'") from None


def _package_version():
    return f"{__version__} (code {code_digest()})"


def _check_workers(client):
    """Every worker imports this package, of the same version and source: else a one-line
    error naming the worker."""
    try:
        versions = client.run(_package_version)
    except Exception as e:                                  # a worker's ImportError, pickled
        raise LbbcError(f"scheduler: a worker cannot import lbbc_taichi ({type(e).__name__}: "
                        f"{str(e)[:100]}); expected the package on every worker") from None
    if not versions:
        raise LbbcError("scheduler: the cluster has no workers; expected at least one")
    here = _package_version()
    for worker, version in versions.items():
        if version != here:
            raise LbbcError(f"scheduler: worker {worker} has lbbc_taichi {version}; expected "
                            f"{here}, as here")


def run_suite(path, *, scheduler="local", workers=None, out="lbbc-suite", progress=None,
              moves=None):
    """Run the suite file ``path`` on a Dask cluster; rows under ``out/rows``, then
    ``summary.json``, ``summary.md`` and ``ratios.png`` in ``out``.

    Parameters
    ----------
    scheduler : "local" or "tcp://HOST:PORT"
        ``local`` starts a LocalCluster of ``workers`` processes (default: one per core).
    progress : callable, optional
        ``progress(event, info)``: ``"plan"`` (sizes, before the start), ``"cluster"``
        (the dashboard), ``"task"`` (done, total, queries per second).
    moves : {8, 4}, optional
        Every case's model, in place of the file's ``cases.moves``.

    Returns
    -------
    dict
        The summary (also in ``summary.json``).
    """
    maps, cases, batch, seed = read_suite(path, moves=moves)
    if workers is not None:
        workers = positive(workers, "workers")
    tasks = tasks_of(maps, cases, batch, seed)
    todo = [t for t in tasks if not _done(out, t)]
    largest = max(s.kind.size for _, s, _ in maps)
    plan_info = {"maps": len(maps), "cases": len(cases), "tasks": len(tasks), "to_run": len(todo),
                 "queries": sum(t.queries for t in tasks),
                 "memory_per_task_mib": math.ceil(largest * 64 * batch / 2**20) + 200}
    kinds = {name: scene.kind for name, scene, _ in maps}
    started = time.perf_counter()
    if not todo and progress:
        progress("plan", plan_info)
    if todo:
        from concurrent.futures import CancelledError

        from dask.distributed import as_completed

        client, cluster, threads = _client(scheduler, workers)
        try:
            _check_workers(client)                  # every error before the first line out
            if progress:
                progress("plan", plan_info)
                progress("cluster", {"dashboard": client.dashboard_link,
                                     "workers": len(client.scheduler_info()["workers"])})
            shared = {name: client.scatter(kind, broadcast=True) for name, kind in kinds.items()}
            futures = {client.submit(run_task, shared[t.map_name], t.map_name, t, seed, threads,
                                     key=f"lbbc-{t.key}", pure=False): t for t in todo}
            done_queries, tries, k = 0, {}, 0
            pending = as_completed(futures)
            for future in pending:
                task = futures[future]
                try:
                    rows = future.result()
                except CancelledError:
                    # a worker that died can take a map's scattered copy with it, and the
                    # scheduler forgets the tasks that needed it: scatter it again, resubmit
                    tries[task.key] = tries.get(task.key, 0) + 1
                    if tries[task.key] > TASK_RETRIES:
                        raise
                    shared[task.map_name] = client.scatter(kinds[task.map_name], broadcast=True)
                    again = client.submit(run_task, shared[task.map_name], task.map_name, task,
                                          seed, threads, key=f"lbbc-{task.key}-{tries[task.key]}",
                                          pure=False)
                    futures[again] = task
                    pending.add(again)
                    continue
                k += 1
                _write_rows(out, task, rows)
                done_queries += task.queries
                if progress:
                    elapsed = time.perf_counter() - started
                    progress("task", {"done": k, "total": len(todo),
                                      "queries_per_second": done_queries / max(elapsed, 1e-9)})
        finally:
            _close(client, cluster)
    summary = summarise(out, tasks, plan_info, time.perf_counter() - started)
    return summary


def _close(client, cluster):
    """Close the client and the local cluster quietly: after a Ctrl-C, Dask's own logs of
    the tasks it cancels are not the user's news (the rows written so far are kept)."""
    import logging

    quiet = {name: logging.getLogger(name).level for name in ("distributed", "tornado", "asyncio")}
    for name in quiet:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    try:
        client.close()
        if cluster is not None:
            cluster.close()
    finally:
        for name, level in quiet.items():
            logging.getLogger(name).setLevel(level)


def read_rows(out, tasks):
    """Every row of ``tasks`` from ``out/rows``, in task order; a file that does not check
    (:func:`_checked_rows`) is a one-line error."""
    rows = []
    for t in tasks:
        got = _checked_rows(out, t)
        if got is None:
            raise LbbcError(f"{_rows_file(out, t)}: rows: expected the rows of task {t.key} "
                            f"(digest {t.digest[:16]}), whole; rerun the suite")
        rows += got
    return rows


def summarise(out, tasks, plan_info, seconds):
    """``summary.json``, ``summary.md`` and ``ratios.png`` from the rows on disk."""
    from .scenarios import summarise as totals

    rows = read_rows(out, tasks)
    groups = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in ("map",) + CASE_COLUMNS), []).append(r)
    entries = []
    for key, rs in groups.items():
        t = totals(rs)
        entries.append(dict(zip(("map",) + CASE_COLUMNS, key)) | t | {
                        "queries_per_second": len(rs) / max(sum(r["seconds"] for r in rs), 1e-9)})
    current = {_rows_file(out, t).name for t in tasks}
    stale = sorted(f.name for f in (Path(out) / "rows").glob("*.jsonl") if f.name not in current)
    summary = {"plan": plan_info, "wall_seconds": seconds, "rows": len(rows), "cases": entries,
               "stale_files": len(stale)}
    write_text(Path(out) / "summary.json", json_text(summary))
    fmt = (lambda v: "-" if v is None else f"{v:.4f}")
    lines = ["# Suite summary", "", f"{len(rows)} rows from {len(tasks)} tasks; this run took "
             f"{seconds:.1f} s wall.", "",
             "| map | controller | representation | method | paths | moves | queries | reached % | "
             "unreachable reported | median ratio | p90 ratio | curves reached | curve median "
             "ratio | curve p90 ratio | queries/s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in entries:
        curve = (f"{e['smooth_reached']} | {fmt(e['smooth_median_ratio'])} | "
                 f"{fmt(e['smooth_p90_ratio'])}" if "smooth_reached" in e else "- | - | -")
        lines.append(f"| {e['map']} | {e['controller']} | {e['representation']} | {e['method']} | "
                     f"{e['paths']} | {e['moves']} | "
                     f"{e['queries']} | {e['reached_percent']:.1f} | {e['unreachable_reported']}/"
                     f"{e['unreachable_queries']} | {fmt(e['median_ratio'])} | {fmt(e['p90_ratio'])} | "
                     f"{curve} | {e['queries_per_second']:.1f} |")
    lines += ["", "![length ratios](ratios.png)", ""]
    write_text(Path(out) / "summary.md", "\n".join(lines))
    from .plot import save_ratios

    def ratios(e):                               # a curve case plots its curves' ratios
        key = "ratio" if e["paths"] == "grid" else "smooth_ratio"
        return [r[key] for r in groups[tuple(e[k] for k in ("map",) + CASE_COLUMNS)]
                if r[key] is not None]

    save_ratios({f"{e['map']}\n{e['controller']}, {e['representation']}, {e['method']}, "
                 f"{e['paths']}, {e['moves']}-connected": ratios(e) for e in entries},
                Path(out) / "ratios.png")
    return summary
