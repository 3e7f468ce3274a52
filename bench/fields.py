"""A map's set-up and its goals' fields against the peers a user would pick, and map edits
against a cold set-up.

    python bench/fields.py [--goals 64] [--repeats 3] [--out bench/results] [--skip-ros]

Per map -- the shared Moving AI maps, a 1024^2 synthetic city (blocks of buildings between
streets, seeded), the shared ROS maps -- in one run on this machine:

* ours (the default log field, the direct method): the set-up (``Planner(scene)``: the
  factorization and its upload), the first goal (set-up and one field), and the seconds per
  goal in batches of 1, 8 and 64 (``Planner.fields``, medians over ``--repeats`` rounds of
  fresh goals), every field checked by the solver's residual before it is returned;
* CHOLMOD (scikit-sparse, when installed): one factorization of the same matrix, then one
  solve of ``A x = e_g`` per goal (the goal's Green's function, in float64: it underflows
  where ours does not);
* a Dijkstra distance field per goal (scipy.sparse.csgraph, 8-connected, no corner
  cutting; the graph built once, not timed) and a fast-marching distance field
  (scikit-fmm, when installed);
* map edits of 1, 10 and 100 cells (random free cells blocked, away from the goal):
  ``Planner.update`` against a cold ``Planner`` of the edited map, and the largest
  difference of their fields (log w, unreachable cells included);
* the factor's bytes, and the peak resident memory of a process of its own that sets the map
  up and answers one goal;
* a saved planner loaded cold, with its first goal, against the cold set-up.

Round-robin: each repeat runs every contender once on the same goals.  Writes fields.md and
fields.json.
"""

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.files import write_text  # noqa: E402
from lbbc_taichi.scene import largest_region  # noqa: E402
from lbbc_taichi.solvers import direct, sparse  # noqa: E402

DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared" / "maps"
BATCHES = (1, 8, 64)
EDITS = (1, 10, 100)


def city(size=1024, seed=0):
    """A city-like map: a street grid (streets 3-6 cells wide, blocks 20-60 cells), each
    block filled with 1-4 buildings with gaps between them, seeded."""
    rng = np.random.default_rng(seed)
    kind = np.zeros((size, size), dtype=np.uint8)
    edges = []
    for _ in range(2):
        cut, at = [], 0
        while at < size:
            street = int(rng.integers(3, 7))
            block = int(rng.integers(20, 61))
            cut.append((at + street, min(at + street + block, size)))
            at += street + block
        edges.append(cut)
    for r0, r1 in edges[0]:
        for c0, c1 in edges[1]:
            for _ in range(int(rng.integers(1, 5))):
                h, w = int(rng.integers(5, max(6, r1 - r0))), int(rng.integers(5, max(6, c1 - c0)))
                r = int(rng.integers(r0, max(r0 + 1, r1 - h)))
                c = int(rng.integers(c0, max(c0 + 1, c1 - w)))
                kind[r + 1:min(r + h, r1) - 1, c + 1:min(c + w, c1) - 1] = 1
    kind[[0, -1], :] = 1
    kind[:, [0, -1]] = 1
    return lt.Scene(kind, kind.astype(float), name=f"city-{size}")


def maps(skip_ros):
    for path in sorted((DATA / "movingai").glob("*.map")):
        yield lt.load_scene(path)
    yield city()
    if not skip_ros:
        for path in sorted(SHARED.glob("ros/*/*.yaml")) or sorted((DATA / "ros").glob("*/*.yaml")):
            yield lt.load_scene(path)


def goal_cells(scene, count, seed):
    cells = largest_region(scene)
    pick = np.random.default_rng(seed).choice(len(cells), size=count, replace=False)
    return [tuple(int(v) for v in cells[k]) for k in pick]


def laplacian(scene):
    free = scene.kind != lt.WALL
    index = np.full(scene.shape, -1)
    index[free] = np.arange(int(np.count_nonzero(free)))
    return sparse.laplacian(free, index), index


