"""The nine-point methods against a direct solve of their own system built here cell by cell,
their kernel against a numpy sweep in the same order, and their spectral radius against the
closed form on a square (the exact radius, by an eigensolve here, the yardstick of auto
omega's estimate)."""

import math

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import SCENES
from scipy.sparse.linalg import eigsh, spsolve

import lbbc_taichi as lt
from lbbc_taichi.errors import LbbcError
from lbbc_taichi.scene.model import FREE, GOAL, WALL, Scene
from lbbc_taichi.solvers.ninepoint import STENCIL9, UNITS, block_table9, padded, sweep_once


def nine_point_system(scene):
    """``(A, rhs, free)``: the nine-point equations of the free cells, written out cell by
    cell (20 on the diagonal, -4 and -1 to free neighbours, fixed ones and the outside on the
    right-hand side), and the free cells in their rows' order."""
    h, w = scene.shape
    free = [(r, c) for r in range(h) for c in range(w) if scene.kind[r, c] == FREE]
    index = {cell: k for k, cell in enumerate(free)}
    rows, cols, vals, rhs = [], [], [], np.zeros(len(free))
    for k, (r, c) in enumerate(free):
        rows.append(k), cols.append(k), vals.append(20.0)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                weight = 1.0 if dr and dc else 4.0
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w):
                    rhs[k] += weight * scene.outside
                elif (rr, cc) in index:
                    rows.append(k), cols.append(index[(rr, cc)]), vals.append(-weight)
                else:
                    rhs[k] += weight * scene.values[rr, cc]
    return sp.csc_matrix((vals, (rows, cols)), shape=(len(free), len(free))), rhs, free


def nine_point(scene):
    """The nine-point system's solution by SuperLU."""
    a, rhs, free = nine_point_system(scene)
    u = np.array(scene.values, dtype=np.float64)
    u[tuple(np.array(free).T)] = spsolve(a, rhs)
    return u


