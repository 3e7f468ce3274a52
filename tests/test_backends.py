"""Backends: probing never kills the caller; Vulkan (lavapipe on CPU) gives the CPU's fields."""

import numpy as np
import pytest
from conftest import LARGE_MAPS, MAPS, SCENES

import lbbc_taichi as lt
from lbbc_taichi import LbbcError, backend, load_scene, solve


def test_probe_reports_every_arch_without_crashing():
    rows = [lt.probe(a) for a in backend.ARCHS]
    assert rows[0]["available"] and rows[0]["f64"]
    assert all(set(r) == {"arch", "available", "f64", "reason"} for r in rows)


def test_unknown_and_unavailable_archs_are_clear_errors():
    with pytest.raises(LbbcError, match="unknown arch 'tpu'"):
        lt.init("tpu")
    missing = [a for a in ("cuda", "metal") if not lt.probe(a)["available"]]
    if missing:
        with pytest.raises(LbbcError, match="available: cpu"):
            lt.init(missing[0])
    assert backend.current() == ("cpu", "f64")


def test_init_is_idempotent():
    before = backend.current()
    lt.init("cpu", "f64")
    assert backend.current() == before


def _middle_goal(path):
    scene = load_scene(path)
    free = np.argwhere(scene.kind == 0)
    return scene.with_goal(tuple(free[len(free) // 2]))


#: (map, method, representation) that Vulkan is compared on against the CPU: every family
#: on the shared 128^2 maze, the default field on both 512^2 maps; the rest with -m slow.
VULKAN_CASES = [("maze", m, "temperature") for m in ("sor", "4egsor", "mgcg")] + [
    ("maze", "4egsor", "complement"), ("maze", "direct", "log"), ("maze", "direct", "complement"),
    ("maze", "ordered-gs", "log"), ("maze512", "direct", "log"), ("random512", "direct", "log")]
VULKAN_SLOW = [("maze", m, "temperature") for m in ("jacobi", "gs", "egsor", "mg", "direct")] + [
    ("maze", "mgcg", "complement"), ("maze", "ordered-eg", "log"), ("maze", "ordered-4eg", "log"),
    ("random512", "4egsor", "temperature"), ("random512", "mgcg", "temperature")]


def _compare_with_vulkan(cases):
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    paths = {"maze": MAPS["maze"][0]} | {k: v[0] for k, v in LARGE_MAPS.items()}
    scenes = {k: _middle_goal(paths[k]) for k in {c[0] for c in cases}}

    def solve_all():
        return {c: solve(scenes[c[0]], c[1], representation=c[2]) for c in cases}

    cpu = solve_all()
    exact = {k: solve(s) for k, s in scenes.items()}           # the CPU's direct log field
    try:
        lt.init("vulkan", "f64")
        vk = solve_all()
    finally:
        lt.init("cpu", "f64")
    for c in cases:
        a, b = cpu[c], vk[c]
        assert b.arch == "vulkan" and b.converged and b.residual == b.residual, c   # checked
        fin = np.isfinite(a.u)
        assert np.array_equal(fin, np.isfinite(b.u)), c
        if c[2] == "log":                        # ordered on the CPU, red-black on Vulkan
            ref = exact[c[0]].u
            assert np.abs(b.u[fin] - ref[fin]).max() <= (1e-9 if c[1] == "direct" else 1e-4), c
        else:
            assert np.abs(b.u[fin] - a.u[fin]).max() <= 1e-9, c
            # multigrid's coarse levels sweep lexicographically on the CPU and by four colours
            # on a device: other smoothers, a few cycles apart (mg on the maze: 20 and 23)
            slack = max(1, a.iterations // 5) if c[1] in ("mg", "mgcg") else 1
            assert abs(b.iterations - a.iterations) <= slack, c
        assert b.omega == pytest.approx(a.omega, abs=1e-9, nan_ok=True), c     # Lanczos


def test_arrays_made_before_an_init_free_nothing_of_the_next_program():
    """Taichi frees a collected ndarray in the program running when it is collected: an
    array made before a reset freed, at its dangling address, a live array of the new
    program (before the fix, in most runs of one round: 3-4 of 400 arrays read another
    array's numbers)."""
    import gc

    import taichi as ti

    def made(count, size, value):
        arrays = [ti.ndarray(ti.i32, shape=size(i)) for i in range(count)]
        for i, a in enumerate(arrays):
            a.from_numpy(np.full(size(i), value(i), np.int32))
        return arrays

    try:
        for _ in range(4):
            lt.init("cpu", "f32")
            old = [ti.ndarray(ti.i32, shape=4) for _ in range(200)]
            lt.init("cpu", "f64")
            new = made(400, lambda i: i % 7 + 1, lambda i: i)
            del old
            gc.collect()
            filler = made(400, lambda i: 9, lambda i: -5)
            assert all(np.array_equal(a.to_numpy(), np.full(i % 7 + 1, i))
                       for i, a in enumerate(new))
            del new, filler
    finally:
        lt.init("cpu", "f64")


def test_vulkan_gives_the_cpu_fields_on_real_maps():
    _compare_with_vulkan(VULKAN_CASES)


@pytest.mark.slow
def test_vulkan_gives_the_cpu_fields_for_every_method():
    _compare_with_vulkan(VULKAN_SLOW)


def test_vulkan_agents_step_as_on_the_cpu():
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    small = load_scene(SCENES / "rooms.toml", size=32)
    field = solve(small)
    starts = lt.random_free_cells(small, 30, seed=2)
    plans = {c: lt.plan(small, field, starts=starts, controller=c) for c in lt.CONTROLLERS}
    try:
        lt.init("vulkan", "f64")
        vk_plans = {c: lt.plan(small, field, starts=starts, controller=c) for c in lt.CONTROLLERS}
        vk_valid = lt.percent_valid(small, field)
    finally:
        lt.init("cpu", "f64")
    assert vk_valid == lt.percent_valid(small, field) == 100.0
    for c, r in plans.items():
        assert vk_plans[c].status == r.status and np.array_equal(vk_plans[c].steps, r.steps), c
        assert all(np.array_equal(a, b) for a, b in zip(vk_plans[c].paths, r.paths)), c


def test_a_serial_triangular_solve_is_cut_short_on_lavapipe_and_the_levels_are_not():
    """The old layout (one thread per goal over every row) left 93 % of a 64^2 room at 0
    on lavapipe; the level schedule solves it; the check refuses a field cut short."""
    from lbbc_taichi.solvers import check, direct

    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    room = lt.SceneBuilder(64).goal((32, 32)).build()
    ref = solve(room)
    try:
        lt.init("vulkan", "f64")
        factor = direct.Factor(room.kind != 1)
        assert factor.depth > 1 and not factor.serial
        field = solve(room)
        factor.serial = True                          # today's layout, on purpose
        rhs = np.zeros((1, factor.n))
        rhs[0, factor.index[32, 32]] = 1.0
        cut = factor.solve(rhs)[0]
    finally:
        lt.init("cpu", "f64")
    assert np.abs(field.u - ref.u).max() <= 1e-12
    assert np.isinf(cut).mean() > 0.5                 # lavapipe's loop limit, as measured
    bad = np.full(room.shape, -np.inf)
    bad[room.kind != 1] = cut - cut[factor.index[32, 32]]
    assert check.residual(room, bad, "log") == float("inf")


def test_float32_refuses_tolerances_it_cannot_reach():
    scene = load_scene(SCENES / "fig3a.toml", size=32)
    try:
        lt.init("cpu", "f32")
        with pytest.raises(LbbcError, match="float32"):
            solve(scene, "sor", tol=1e-10, representation="temperature")
        r = solve(scene, "sor", tol=1e-5, representation="temperature")
        assert r.converged and r.precision == "f32"
    finally:
        lt.init("cpu", "f64")


def test_vulkan_curves_are_the_cpus_on_the_128_maze():
    """The curves' kernel has no exp or log (the log field in scaled arithmetic), so it runs
    on Vulkan: the streamlines, the certified shortest curves (their pull in launches of
    bounded loop passes there) and a body's curves on the shared 128^2 maze are the CPU's,
    point for point."""
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    scene = _middle_goal(MAPS["maze"][0])
    body = scene.with_radius(0.5)
    starts = lt.random_free_cells(scene, 30, seed=4)
    runs = {}
    try:
        for arch in ("cpu", "vulkan"):
            lt.init(arch, "f64")
            field, grown = solve(scene), solve(body)
            runs[arch] = [lt.plan(scene, field, starts=starts, smooth=True),
                          lt.plan(scene, field, starts=starts, smooth=True, shorten=True),
                          lt.plan(body, grown, starts=[s for s in starts if body.kind[tuple(s)] != 1],
                                  smooth=True, shorten=True)]
    finally:
        lt.init("cpu", "f64")
    for cpu, vk in zip(runs["cpu"], runs["vulkan"]):
        assert cpu.curve_status == vk.curve_status and "reached" in cpu.curve_status
        assert len(cpu.curves) == len(vk.curves) > 10
        for a, b in zip(cpu.curves, vk.curves):
            assert a.shape == b.shape and np.array_equal(a, b)


def test_vulkan_teams_are_the_cpus_past_a_launchs_loop_limit(monkeypatch):
    """A team's serial resolution in one launch was cut short on lavapipe from about 5,000
    robots on (6,000: 18,525 collisions in 60 steps, returned as a plan).  In launches of
    bounded passes Vulkan gives the CPU's plans; one launch of 100,000 robots' resolution
    (cut short, as measured from about 60,000 on) is caught by the step's check and refused
    in one line."""
    from lbbc_taichi.agents import team_resolve

    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    scene = load_scene(LARGE_MAPS["random512"][0])
    cells = np.unique(np.asarray(lt.random_free_cells(scene, 110_000, seed=1)), axis=0)
    np.random.default_rng(1).shuffle(cells)
    goals = cells[-64:][np.arange(100_000) % 64]
    plans = {}
    try:
        for arch in ("cpu", "vulkan"):
            lt.init(arch, "f32")
            plans[arch] = lt.plan_together(scene, cells[:8000], goals[:8000], max_steps=30,
                                           patience=30, complete=False)
        monkeypatch.setattr(team_resolve, "SERIAL_PASSES", 1 << 30)     # one launch a loop
        with pytest.raises(LbbcError, match="ended a step's serial resolution early"):
            lt.plan_together(scene, cells[:100_000], goals, max_steps=3, complete=False)
    finally:
        lt.init("cpu", "f64")
    assert plans["vulkan"].total_conflicts == 0
    assert np.array_equal(plans["vulkan"].paths, plans["cpu"].paths)


def test_a_refinement_off_the_cpu_says_it_is_not_done():
    """On lavapipe the refinement's serial kernel was cut short and a plan came back
    unrefined without a word; now it says so."""
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    scene = load_scene(MAPS["random"][0])
    cells = np.asarray(lt.random_free_cells(scene, 40, seed=2))
    try:
        lt.init("vulkan", "f32")
        with pytest.warns(RuntimeWarning, match="runs on the cpu backend only"):
            r = lt.plan_together(scene, cells[:20], cells[20:], refine=True, time_limit=2)
    finally:
        lt.init("cpu", "f64")
    assert r.success and r.refinement == () and r.total_conflicts == 0