def peak_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench_map(scene, repeats, seed):
    from scipy.sparse.csgraph import dijkstra

    from realmaps import dijkstra_graph

    try:
        from sksparse import cholmod
    except ImportError:
        cholmod = None
    try:
        import skfmm
    except ImportError:
        skfmm = None
    row = {"map": scene.name, "shape": list(scene.shape),
           "free_cells": int(np.count_nonzero(scene.kind != lt.WALL))}
    graph, index = dijkstra_graph(scene)
    a, cindex = laplacian(scene)
    times = {k: [] for k in ["setup", "first", "load_first", "cholmod_factor", "cholmod_solve", "dijkstra",
                             "fmm"] + [f"batch{b}" for b in BATCHES]}
    rng = np.random.default_rng(seed)
    cells = goal_cells(scene, repeats * (2 + sum(BATCHES) + 8), seed)
    pool = iter(rng.permutation(len(cells)).tolist())
    for rep in range(repeats):
        direct.FACTORS.clear()                            # a cold set-up each round
        t0 = time.perf_counter()
        planner = lt.Planner(scene)
        times["setup"].append(time.perf_counter() - t0)
        first = cells[next(pool)]
        planner.field(first)
        times["first"].append(time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as folder:       # saved, then loaded cold
            planner.save(Path(folder) / "planner.npz")
            del planner
            direct.FACTORS.clear()
            t = time.perf_counter()
            planner = lt.Planner.load(Path(folder) / "planner.npz", scene)
            planner.field(cells[next(pool)])
            times["load_first"].append(time.perf_counter() - t)
        for b in BATCHES:
            batch = [cells[next(pool)] for _ in range(b)]
            t = time.perf_counter()
            planner.fields(batch)
            times[f"batch{b}"].append((time.perf_counter() - t) / b)
        some = [cells[next(pool)] for _ in range(8)]
        for g in some:
            t = time.perf_counter()
            dijkstra(graph, indices=index[g])
            times["dijkstra"].append(time.perf_counter() - t)
            if skfmm is not None:
                phi = np.ones(scene.shape)
                phi[g] = -1
                t = time.perf_counter()
                skfmm.distance(np.ma.MaskedArray(phi, scene.kind == lt.WALL))
                times["fmm"].append(time.perf_counter() - t)
        if cholmod is not None:
            t = time.perf_counter()
            f = cholmod.cholesky(a)
            times["cholmod_factor"].append(time.perf_counter() - t)
            for g in some:
                e = np.zeros(a.shape[0])
                e[cindex[g]] = 1.0
                t = time.perf_counter()
                f(e)
                times["cholmod_solve"].append(time.perf_counter() - t)
    row |= {k: (statistics.median(v) if v else None) for k, v in times.items()}
    row["factor_entries"] = planner.factor.nnz
    row["factor_mib"] = planner.factor.nbytes / 2**20
    # edits: k random free cells away from the goal blocked, against a cold set-up
    goal = cells[0]
    free = np.argwhere(scene.kind == lt.FREE)
    far = free[np.abs(free - np.array(goal)).max(axis=1) > 3]
    for k in EDITS:
        block = [tuple(int(v) for v in c) for c in far[rng.choice(len(far), size=k, replace=False)]]
        planner = lt.Planner(scene)
        t = time.perf_counter()
        planner.update(block=block)
        edit = time.perf_counter() - t
        mine = planner.field(goal).u
        direct.FACTORS.clear()
        t = time.perf_counter()
        cold = lt.Planner(scene.with_edits(block=block))
        cold_s = time.perf_counter() - t
        ref = cold.field(goal).u
        fin = np.isfinite(ref)
        same = bool(np.array_equal(fin, np.isfinite(mine)))
        row[f"edit{k}"] = edit
        row[f"edit{k}_cold"] = cold_s
        row[f"edit{k}_error"] = float(np.abs(mine[fin] - ref[fin]).max()) if same else float("inf")
        direct.FACTORS.clear()
    row["peak_mib"] = peak_mib()
    row["setup_peak_mib"] = setup_peak_mib(scene)
    return row


def setup_peak_mib(scene):
    """The peak resident memory of a process that loads ``scene``'s map, sets it up and
    answers one goal (MiB, its ``VmHWM``: ``ru_maxrss`` would count the parent's pages at
    the fork): what a planner of the map needs on its own."""
    with tempfile.TemporaryDirectory() as folder:
        np.save(Path(folder) / "kind.npy", scene.kind)
        code = ("import sys, numpy as np, lbbc_taichi as lt; lt.init('cpu'); "
                "k = np.load(sys.argv[1]); s = lt.Scene(k, k.astype(float)); "
                "p = lt.Planner(s); p.field(tuple(np.argwhere(k == lt.FREE)[0])); "
                "print([int(ln.split()[1]) / 1024 for ln in open('/proc/self/status') "
                "if ln.startswith('VmHWM')][0])")
        out = subprocess.run([sys.executable, "-c", code, str(Path(folder) / "kind.npy")],
                             capture_output=True, text=True, check=True, cwd=ROOT)
    return float(out.stdout.split()[-1])


def fmt(v, digits=3):
    return "-" if v is None else f"{v:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--skip-ros", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    lt.init("cpu")
    rows = []
    for scene in maps(a.skip_ros):
        row = bench_map(scene, a.repeats, a.seed)
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = Path(a.out)
    write_text(out / "fields.json", json.dumps(rows, indent=1))
    lines = ["# A map's set-up and its goals' fields, beside CHOLMOD, Dijkstra and fast marching",
             "", f"`python bench/fields.py --repeats {a.repeats}` (cpu, float64; this 2-core VM; "
             "medians of round-robin repeats). Seconds. *set-up*: `Planner(scene)` cold; *first*: "
             "set-up and one goal; *saved: load + first*: `Planner.load` of the saved set-up and one "
             "goal, in a process whose cache holds none (its share of the cold set-up); "
             "*per goal*: `Planner.fields` in batches of 1, 8, 64 (fresh "
             "goals each). CHOLMOD: `cholesky(A)` of the same 5-point matrix, then `f(e_g)` per "
             "goal (float64, which underflows where the log field does not). Dijkstra: scipy "
             "csgraph, 8-connected; FMM: scikit-fmm's distance. *Set-up peak*: the peak resident memory "
             "of a process of its own that loads the map, sets it up and answers one goal.", "",
             "| map | free cells | set-up | first | saved: load + first | per goal: 1 / 8 / 64 "
             "| CHOLMOD factor / per goal | Dijkstra | FMM | factor entries | factor MiB | "
             "set-up peak MiB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['free_cells']:,} | {fmt(r['setup'])} | {fmt(r['first'])} | "
                     f"{fmt(r['load_first'])} ({100 * r['load_first'] / r['setup']:.0f} %) | "
                     f"{fmt(r['batch1'], 4)} / {fmt(r['batch8'], 4)} / {fmt(r['batch64'], 4)} | "
                     f"{fmt(r['cholmod_factor'])} / {fmt(r['cholmod_solve'], 4)} | "
                     f"{fmt(r['dijkstra'], 4)} | {fmt(r['fmm'], 4)} | {r['factor_entries']:,} | "
                     f"{r['factor_mib']:.0f} | {r['setup_peak_mib']:.0f} |")
    lines += ["", "Map edits: k random free cells blocked (`Planner.update`) against a cold set-up "
              "of the edited map, seconds, and the largest |log w| difference of the goal's field "
              "(unreachable cells compared too; inf if they differ):", "",
              "| map | " + " | ".join(f"{k} cells: update / cold / error" for k in EDITS) + " |",
              "|---|" + "---|" * len(EDITS)]
    for r in rows:
        lines.append(f"| {r['map']} | " + " | ".join(
            f"{fmt(r[f'edit{k}'])} / {fmt(r[f'edit{k}_cold'])} / {r[f'edit{k}_error']:.1e}"
            for k in EDITS) + " |")
    write_text(out / "fields.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
