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
    cpu = {m: solve(scene, m, omega=1.8, tol=1e-11) for m in ("sor", "4egsor")}
    try:
        lt.init("vulkan", "f64")
        vk = {m: solve(scene, m, omega=1.8, tol=1e-11) for m in cpu}
    finally:
        lt.init("cpu", "f64")
    for m in cpu:
        assert vk[m].arch == "vulkan"
        assert np.abs(vk[m].u - cpu[m].u).max() <= 1e-9
        assert abs(vk[m].iterations - cpu[m].iterations) <= 1


def test_float32_refuses_tolerances_it_cannot_reach():
    scene = load_scene(SCENES / "fig3a.toml", size=32)
    try:
        lt.init("cpu", "f32")
        with pytest.raises(LbbcError, match="float32"):
            solve(scene, tol=1e-10)
        r = solve(scene, "sor", tol=1e-5)
        assert r.converged and r.precision == "f32"
    finally:
        lt.init("cpu", "f64")
