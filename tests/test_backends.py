"""Backends: probing never kills the caller; Vulkan (lavapipe on CPU) gives the CPU's fields."""

import numpy as np
import pytest
from conftest import SCENES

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


def test_vulkan_gives_the_cpu_fields():
    if not lt.probe("vulkan")["available"]:
        pytest.skip(f"vulkan unavailable here: {lt.probe('vulkan')['reason']}")
    scene = load_scene(SCENES / "fig3b.toml", size=64)
    small = load_scene(SCENES / "rooms.toml", size=32)
    temperature = {"representation": "temperature"}
    runs = {(m, 1.8): (scene, {"omega": 1.8, "tol": 1e-11} | temperature) for m in ("sor", "4egsor")}
    runs |= {(m, "auto"): (scene, temperature) for m in ("sor", "egsor", "4egsor")}
    runs[("4egsor", "complement")] = (small, {"representation": "complement"})
    runs[("4egsor", "log")] = (small, {"representation": "log", "tol": 1e-12})   # red-black there
    runs[("direct", "log")] = (small, {"representation": "log"})

    def solve_all():
        return {k: solve(s, k[0], **kw) for k, (s, kw) in runs.items()}

    cpu = solve_all()
    field = cpu[("direct", "log")]
    plans = {c: lt.plan(small, field, starts=lt.random_free_cells(small, 30, seed=2), controller=c)
             for c in lt.CONTROLLERS}
    valid = lt.percent_valid(small, field)
    try:
        lt.init("vulkan", "f64")
        vk = solve_all()
        vk_plans = {c: lt.plan(small, field, starts=lt.random_free_cells(small, 30, seed=2),
                               controller=c) for c in lt.CONTROLLERS}
        vk_valid = lt.percent_valid(small, field)
    finally:
        lt.init("cpu", "f64")
    assert vk_valid == valid == 100.0
    for c, r in plans.items():                      # the agents step alike on both backends
        assert vk_plans[c].status == r.status and np.array_equal(vk_plans[c].steps, r.steps), c
        assert all(np.array_equal(a, b) for a, b in zip(vk_plans[c].paths, r.paths)), c
    for k in cpu:
        assert vk[k].arch == "vulkan"
        assert vk[k].omega == pytest.approx(cpu[k].omega, abs=1e-9, nan_ok=True), k   # Lanczos
        fin = np.isfinite(cpu[k].u)
        assert np.array_equal(fin, np.isfinite(vk[k].u))
        assert np.abs(vk[k].u[fin] - cpu[k].u[fin]).max() <= 1e-9, k
        if k != ("4egsor", "log"):                      # ordered on the CPU, red-black there
            assert abs(vk[k].iterations - cpu[k].iterations) <= 1, k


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