def jacobi_radius9(scene, unit):
    """The exact nine-point (block) Jacobi radius for units of ``unit``: ``1 - theta``,
    ``theta`` the smallest eigenvalue of ``A x = theta D x`` (``D`` the units' diagonal
    blocks of ``A``), by shift-invert Lanczos."""
    a, _, free = nine_point_system(scene)
    bh, bw = unit
    cells = np.array(free)
    block = (cells[:, 0] // bh) * (scene.shape[1] // bw + 1) + cells[:, 1] // bw
    a = a.tocoo()
    same = block[a.row] == block[a.col]
    d = sp.csc_matrix((a.data[same], (a.row[same], a.col[same])), shape=a.shape)
    theta = eigsh(a.tocsc(), k=1, M=d, sigma=0.0, which="LM", return_eigenvectors=False)[0]
    return float(1.0 - theta)


def _random(h, w, seed):
    rng = np.random.default_rng(seed)
    kind = np.where(rng.random((h, w)) < 0.25, WALL, FREE).astype(np.uint8)
    values = np.where(kind == WALL, rng.uniform(0.5, 1.0, (h, w)), 0.0)
    kind[h // 2, w // 2], values[h // 2, w // 2] = GOAL, 0.0
    return Scene(kind, values, goal=(h // 2, w // 2), name=f"random{h}x{w}", outside=0.9)


CASES = {"fig3b-64": lambda: lt.load_scene(SCENES / "fig3b.toml", size=64),
         "rooms-128": lambda: lt.load_scene(SCENES / "rooms.toml", size=128),
         "random-45x37": lambda: _random(45, 37, 4)}


@pytest.fixture(scope="module")
def references():
    return {k: (f(), nine_point(f())) for k, f in CASES.items()}


@pytest.mark.parametrize("method", ["sor9", "egsor9", "4egsor9", "gs9"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_each_nine_point_method_solves_the_nine_point_system(references, method, case):
    if method == "gs9" and case == "rooms-128":
        pytest.skip("Gauss-Seidel at 128^2 takes about 10^5 sweeps to 1e-12: 64^2 and 45x37 show it")
    scene, exact = references[case]
    r = lt.solve(scene, method, representation="temperature", tol=1e-12, max_iter=200_000)
    assert r.converged and r.method == method and r.residual <= 1e-9
    assert np.abs(r.u - exact).max() <= 1e-8
    fixed = scene.kind != FREE
    assert np.array_equal(r.u[fixed], scene.values[fixed])
    if method != "gs9":
        assert 1.0 < r.omega < 2.0 and 0.0 < r.radius < 1.0


def _numpy_sweep(u, kind, omega, unit):
    """One four-colour sweep of the padded ``u`` in numpy, unit by unit, in the kernel's
    order of every sum."""
    bh, bw = unit
    table = block_table9(bh, bw)
    n_i, n_j = (u.shape[0] - 2) // bh, (u.shape[1] - 2) // bw
    for ci, cj in ((0, 0), (0, 1), (1, 0), (1, 1)):
        new = u.copy()
        for i in range(ci, n_i, 2):
            for j in range(cj, n_j, 2):
                r0, c0 = 1 + i * bh, 1 + j * bw
                p = sum(1 << k for k in range(bh * bw)
                        if kind[r0 + k // bw, c0 + k % bw] == 0)
                if p == 0:
                    continue
                rhs = np.zeros(bh * bw)
                for k in range(bh * bw):
                    r, c = divmod(k, bw)
                    for dr, dc, weight in STENCIL9:
                        inside = 0 <= r + dr < bh and 0 <= c + dc < bw
                        if not inside or not (p >> ((r + dr) * bw + c + dc)) & 1:
                            rhs[k] += weight * u[r0 + r + dr, c0 + c + dc]
                for k in range(bh * bw):
                    if p >> k & 1:
                        x = 0.0
                        for m in range(bh * bw):
                            x += table[p, k, m] * rhs[m]
                        old = u[r0 + k // bw, c0 + k % bw]
                        new[r0 + k // bw, c0 + k % bw] = old + omega * (x - old)
        u[:] = new                     # a colour's units touch none of its own colour
    return u


def _random_sweep_case(unit):
    """A padded random scene of units of ``unit`` with random free values: ``(u, kind)``."""
    scene = _random(23, 19, 9)
    u, kind = padded(scene, *unit)
    rng = np.random.default_rng(1)
    return np.where(kind == 0, rng.random(u.shape), u), kind


#: One sweep of each unit's kernel in a child process whose Taichi compiles without fast
#: math (``fast_math=False``: no products fused into multiply-adds), saved for the parent.
_STRICT_CHILD = """
import sys
import numpy as np, taichi as ti
ti.init(arch=ti.cpu, default_fp=ti.f64, fast_math=False, offline_cache=False)
from lbbc_taichi.solvers.ninepoint import sweep_once
data = dict(np.load(sys.argv[1]))
out = {}
for key in [k for k in data if k.startswith("u")]:
    unit = tuple(int(d) for d in key[1:])
    u = data[key].copy()
    out["change" + key[1:]] = sweep_once(u, data["kind" + key[1:]], 1.7, unit)
    out[key] = u
np.savez(sys.argv[2], **out)
"""


def test_the_kernels_sweep_bit_for_bit_as_numpy_does(tmp_path):
    """Each unit's kernel against :func:`_numpy_sweep`, one sweep, bit for bit in float64
    -- in a child process compiled without fast math, where Taichi rounds every product and
    sum as numpy does."""
    import subprocess
    import sys

    cases = {unit: _random_sweep_case(unit) for unit in sorted(set(UNITS.values()))}
    np.savez(tmp_path / "in.npz", **{f"u{a}{b}": u for (a, b), (u, _) in cases.items()},
             **{f"kind{a}{b}": kind for (a, b), (_, kind) in cases.items()})
    done = subprocess.run([sys.executable, "-c", _STRICT_CHILD, str(tmp_path / "in.npz"),
                           str(tmp_path / "out.npz")], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    got = np.load(tmp_path / "out.npz")
    for (a, b), (u, kind) in cases.items():
        expect = _numpy_sweep(u.copy(), kind, 1.7, (a, b))
        assert np.array_equal(got[f"u{a}{b}"], expect), (a, b)
        assert got[f"change{a}{b}"] == np.abs(expect - u).max(), (a, b)


@pytest.mark.parametrize("unit", sorted(set(UNITS.values())))
def test_the_kernel_sweeps_as_numpy_does_under_fast_math(unit):
    """The same in this process, which compiles with fast math as the package runs: the
    point kernel is still bit for bit; the block solve's products may be fused into
    multiply-adds, which round once where numpy rounds twice -- at most 2 ulp of 1.0."""
    u, kind = _random_sweep_case(unit)
    expect = _numpy_sweep(u.copy(), kind, 1.7, unit)
    got = u.copy()
    change = sweep_once(got, kind, 1.7, unit)
    if unit == (1, 1):
        assert np.array_equal(got, expect)
        assert change == np.abs(expect - u).max()
    else:
        assert np.abs(got - expect).max() <= 2 * np.spacing(1.0)
        assert change == pytest.approx(np.abs(expect - u).max(), abs=2 * np.spacing(1.0))


def test_block_tables_invert_the_nine_point_blocks():
    full = block_table9(2, 2)[15]
    a = np.array([[20, -4, -4, -1], [-4, 20, -1, -4], [-4, -1, 20, -4], [-1, -4, -4, 20]])
    assert np.allclose(full @ a, np.eye(4))
    assert np.allclose(block_table9(1, 2)[3] @ np.array([[20, -4], [-4, 20]]), np.eye(2))
    assert np.allclose(block_table9(1, 1)[1], [[1 / 20]])
    t = block_table9(2, 2)[0b0111]
    assert np.allclose(t[3], 0) and np.allclose(t[:, 3], 0)


def test_the_exact_jacobi_radius_is_the_closed_form_on_a_square():
    n = 24
    kind = np.zeros((n, n), dtype=np.uint8)
    kind[n // 2, n // 2] = GOAL
    scene = Scene(kind, np.zeros((n, n)), goal=(n // 2, n // 2), outside=1.0)
    everywhere = Scene(np.zeros((n, n), dtype=np.uint8), np.zeros((n, n)), outside=1.0)
    c = math.cos(math.pi / (n + 1))
    assert jacobi_radius9(everywhere, (1, 1)) == pytest.approx((4 * c + c * c) / 5, rel=1e-9)
    assert jacobi_radius9(scene, (1, 1)) < (4 * c + c * c) / 5       # the goal only lowers it
    assert jacobi_radius9(everywhere, (2, 2)) < jacobi_radius9(everywhere, (1, 2)) < \
        jacobi_radius9(everywhere, (1, 1))


def test_nine_point_methods_are_listed_and_refused_where_they_do_not_apply():
    assert {"gs9", "sor9", "egsor9", "4egsor9"} <= set(lt.available_methods("temperature"))
    scene = lt.load_scene(SCENES / "fig3b.toml", size=32)
    for rep in ("log", "complement"):
        with pytest.raises(LbbcError, match="does not solve the"):
            lt.solve(scene, "4egsor9", representation=rep)
    with pytest.raises(LbbcError, match="does not relax"):
        lt.solve(scene, "gs9", representation="temperature", omega=1.5)


def test_stencil_9_runs_each_relaxations_nine_point_kin_and_refuses_the_rest():
    """``stencil="9"`` is the nine-point method of the named relaxation (the same field, bit
    for bit, as naming it); what is not built on that stencil is refused in one line, in the
    library and on the command line (exit 2)."""
    from lbbc_taichi.cli import main

    scene = lt.load_scene(SCENES / "fig3b.toml", size=32)
    for five, nine in (("sor", "sor9"), ("4egsor", "4egsor9")):
        a = lt.solve(scene, five, representation="temperature", stencil="9")
        b = lt.solve(scene, nine, representation="temperature")
        assert a.method == nine and np.array_equal(a.u, b.u)
    assert lt.solve(scene, representation="temperature", stencil="9").method == "4egsor9"
    assert lt.solve(scene, "sor", representation="temperature", stencil="5").method == "sor"
    refused = [(None, "log", "direct is not built on the nine-point stencil"),
               ("direct", "temperature", "direct is not built on the nine-point stencil"),
               ("mgcg", "temperature", "mgcg is not built"),
               ("hs-4egsor", "temperature", "hs-4egsor is not built"),
               ("sor", "log", "does not solve the log")]
    for method, rep, message in refused:
        with pytest.raises(LbbcError, match=message):
            lt.solve(scene, method, representation=rep, stencil="9")
    with pytest.raises(LbbcError, match="egsor9 is a nine-point method; expected stencil 9"):
        lt.solve(scene, "egsor9", representation="temperature", stencil="5")
    with pytest.raises(LbbcError, match="'7' is not a stencil"):
        lt.solve(scene, "sor", representation="temperature", stencil="7")
    with pytest.raises(LbbcError, match="direct is not built"):
        lt.solve_many(scene, [(5, 5)], stencil="9")
    toml = str(SCENES / "fig3b.toml")
    assert main(["solve", toml, "--size", "32", "--stencil", "9"]) == 2
    assert main(["solve", toml, "--size", "32", "--stencil", "9", "--method", "sor",
                 "--representation", "temperature", "--quiet"]) == 0


@pytest.mark.parametrize("unit", sorted(set(UNITS.values())))
def test_auto_omegas_radius_estimate_is_the_eigensolves_within_3_percent(unit):
    """``omega="auto"`` scales the five-point Lanczos radius by the leading-order ratio
    (:data:`RADIUS_RATIO`); the exact nine-point radius comes from a sparse eigensolve.
    Measured: 0.1-0.2 % of ``1 - mu`` off on open scenes, 1.5 % on the maze (its corridors
    a cell or two wide are not the smooth mode the ratio assumes)."""
    from lbbc_taichi.solvers.ninepoint import estimated_radius9

    for name in ("fig3b", "rooms", "maze"):
        scene = lt.load_scene(SCENES / f"{name}.toml", size=96)
        exact, estimate = jacobi_radius9(scene, unit), estimated_radius9(scene, unit)
        assert abs((1 - estimate) - (1 - exact)) <= 0.03 * (1 - exact), (name, exact, estimate)
