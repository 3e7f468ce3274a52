"""Every solver against an independent direct solve, exact polynomials, invariants and Table I.

These are the paper's solvers of the paper's field: every solve here asks for the
temperature (the library's default is the log field, tested in test_representations).
"""

from functools import partial

import numpy as np
import pytest
from conftest import MAPS, SCENES, block_jacobi_radius, direct_solve

import lbbc_taichi as lt
from lbbc_taichi import FREE, GOAL, WALL, LbbcError, Scene, SceneBuilder, load_scene
from lbbc_taichi.solvers import get_method, jacobi_radius, optimal_omega
from lbbc_taichi.solvers.omega import auto_omega
from lbbc_taichi.solvers.grid import tile
from lbbc_taichi.solvers.stencil import block_table

solve = partial(lt.solve, representation="temperature")
omega_scan = partial(lt.omega_scan, representation="temperature")
METHODS = [m for m in lt.available_methods() if get_method(m).solver is None]


def test_registry_lists_the_relaxations_and_the_direct_method():
    assert lt.available_methods() == ["jacobi", "gs", "sor", "egsor", "4egsor", "direct", "mg",
                                      "mgcg", "hs-sor", "hs-egsor", "hs-4egsor", "gs9", "sor9",
                                      "egsor9", "4egsor9", "ordered-gs", "ordered-eg",
                                      "ordered-4eg"]
    assert lt.available_methods("complement") == \
        ["jacobi", "gs", "sor", "egsor", "4egsor", "direct", "mg", "mgcg"]
    assert lt.available_methods("temperature") == lt.available_methods("complement") + \
        ["hs-sor", "hs-egsor", "hs-4egsor", "gs9", "sor9", "egsor9", "4egsor9"]
    assert METHODS == ["jacobi", "gs", "sor", "egsor", "4egsor"]
    assert get_method("direct").solver is not None and get_method("4egsor").solver is None


def test_block_tables_are_the_papers_inverses():
    assert np.allclose(block_table(2, 2)[15] * 24, [[7, 2, 2, 1], [2, 7, 1, 2], [2, 1, 7, 2], [1, 2, 2, 7]])
    assert np.allclose(block_table(1, 2)[3] * 15, [[4, 1], [1, 4]])
    assert np.allclose(block_table(1, 1)[1], [[0.25]])
    # a fixed cell's row and column are zero; the rest is the smaller system's inverse
    t = block_table(2, 2)[0b0111]
    assert np.allclose(t[3], 0) and np.allclose(t[:, 3], 0)
    assert np.allclose(t[:3, :3] @ np.array([[4, -1, -1], [-1, 4, 0], [-1, 0, 4]]), np.eye(3))


