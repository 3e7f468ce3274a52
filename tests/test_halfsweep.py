"""Half-sweep methods against a direct solve of their own system, built here cell by cell.

The half-sweep system (:mod:`lbbc_taichi.solvers.halfsweep`): at a free cell of the goal's
colour of the checkerboard (``row + col`` even, unless every goal cell's is odd), the mean of
its four diagonal neighbours; at every other free cell, the mean of its four neighbours;
fixed cells and the outside at their temperatures.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import SCENES
from scipy.sparse.linalg import spsolve

import lbbc_taichi as lt
from lbbc_taichi.errors import LbbcError
from lbbc_taichi.scene.model import FREE, GOAL, WALL, Scene
from lbbc_taichi.solvers.halfsweep import BASE, turned

METHODS = list(BASE)


def own_system(scene):
    """The half-sweep system's solution by SuperLU: one equation a free cell, its
    neighbours those of its colour's stencil, written out cell by cell."""
    h, w = scene.shape
    goals = [r + c for r in range(h) for c in range(w) if scene.kind[r, c] == GOAL]
    parity = 1 if goals and all(g % 2 == 1 for g in goals) else 0
    free = [(r, c) for r in range(h) for c in range(w) if scene.kind[r, c] == FREE]
    index = {cell: k for k, cell in enumerate(free)}
    rows, cols, vals, rhs = [], [], [], np.zeros(len(free))
    for k, (r, c) in enumerate(free):
        rows.append(k), cols.append(k), vals.append(4.0)
        steps = ((1, 1), (1, -1), (-1, 1), (-1, -1)) if (r + c) % 2 == parity else \
            ((1, 0), (-1, 0), (0, 1), (0, -1))
        for dr, dc in steps:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < h and 0 <= cc < w):
                rhs[k] += scene.outside
            elif (rr, cc) in index:
                rows.append(k), cols.append(index[(rr, cc)]), vals.append(-1.0)
            else:
                rhs[k] += scene.values[rr, cc]
    a = sp.csc_matrix((vals, (rows, cols)), shape=(len(free), len(free)))
    u = np.array(scene.values, dtype=np.float64)
    u[tuple(np.array(free).T)] = spsolve(a, rhs)
    return u


def _random(h, w, seed, parity=0):
    rng = np.random.default_rng(seed)
    kind = np.where(rng.random((h, w)) < 0.2, WALL, FREE).astype(np.uint8)
    values = np.where(kind == WALL, rng.uniform(0.5, 1.0, (h, w)), 0.0)
    g = (h // 2, w // 2 - (h // 2 + w // 2 + parity) % 2)   # a goal whose row + col is parity
    kind[g], values[g] = GOAL, 0.0
    return Scene(kind, values, goal=g, name=f"random{h}x{w}", outside=0.8)


CASES = {
    "fig3b-64": lambda: lt.load_scene(SCENES / "fig3b.toml", size=64),
    "rooms-128": lambda: lt.load_scene(SCENES / "rooms.toml", size=128),
    "random-61x47": lambda: _random(61, 47, 5),
    "random-40x33-odd": lambda: _random(40, 33, 6, parity=1),   # the odd colour's half-sweep
}


@pytest.fixture(scope="module")
def references():
    return {k: (f(), own_system(f())) for k, f in CASES.items()}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_each_half_sweep_method_solves_its_own_system(references, method, case):
    scene, exact = references[case]
    r = lt.solve(scene, method, representation="temperature", omega="auto", tol=1e-12)
    assert r.converged and r.method == method and r.criterion == "max change"
    assert np.abs(r.u - exact).max() <= 1e-8
    fixed = scene.kind != FREE
    assert np.array_equal(r.u[fixed], scene.values[fixed])
    assert r.residual <= 1e-9                            # its own system's, checked by solve
    parity = 1 if case.endswith("odd") or case == "fig3b-64" else 0
    assert r.free_cells == int(((scene.kind == FREE) &
                                (np.add.outer(*map(np.arange, scene.shape)) % 2 == parity)).sum())


def test_the_second_pass_is_the_mean_of_the_four_neighbours_bit_for_bit(references):
    scene, _ = references["random-61x47"]
    u = lt.solve(scene, "hs-4egsor", representation="temperature").u
    h, w = scene.shape
    for r in range(h):
        for c in range(w):
            if scene.kind[r, c] != FREE or (r + c) % 2 == 0:    # (its goal's row + col: even)
                continue
            around = [u[r + dr, c + dc] if 0 <= r + dr < h and 0 <= c + dc < w
                      else scene.outside for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))]
            assert u[r, c] == (around[0] + around[1] + around[2] + around[3]) / 4.0


