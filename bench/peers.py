"""Our solvers beside what a user would otherwise pick, on one scene, in one run.

    pip install -e '.[bench]'      # scipy, pyamg, numba
    python bench/peers.py [--size 512] [--repeats 3] [--out bench/results]

Scene ``scenes/peers.toml`` (outer walls, a 3/4-width wall, a square obstacle, a goal)
at ``--size``.  Iterative peers run red-black SOR at the omega our ``sor`` picks for
itself (``auto_omega`` of the point Jacobi radius, so every SOR runs alike) to the paper's
stopping rule, max change < 1e-10; scipy's SuperLU and pyamg solve the same system
(pyamg to a relative residual of 1e-12).  Every field is compared with SuperLU's.
Seconds are medians of ``--repeats`` runs, taken round-robin over the solvers so that a
slow spell of a noisy machine falls on all of them; compile and set-up (matrix assembly,
AMG hierarchy) excluded and shown apart; ``cpu/wall`` is process CPU time over wall
time.  Writes peers.md and peers.json.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.files import write_text
from lbbc_taichi.solvers import get_method, jacobi_radius
from lbbc_taichi.solvers.omega import auto_omega

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-10


def system(scene):
    """The 5-point system of the free cells: (A, b, rows, cols)."""
    from lbbc_taichi.solvers.sparse import system_matrix

    a, b, index = system_matrix(scene.kind, scene.values, scene.outside)
    fr, fc = np.nonzero(index >= 0)
    return a, b, fr, fc


def numpy_sor(scene, omega):
    """Red-black SOR with NumPy slices (padded grid, masks for free cells)."""
    u = np.pad(scene.values.astype(np.float64), 1, constant_values=scene.outside)
    free = np.pad(scene.kind == lt.FREE, 1, constant_values=False)
    ii, jj = np.indices(u.shape)
    masks = [free & ((ii + jj) % 2 == c) for c in (0, 1)]
    it = 0
    while True:
        it += 1
        big = 0.0
        for m in masks:
            s = np.zeros_like(u)
            s[1:-1, 1:-1] = (u[:-2, 1:-1] + u[2:, 1:-1] + u[1:-1, :-2] + u[1:-1, 2:]) * 0.25
            new = omega * s[m] + (1 - omega) * u[m]
            big = max(big, float(np.abs(new - u[m]).max()))
            u[m] = new
        if big < TOL:
            return u[1:-1, 1:-1], it


def numba_sor_factory(parallel):
    import numba

    @numba.njit(parallel=parallel, cache=True)
    def sweep(u, free, omega, tol, max_iter):
        h, w = u.shape
        for it in range(1, max_iter + 1):
            big = np.zeros(h)
            for c in range(2):
                for i in numba.prange(1, h - 1):
                    start = 1 + (i + c + 1) % 2
                    for j in range(start, w - 1, 2):
                        if free[i, j]:
                            new = (omega * 0.25 * (u[i - 1, j] + u[i + 1, j] + u[i, j - 1] + u[i, j + 1])
                                   + (1 - omega) * u[i, j])
                            d = abs(new - u[i, j])
                            if d > big[i]:
                                big[i] = d
                            u[i, j] = new
            if big.max() < tol:
                return it
        return max_iter

    def run(scene, omega):
        u = np.pad(scene.values.astype(np.float64), 1, constant_values=scene.outside)
        free = np.pad(scene.kind == lt.FREE, 1, constant_values=False)
        it = sweep(u, free, omega, TOL, 10_000_000)
        return u[1:-1, 1:-1], it

    return run


def timed(fn):
    """``(result, wall s, cpu/wall)`` of one run."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    wall = time.perf_counter() - w0
    return out, wall, (time.process_time() - c0) / wall if wall > 0 else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    import pyamg
    import scipy.sparse.linalg as spl

    lt.init("cpu")
    scene = lt.load_scene(ROOT / "scenes" / "peers.toml", size=a.size)
    free = scene.kind == lt.FREE
    omega = auto_omega(jacobi_radius(scene, get_method("sor")).mu)     # the omega ours uses
    t = time.perf_counter()
    mat, rhs, fr, fc = system(scene)
    assembly = time.perf_counter() - t
    rows = []

    jobs = []

    def add(name, fn, setup=0.0, field_of=lambda x: x[0], its_of=lambda x: x[1]):
        jobs.append((name, fn, setup, field_of, its_of))

    def as_grid(x):
        u = scene.values.astype(np.float64).copy()
        u[fr, fc] = x
        return u

    add("scipy spsolve (SuperLU)", lambda: (as_grid(spl.spsolve(mat.tocsc(), rhs)), None),
        setup=assembly)
    t = time.perf_counter()
    ml = pyamg.ruge_stuben_solver(mat)
    amg_setup = time.perf_counter() - t
    for name, accel in (("pyamg Ruge-Stuben", None), ("pyamg CG + Ruge-Stuben", "cg")):
        def amg(accel=accel):
            res = []
            x = ml.solve(rhs, tol=1e-12, accel=accel, residuals=res)
            return as_grid(x), len(res) - 1
        add(name, amg, setup=assembly + amg_setup)
    add("numpy red-black SOR", lambda: numpy_sor(scene, omega))
    for parallel in (False, True):
        run = numba_sor_factory(parallel)
        t = time.perf_counter()
        run(scene, omega)                                       # compile
        add(f"numba red-black SOR ({'parallel' if parallel else 'serial'})", lambda run=run: run(scene, omega),
            setup=time.perf_counter() - t)
    for method in ("sor", "4egsor"):
        lt.solve(scene, method, representation="temperature")   # compile
        add(f"lbbc_taichi {method}, auto omega",
            lambda m=method: lt.solve(scene, m, representation="temperature"),
            field_of=lambda r: r.u, its_of=lambda r: r.iterations)
    times = {name: [] for name, *_ in jobs}
    for _ in range(a.repeats):                 # round-robin: a slow spell hits every solver
        for name, fn, *_ in jobs:
            times[name].append(timed(fn))
    for name, fn, setup, field_of, its_of in jobs:
        out, wall, par = sorted(times[name], key=lambda t: t[1])[a.repeats // 2]
        rows.append({"solver": name, "iterations": its_of(out), "seconds": wall, "setup_seconds": setup,
                     "cpu_per_wall": par, "_field": field_of(out)})
        print(f"{name}: {wall:.3f} s", file=sys.stderr)
    reference = rows[0]["_field"]
    ours = next(r for r in rows if r["solver"].startswith("lbbc_taichi 4egsor"))
    best_peer = min((r for r in rows if not r["solver"].startswith("lbbc_taichi")),
                    key=lambda r: r["seconds"])
    for r in rows:
        r["max_error"] = float(np.abs(r.pop("_field") - reference)[free].max())
        r["ratio_to_ours"] = r["seconds"] / ours["seconds"]
        sweeps = "SOR" in r["solver"] or r["solver"].startswith("lbbc")
        r["cell_updates_per_second"] = (r["iterations"] * int(free.sum()) / r["seconds"]
                                        if sweeps else None)
    lines = [f"# Peers: {scene.name} at {a.size}x{a.size}, float64, max change < {TOL:g}", "",
             f"SOR omega {omega:.4f} for every SOR; median of {a.repeats} runs; set-up apart. "
             f"Command: `python bench/peers.py --size {a.size} --repeats {a.repeats}`.", "",
             "| solver | iterations | seconds | set-up s | max error vs SuperLU | seconds / ours | "
             "Mcell-updates/s | cpu/wall |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cu = r["cell_updates_per_second"]
        lines.append(f"| {r['solver']} | {r['iterations'] if r['iterations'] is not None else '-'} | "
                     f"{r['seconds']:.3f} | {r['setup_seconds']:.2f} | {r['max_error']:.1e} | "
                     f"{r['ratio_to_ours']:.2f} | {cu / 1e6 if cu else 0:.0f} | {r['cpu_per_wall']:.2f} |")
    lines += ["", f"Best peer: {best_peer['solver']}, {best_peer['seconds']:.3f} s; ours (4EGSOR, auto "
              f"omega): {ours['seconds']:.3f} s, ratio best peer / ours = "
              f"{best_peer['seconds'] / ours['seconds']:.2f}."]
    out = Path(a.out)
    write_text(out / f"peers-{a.size}.json", json.dumps(rows, indent=1))
    write_text(out / f"peers-{a.size}.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
