"""Child-process probe of one Taichi arch: ``python -m lbbc_taichi._probe ARCH``.

Prints one JSON line ``{"arch", "available", "f64", "reason"}``.  Run apart from
the caller because a broken backend may crash the process.
"""

import json
import sys


def main(arch):
    import numpy as np
    import taichi as ti

    from .backend import _ti_arch

    out = {"arch": arch, "available": False, "f64": False, "reason": ""}
    try:
        ti.init(arch=_ti_arch(arch), log_level=ti.ERROR, offline_cache=False)
        got = ti.lang.impl.current_cfg().arch
        if got != _ti_arch(arch):
            out["reason"] = f"taichi fell back to {got.name}"
            return out

        @ti.kernel
        def fill(a: ti.types.ndarray(), s: ti.f32):
            for i in range(a.shape[0]):
                a[i] = s * i

        a = ti.ndarray(ti.f32, shape=4)
        fill(a, 0.5)
        if not np.allclose(a.to_numpy(), [0, 0.5, 1, 1.5]):
            out["reason"] = "wrong result from a test kernel"
            return out
        out["available"] = True
        try:
            b = ti.ndarray(ti.f64, shape=4)

            @ti.kernel
            def fill64(a: ti.types.ndarray(), s: ti.f64):
                for i in range(a.shape[0]):
                    a[i] = s * i + 1e-12

            fill64(b, 0.5)
            out["f64"] = bool(abs(b.to_numpy()[3] - 1.5 - 1e-12) < 1e-15)
        except Exception as e:  # noqa: BLE001 - a backend without f64 raises anything
            out["reason"] = f"no f64: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
    except Exception as e:  # noqa: BLE001 - report, never crash the probe
        out["reason"] = (str(e).splitlines() or [type(e).__name__])[0][:200]
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])), flush=True)