@pytest.mark.parametrize("parity", [0, 1])
@pytest.mark.parametrize("shape", [(13, 10), (10, 13), (9, 9), (8, 8)])
def test_the_turned_grid_holds_each_half_sweep_cell_once_with_its_diagonal_neighbours(shape, parity):
    scene = _random(*shape, 2)
    small, rows, cols = turned(scene, parity)
    inside = rows >= 0
    cells = list(zip(rows[inside].tolist(), cols[inside].tolist()))
    assert len(cells) == len(set(cells))
    assert set(cells) == {(r, c) for r in range(shape[0]) for c in range(shape[1])
                          if (r + c) % 2 == parity}
    assert np.array_equal(small.kind[inside], scene.kind[rows[inside], cols[inside]])
    assert (small.kind[~inside] == WALL).all() and (small.values[~inside] == scene.outside).all()
    p, q = np.nonzero(inside)
    for dp, dq in ((1, 0), (-1, 0), (0, 1), (0, -1)):     # lattice neighbours: diagonal cells
        ok = (p + dp >= 0) & (p + dp < rows.shape[0]) & (q + dq >= 0) & (q + dq < rows.shape[1])
        pp, qq = p[ok] + dp, q[ok] + dq
        both = rows[pp, qq] >= 0
        dr = rows[pp, qq][both] - rows[p[ok], q[ok]][both]
        dc = cols[pp, qq][both] - cols[p[ok], q[ok]][both]
        assert (np.abs(dr) == 1).all() and (np.abs(dc) == 1).all()


def test_half_sweep_is_its_own_discretization_not_the_full_grids(references):
    scene, exact = references["fig3b-64"]
    full = lt.solve(scene, "direct", representation="temperature").u
    free = scene.kind == FREE
    assert np.abs(exact - full)[free].max() > 1e-6      # a different system ...
    assert np.median(np.abs(exact - full)[free]) < 0.01  # ... of the same problem


def test_bad_combinations_are_refused_in_one_line():
    scene = lt.load_scene(SCENES / "fig3b.toml", size=64)
    for rep in ("log", "complement"):
        with pytest.raises(LbbcError, match="does not solve the"):
            lt.solve(scene, "hs-4egsor", representation=rep)
    assert {"hs-sor", "hs-egsor", "hs-4egsor"} <= set(lt.available_methods("temperature"))
    assert "hs-sor" not in lt.available_methods("log")


def test_the_bench_reference_of_a_half_sweep_case_is_its_own_system():
    from lbbc_taichi.bench import Case, reference

    case = Case(str(SCENES / "fig3b.toml"), 64, "hs-4egsor", "auto", "temperature", None)
    assert np.abs(reference(case) - own_system(case.load())).max() < 1e-12
    five = Case(str(SCENES / "fig3b.toml"), 64, "4egsor", "auto", "temperature", None)
    assert five.field_key != case.field_key


def test_the_cli_solves_with_a_half_sweep_method_and_refuses_it_on_the_log_field(capsys):
    from lbbc_taichi.cli import main

    scene = str(SCENES / "fig3b.toml")
    assert main(["solve", scene, "--size", "64", "--method", "hs-4egsor", "--representation",
                 "temperature", "--quiet"]) == 0
    assert "hs-4egsor: converged" in capsys.readouterr().out
    assert main(["solve", scene, "--size", "64", "--method", "hs-4egsor"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "hs-4egsor does not solve the log field" in err
    assert main(["solve", "--help"]) == 0
    assert "temperature: jacobi, gs, sor, egsor, 4egsor, direct, mg, mgcg, hs-sor, hs-egsor, " \
        "hs-4egsor, gs9, sor9, egsor9, 4egsor9;" in " ".join(capsys.readouterr().out.split())