def _random_scene(h, w, seed, density=0.25):
    rng = np.random.default_rng(seed)
    kind = np.where(rng.random((h, w)) < density, WALL, FREE).astype(np.uint8)
    values = np.where(kind == WALL, rng.uniform(0.5, 1.0, (h, w)), 0.0)
    kind[h // 2, w // 2] = GOAL
    values[h // 2, w // 2] = 0.0
    return Scene(kind, values, goal=(h // 2, w // 2), name=f"random{h}x{w}")


def test_random_scene_has_every_block_pattern():
    p = tile(_random_scene(61, 47, 3), 2, 2).pattern
    assert set(np.unique(p)) == set(range(16))


@pytest.mark.parametrize("unit", [(1, 1), (1, 2), (2, 2)])
@pytest.mark.parametrize("shape", [(7, 9), (8, 8), (61, 47)])
def test_colour_split_layout_round_trips_and_finds_each_units_neighbours(unit, shape):
    """grid.py's layout against its definition: unit (I, J) of colour (I + J) % 2 at
    [c, I, t], J = 2t + (I + c) % 2, its neighbours at the offsets the sweeps read."""
    scene = _random_scene(*shape, seed=5)
    grid = tile(scene, *unit)
    assert np.array_equal(grid.unpack(grid.values), scene.values)
    assert np.array_equal(grid.unpack(grid.free), scene.kind == FREE)
    index = np.arange(1.0, scene.kind.size + 1).reshape(shape)
    split = grid.pack(index, np.zeros_like(grid.values))            # ghosts and padding 0
    assert np.array_equal(grid.unpack(split), index)
    bh, bw = unit

    def unit_cells(i, j):                   # scene cells of unit (i, j), 0 outside the scene
        out = []
        for a in range(bh):
            for b in range(bw):
                r, q = bh * (i - 1) + a, bw * (j - 1) + b
                out.append(index[r, q] if 0 <= r < shape[0] and 0 <= q < shape[1] else 0.0)
        return out

    for c in (0, 1):
        for i in range(1, split.shape[1] - 1):
            s = (i + c) % 2
            for t in range(1 - s, split.shape[2] - s):
                j = 2 * t + s
                assert list(split[c, i, t]) == unit_cells(i, j)
                assert list(split[1 - c, i - 1, t]) == unit_cells(i - 1, j)
                assert list(split[1 - c, i + 1, t]) == unit_cells(i + 1, j)
                assert list(split[1 - c, i, t - 1 + s]) == unit_cells(i, j - 1)
                assert list(split[1 - c, i, t + s]) == unit_cells(i, j + 1)


SCENES_FOR_DIRECT = {
    "fig3b-64": lambda: load_scene(SCENES / "fig3b.toml", size=64),
    "random-61x47": lambda: _random_scene(61, 47, 3),
    "odd-37x53": lambda: SceneBuilder((37, 53)).outer_wall().circle((18, 20), 6).goal((30, 45)).build(),
    "movingai-random32": lambda: load_scene(MAPS["random"][0]).with_goal((5, 16)),
}


@pytest.fixture(scope="module")
def references():
    return {k: (f(), direct_solve(f())) for k, f in SCENES_FOR_DIRECT.items()}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", sorted(SCENES_FOR_DIRECT))
def test_every_method_matches_the_direct_solve_at_1e_12(references, method, case):
    scene, exact = references[case]
    r = solve(scene, method, omega="auto", tol=1e-12)
    assert r.converged and r.max_change < 1e-12
    assert np.abs(r.u - exact).max() <= 1e-8
    fixed = scene.kind != FREE
    assert np.array_equal(r.u[fixed], scene.values[fixed])          # bit-identical
    lo, hi = scene.values[fixed].min(), max(scene.values[fixed].max(), scene.outside)
    assert (exact[~fixed] >= lo).all() and (exact[~fixed] <= hi).all()      # max principle
    assert (r.u[~fixed] >= lo - 1e-8).all() and (r.u[~fixed] <= hi + 1e-8).all()


@pytest.mark.parametrize("method", ["sor", "egsor", "4egsor"])
@pytest.mark.parametrize("case", sorted(SCENES_FOR_DIRECT))
def test_over_relaxed_methods_are_within_1e_8_at_the_default_tol(references, method, case):
    scene, exact = references[case]
    r = solve(scene, method)
    assert r.converged and np.abs(r.u - exact).max() <= 1e-8


@pytest.mark.parametrize("poly", ["x2-y2", "xy"])
@pytest.mark.parametrize("method", METHODS)
def test_harmonic_polynomials_are_reproduced(method, poly):
    h, w = 23, 30
    r, c = np.mgrid[0:h, 0:w].astype(float)
    exact = (c * c - r * r) / 900.0 if poly == "x2-y2" else (r * c) / 700.0
    kind = np.zeros((h, w), dtype=np.uint8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    values = np.where(kind == WALL, exact, 0.0)
    scene = Scene(kind, values, name=poly, outside=0.0)
    res = solve(scene, method, tol=1e-13)
    assert np.abs(res.u - exact).max() <= 1e-9


def test_mirror_symmetric_scene_gives_a_mirror_symmetric_field():
    s = SceneBuilder((40, 41)).outer_wall().circle((12, 20), 4).goal((30, 20)).build()
    assert np.array_equal(s.kind, s.kind[:, ::-1])
    r = solve(s, "4egsor", tol=1e-13)
    assert np.abs(r.u - r.u[:, ::-1]).max() <= 1e-10


def test_stopping_rule_and_history_are_exact():
    s = load_scene(SCENES / "fig3a.toml", size=64)
    r = solve(s, "sor", omega=1.7)
    assert len(r.history) == r.iterations and r.history[-1] == r.max_change < 1e-10
    assert (r.history[:-1] >= 1e-10).all()
    again = solve(s, "sor", omega=1.7, max_iter=r.iterations - 1)
    assert not again.converged and again.iterations == r.iterations - 1
    assert np.array_equal(again.history, r.history[:-1])
    assert isinstance(r.seconds, float) and r.compile_seconds >= 0 and r.method == "sor"


def test_omega_and_tolerance_are_checked():
    s = load_scene(SCENES / "fig3a.toml", size=32)
    for bad in (0.0, 2.0, -1, float("nan"), "fast", True):
        with pytest.raises(LbbcError, match="omega"):
            solve(s, "sor", omega=bad)
    with pytest.raises(LbbcError, match="method"):
        solve(s, "multigrid")
    with pytest.raises(LbbcError, match="tol"):
        solve(s, tol=-1)


# The paper's Table I: SOR 1314 / EGSOR 962 / 4EGSOR 640 at 128x128 (omega = 1.88).
PAPER_128 = {"sor": 1314, "egsor": 962, "4egsor": 640}


def test_table_one_counts_and_ratios_at_128():
    s = load_scene(SCENES / "empty.toml", size=128)
    its = {m: solve(s, m, omega=1.88).iterations for m in PAPER_128}
    for m, n in PAPER_128.items():
        assert abs(its[m] - n) <= 0.15 * n, (m, its[m], n)
    assert 0.72 <= its["egsor"] / its["sor"] <= 0.80
    assert 0.47 <= its["4egsor"] / its["sor"] <= 0.55


def test_table_one_ratios_at_256():
    s = load_scene(SCENES / "empty.toml", size=256)
    its = {m: solve(s, m, omega=1.88).iterations for m in PAPER_128}
    assert 0.72 <= its["egsor"] / its["sor"] <= 0.80
    assert 0.47 <= its["4egsor"] / its["sor"] <= 0.55


def _auto_vs_scan(scene, method="4egsor"):
    auto = solve(scene, method, omega="auto")
    coarse = omega_scan(scene, method, np.arange(1.0, 1.995, 0.02))
    best = min((n, w) for w, n in coarse.items() if n is not None)[1]
    fine = omega_scan(scene, method, np.arange(best - 0.03, min(best + 0.03, 1.999), 0.002))
    return auto.iterations, min(n for n in fine.values() if n is not None)


@pytest.mark.parametrize("name", ["fig3a", "rooms", "empty", "movingai-maze"])
def test_auto_omega_is_within_10_percent_of_the_best_scanned(name):
    scene = (load_scene(MAPS["maze"][0]).with_goal((68, 68)) if name == "movingai-maze"
             else load_scene(SCENES / f"{name}.toml", size=64))
    auto, best = _auto_vs_scan(scene)
    assert auto <= 1.10 * best, (auto, best)


@pytest.mark.parametrize("method", ["sor", "egsor", "4egsor"])
@pytest.mark.parametrize("name", ["fig3b", "cluttered", "movingai-maze"])
def test_lanczos_radius_matches_arpack_from_below(name, method):
    scene = (load_scene(MAPS["maze"][0]).with_goal((68, 68)) if name == "movingai-maze"
             else load_scene(SCENES / f"{name}.toml", size=96))
    m = get_method(method)
    est = jacobi_radius(scene, m)
    exact = block_jacobi_radius(scene, *m.unit)
    assert est.mu <= exact + 1e-12                      # Ritz values rise to it from below
    assert abs(optimal_omega(est.mu) - optimal_omega(exact)) < 1e-3, (est.mu, exact)
    auto = solve(scene, method)
    assert auto.omega == auto_omega(est.mu) and auto.radius == est.mu


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in SCENES.glob("*.toml")) + ["movingai-maze"])
def test_auto_omega_on_every_scene(name):
    scene = (load_scene(MAPS["maze"][0]).with_goal((68, 68)) if name == "movingai-maze"
             else load_scene(SCENES / f"{name}.toml"))
    auto, best = _auto_vs_scan(scene)
    assert auto <= 1.10 * best, (auto, best)
