"""mg and mgcg: against SuperLU, exact polynomials, odd shapes, a pocketed goal, the registry."""

import numpy as np
import pytest
from conftest import MAPS, SCENES, direct_solve

import lbbc_taichi as lt
from lbbc_taichi import FREE, GOAL, WALL, LbbcError, Scene, SceneBuilder, load_scene
from lbbc_taichi.solvers import get_method
from lbbc_taichi.solvers.multigrid import BANDS, COLOURS, INVERSE, SLOT, STRIDE, Hierarchy

MG = ["mg", "mgcg"]
#: The loop forms: the whole V-cycle in one serial launch (lexicographic coarse sweeps), and
#: a launch a pass with the coarse levels on threads, in bands (the CPU's) or by four colours
#: (the other backends').
FORMS = {"serial": (True, None), "bands": (False, BANDS), "colours": (False, COLOURS)}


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


@pytest.mark.parametrize("conjugate", [False, True])
@pytest.mark.parametrize("form", sorted(FORMS))
@pytest.mark.parametrize("case", ["peers-128", "odd-37x53", "maze-80"])
def test_every_loop_form_matches_superlu(references, case, form, conjugate):
    """Each loop form (:data:`FORMS`) solves."""
    from types import SimpleNamespace

    from lbbc_taichi.solvers.multigrid import _iterate

    scene, exact = references[case]
    serial, order = FORMS[form]
    h = Hierarchy(scene, "temperature", serial=serial, order=order)
    history, converged = _iterate(h, SimpleNamespace(tol=1e-12, max_iter=80, progress=None), conjugate)
    assert converged and len(history) <= (15 if conjugate else 30)
    assert np.abs(h.field() - exact).max() <= 1e-8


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


