"""mg and mgcg: against SuperLU, exact polynomials, odd shapes, a pocketed goal, the registry."""

import numpy as np
import pytest
from conftest import MAPS, SCENES, direct_solve

import lbbc_taichi as lt
from lbbc_taichi import FREE, GOAL, WALL, LbbcError, Scene, SceneBuilder, load_scene
from lbbc_taichi.solvers import get_method
from lbbc_taichi.solvers.multigrid import coarse_levels
from lbbc_taichi.solvers.grid import tile

MG = ["mg", "mgcg"]


def _temperature(scene, method, **kw):
    return lt.solve(scene, method, representation="temperature", **kw)


CASES = {
    "fig3b-96": lambda: load_scene(SCENES / "fig3b.toml", size=96),
    "maze-80": lambda: load_scene(SCENES / "maze.toml", size=80),
    "peers-128": lambda: load_scene(SCENES / "peers.toml", size=128),
    "odd-37x53": lambda: SceneBuilder((37, 53)).outer_wall().circle((18, 20), 6).goal((30, 45)).build(),
    "odd-101x7": lambda: SceneBuilder((101, 7)).outer_wall().goal((90, 3)).build(),
} | {name: (lambda m=m, s=s: load_scene(m).with_goal(lt.load_scenarios(s)[-1].goal))
     for name, (m, s) in MAPS.items()}


@pytest.fixture(scope="module")
def references():
    return {k: (f(), direct_solve(f())) for k, f in CASES.items()}


@pytest.mark.parametrize("method", MG)
@pytest.mark.parametrize("case", sorted(CASES))
def test_multigrid_matches_superlu_at_the_default_tolerance(references, case, method):
    scene, exact = references[case]
    r = _temperature(scene, method)
    assert r.converged and r.method == method and r.max_change < r.tol
    assert np.abs(r.u - exact).max() <= 1e-8
    fixed = scene.kind != FREE
    assert np.array_equal(r.u[fixed], scene.values[fixed])
    # the stopping rule, recomputed: max |r| / 4 of the field itself is the last history entry
    u = np.pad(r.u, 1, constant_values=scene.outside)
    res = np.abs(u[:-2, 1:-1] + u[2:, 1:-1] + u[1:-1, :-2] + u[1:-1, 2:] - 4 * r.u)[scene.kind == FREE]
    assert res.max() / 4 == pytest.approx(r.max_change, rel=1e-3, abs=1e-15)
    assert r.max_change < r.tol <= r.history[-2]


@pytest.mark.parametrize("poly", ["x2-y2", "xy"])
@pytest.mark.parametrize("method", MG)
def test_harmonic_polynomials(method, poly):
    h, w = 29, 34
    r, c = np.mgrid[0:h, 0:w].astype(float)
    exact = (c * c - r * r) / 900.0 if poly == "x2-y2" else (r * c) / 700.0
    kind = np.zeros((h, w), dtype=np.uint8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    scene = Scene(kind, np.where(kind == WALL, exact, 0.0), name=poly, outside=0.0)
    res = _temperature(scene, method, tol=1e-14)
    assert np.abs(res.u - exact).max() <= 1e-10


@pytest.mark.parametrize("method", MG)
def test_a_goal_in_a_one_cell_pocket(method):
    kind = np.zeros((24, 24), dtype=np.uint8)
    kind[[0, -1], :] = kind[:, [0, -1]] = WALL
    kind[10:13, 10:13] = WALL                              # a pocket around the goal ...
    kind[11, 11] = GOAL
    kind[11, 12] = FREE                                    # ... open to one side
    kind[11, 13] = FREE
    values = np.where(kind == WALL, 1.0, 0.0)
    scene = Scene(kind, values, goal=(11, 11))
    exact = direct_solve(scene)
    r = _temperature(scene, method)
    assert r.converged and np.abs(r.u - exact).max() <= 1e-8
    assert r.u[11, 12] < r.u[11, 13] < 1.0


@pytest.mark.parametrize("method", MG)
def test_complement_to_an_absolute_tolerance(method):
    s = load_scene(SCENES / "rooms.toml", size=64)
    u, w = _temperature(s, "4egsor", tol=1e-13), lt.solve(s, method, representation="complement")
    assert np.abs(w.u - (1.0 - u.u)).max() <= 1e-8


def test_coarse_operators_are_galerkin_products():
    """Level 1's operator is P^T A P for the unit aggregation, A the free cells' 5-point matrix."""
    import scipy.sparse as sp
    from conftest import _laplacian

    scene = load_scene(MAPS["random"][0]).with_goal((5, 16))
    a, fr, fc = _laplacian(scene)
    grid = tile(scene, 2, 2)
    d, right, down = coarse_levels(grid)[0]
    agg = (fr // 2 + 1) * d.shape[1] + (fc // 2 + 1)       # the unit of each free cell
    p = sp.csr_matrix((np.ones(fr.size), (np.arange(fr.size), agg)), shape=(fr.size, d.size))
    g = (p.T @ a @ p).toarray()
    idx = np.arange(d.size).reshape(d.shape)
    assert np.array_equal(np.diag(g), d.ravel())
    assert np.array_equal(-g[idx[:, :-1].ravel(), idx[:, 1:].ravel()], right[:, :-1].ravel())
    assert np.array_equal(-g[idx[:-1].ravel(), idx[1:].ravel()], down[:-1].ravel())


def test_the_registry_holds_families():
    for name in MG + ["direct"]:
        m = get_method(name)
        assert m.solver is not None and not m.relaxed
    assert get_method("mg").iterative and not get_method("direct").iterative
    assert lt.available_methods()[5:8] == ["direct", "mg", "mgcg"]
    assert lt.available_methods("log") == ["direct", "ordered-gs", "ordered-eg", "ordered-4eg"]


def test_too_few_iterations_is_not_converged_and_bad_options_are_errors():
    s = load_scene(SCENES / "fig3a.toml", size=64)
    r = _temperature(s, "mgcg", max_iter=2)
    assert not r.converged and r.iterations == 2
    with pytest.raises(LbbcError, match="log"):
        lt.solve(s, "mg")                                  # the default log field: refused
    with pytest.raises(LbbcError, match="omega"):
        _temperature(s, "mg", omega=1.5)
    with pytest.raises(LbbcError, match="max_iter"):
        _temperature(s, "mgcg", max_iter=0)