def _operators(h):
    """Every level's matrix and prolongation, rebuilt from the hierarchy's arrays on the
    levels' padded indices: level 0's 5-point matrix of the free cells, coarser levels' from
    their stored stencils, and ``P`` from the weights (independent of the kernels' loops), in
    float64."""
    import scipy.sparse as sp

    st, wts = h.st.reshape(-1, STRIDE).astype(np.float64), h.wts.reshape(-1, 4).astype(np.float64)
    mats, ps = [], []
    for l, (_, o, hl, wl, ow) in enumerate(h.levels):
        W, n = wl + 2, (hl + 2) * (wl + 2)
        i, j = np.divmod(np.arange(n), W)
        inner = (i >= 1) & (i <= hl) & (j >= 1) & (j <= wl)
        rows, cols, vals = [], [], []
        if l == 0:
            free = h.mask.astype(bool) & inner
            rows, cols, vals = [np.flatnonzero(free)], [np.flatnonzero(free)], [np.full(free.sum(), 4.0)]
            for k in (1, W):
                both = np.flatnonzero(free[:-k] & free[k:])
                rows += [both, both + k]
                cols += [both + k, both]
                vals += [-np.ones(both.size)] * 2
        else:
            for (di, dj), slot in SLOT.items():
                q = np.flatnonzero(inner & (st[o:o + n, slot] != 0.0))
                v = st[o + q, slot] * (1.0 if slot == 0 else -1.0)
                rows += [q] if slot == 0 else [q, q + di * W + dj]
                cols += [q] if slot == 0 else [q + di * W + dj, q]
                vals += [v] if slot == 0 else [v, v]
        mats.append(sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                  shape=(n, n)))
        if l + 1 < len(h.levels):
            hc, wc = h.levels[l + 1][2:4]
            Wc = wc + 2
            base = ((i - 1) // 2 + 1) * Wc + (j - 1) // 2 + 1
            q = np.flatnonzero(inner)
            prow, pcol, pval = [], [], []
            for s, off in enumerate((0, 1, Wc, Wc + 1)):
                live = wts[ow + q, s] != 0.0
                prow.append(q[live])
                pcol.append(base[q[live]] + off)
                pval.append(wts[ow + q[live], s])
            ps.append(sp.csr_matrix((np.concatenate(pval), (np.concatenate(prow), np.concatenate(pcol))),
                                    shape=(n, (hc + 2) * Wc)))
    return mats, ps


@pytest.mark.parametrize("case", ["random", "maze", "peers"])
def test_coarse_operators_are_galerkin_products(case):
    """Every coarse level's stencil is P^T A P of the level above, rounded to the V-cycle's
    float32 entry by entry, and ``P`` interpolates a constant exactly two cells or more from
    any fixed cell (its weights sum to 1 there, to float32's rounding)."""
    from scipy.ndimage import binary_erosion

    scene = (load_scene(SCENES / "peers.toml", size=64) if case == "peers" else
             load_scene(MAPS[case][0]).with_goal((5, 16) if case == "random" else (1, 1)))
    h = Hierarchy(scene, "temperature")
    mats, ps = _operators(h)
    assert len(mats) >= 3
    eps = np.finfo(np.float32).eps
    for l, p in enumerate(ps):
        g = (p.T @ mats[l] @ p).toarray()
        assert np.all(np.abs(g - mats[l + 1].toarray()) <= eps * np.abs(g) + 1e-12 * np.abs(g).max())
        diagonal, inverse = np.diag(g), h.st.reshape(-1, STRIDE)[h.levels[l + 1][1]:, INVERSE][:g.shape[0]]
        live = diagonal > 1e-12 * np.abs(g).max()
        assert np.allclose(inverse[live] * diagonal[live], 1.0, rtol=4 * eps, atol=0) and not inverse[~live].any()
    sums = np.asarray(ps[0].sum(axis=1)).ravel().reshape(scene.shape[0] + 2, -1)[1:-1, 1:-1]
    f = scene.free
    open_ = binary_erosion(f, np.ones((5, 5), dtype=bool), border_value=0)
    assert np.allclose(sums[open_], 1.0, rtol=0, atol=4 * eps) and (case != "peers" or open_.sum() > 1000)
    assert np.all(sums[~f] == 0.0) and np.all(sums <= 1.0 + 4 * eps)


@pytest.mark.parametrize("column", [31, 32, 33])
def test_one_cell_walls_hold_on_every_level(column):
    """A one-cell wall across the map, at an odd or even column: no coarse point of any level
    interpolates to both sides (the composite prolongation never crosses it), and the
    solves match SuperLU's (the far side, cut off from the goal, at the walls' 1)."""
    kind = np.zeros((70, 90), dtype=np.uint8)
    kind[[0, -1], :] = kind[:, [0, -1]] = WALL
    kind[:, column] = WALL
    kind[40, 10] = GOAL
    scene = Scene(kind, np.where(kind == WALL, 1.0, 0.0), goal=(40, 10))
    h = Hierarchy(scene, "temperature")
    _, ps = _operators(h)
    left = np.zeros((72, 92), dtype=bool)
    left[1:-1, 1:column + 1] = True
    composite = ps[0]
    for p in ps[1:] + [None]:
        support = composite.tocsc()
        for c in range(support.shape[1]):
            rows = support.indices[support.indptr[c]:support.indptr[c + 1]]
            assert left.ravel()[rows].all() or not left.ravel()[rows].any()
        if p is not None:
            composite = composite @ p
    for method in MG:
        r = _temperature(scene, method)
        assert r.converged
        assert np.abs(r.u - direct_solve(scene)).max() <= 1e-8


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


@pytest.mark.parametrize("form", sorted(FORMS))
def test_the_v_cycle_is_a_symmetric_positive_operator(form):
    """CG needs its preconditioner symmetric and positive: ``s . B r = r . B s`` and
    ``r . B r > 0`` for the V-cycle ``B`` on random residuals, to float32's rounding (a
    post-smoothing that is not the pre-smoothing's reverse would miss by percents)."""
    scene = load_scene(SCENES / "peers.toml", size=96)
    serial, order = FORMS[form]
    h = Hierarchy(scene, "temperature", serial=serial, order=order)
    free = np.pad(scene.free, 1).ravel()
    rng = np.random.default_rng(7)
    r, s = (np.where(free, rng.standard_normal(free.size), 0.0) for _ in range(2))
    out = []
    for v in (r, s):
        h.r[:] = v
        h.vcycle(h.r, h.z)
        out.append(np.asarray(h.z, dtype=np.float64).copy())
    br, bs = out
    assert abs(s @ br - r @ bs) <= 1e-5 * np.sqrt((r @ br) * (s @ bs))
    assert r @ br > 0 and s @ bs > 0 and np.all(br[~free] == 0.0)


@pytest.mark.parametrize("serial", [True, False])
def test_level_0_fused_passes_are_a_textbook_two_grid_cycle(serial):
    """On a grid whose next level is the coarsest, the V-cycle (level 0's fused passes) equals
    a two-grid cycle written out in numpy: a red-black sweep from 0, the residual, ``P^T``,
    the exact solve of ``P^T A P``, ``+ P``, the sweep reversed (to float32's rounding)."""
    import scipy.sparse as sp

    scene = load_scene(SCENES / "peers.toml", size=14)
    h = Hierarchy(scene, "temperature", serial=serial)
    assert len(h.levels) == 2
    mats, ps = _operators(h)
    a, p = mats[0], ps[0]
    hh, ww = scene.shape
    n = (hh + 2) * (ww + 2)
    free = np.pad(scene.free, 1).ravel()
    i, j = np.divmod(np.arange(n), ww + 2)
    red, black = free & ((i + j) % 2 == 0), free & ((i + j) % 2 == 1)
    r = np.where(free, np.random.default_rng(3).standard_normal(n), 0.0)

    near = sp.diags(a.diagonal()) - a          # the couplings, >= 0

    def relax(e, points):                      # e = (r + sum of neighbours) / 4 there
        e[points] = (r[points] + (near @ e)[points]) / 4.0
        return e

    e = relax(relax(np.zeros(n), red), black)
    coarse = p.T @ (r - a @ e)
    g = (p.T @ a @ p).toarray()
    live = np.diag(g) > 0
    ec = np.zeros(coarse.size)
    ec[live] = np.linalg.solve(g[np.ix_(live, live)], coarse[live])
    expect = relax(relax(e + p @ ec, black), red)
    h.r[:] = r
    h.vcycle(h.r, h.z)
    got = np.asarray(h.z, dtype=np.float64)
    assert np.abs(got - expect).max() <= 1e-5 * np.abs(expect).max() and np.all(got[~free] == 0.0)
