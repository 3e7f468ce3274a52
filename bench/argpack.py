"""What a kernel's arguments cost a launch: plain, or gathered in one Taichi argpack.

    python bench/argpack.py [--arch cpu] [--launches 3000] [--rounds 5]

One small kernel reads six 1-D arrays and writes one (a serial loop over 4 elements: the
launch is the cost), launched with the seven arrays as plain arguments, with six of them in
an argpack made once and reused, and with the argpack made anew for each launch.  Prints
and writes ``bench/results/argpack-ARCH.md``: microseconds a launch, the median of
``--rounds`` round-robin rounds.  Why the kernels launched every step, level or iteration
keep their plain arguments, and the ones launched a few times a call take argpacks.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import taichi as ti

ROOT = Path(__file__).resolve().parent.parent
nd1 = ti.types.ndarray(ndim=1)
Six = ti.types.argpack(a=nd1, b=nd1, c=nd1, d=nd1, e=nd1, f=nd1)


@ti.kernel
def packed(p: Six, out: nd1, k: ti.f64):
    ti.loop_config(serialize=True)
    for i in range(out.shape[0]):
        out[i] = p.a[i] * k + p.b[i] + p.c[i] + p.d[i] + p.e[i] + p.f[i]


@ti.kernel
def plain(a: nd1, b: nd1, c: nd1, d: nd1, e: nd1, f: nd1, out: nd1, k: ti.f64):
    ti.loop_config(serialize=True)
    for i in range(out.shape[0]):
        out[i] = a[i] * k + b[i] + c[i] + d[i] + e[i] + f[i]


def main(argv=None):
    ap = argparse.ArgumentParser(description="what a kernel's arguments cost a launch")
    ap.add_argument("--arch", default="cpu", choices=("cpu", "vulkan", "cuda"))
    ap.add_argument("--launches", type=int, default=3000, help="launches a round, each way")
    ap.add_argument("--rounds", type=int, default=5, help="round-robin rounds (the median)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"), help="its folder")
    a = ap.parse_args(argv)
    ti.init(arch=getattr(ti, a.arch), default_fp=ti.f64, cpu_max_num_threads=1,
            offline_cache=True)
    arrays = []
    for k in range(7):
        x = ti.ndarray(ti.f64, shape=4)
        x.from_numpy(np.full(4, float(k)))
        arrays.append(x)
    *six, out = arrays
    pack = Six(**dict(zip("abcdef", six)))
    ways = {"plain arguments": lambda: plain(*six, out, 2.0),
            "an argpack made once, reused": lambda: packed(pack, out, 2.0),
            "an argpack made each launch": lambda: packed(Six(**dict(zip("abcdef", six))), out,
                                                          2.0)}
    for call in ways.values():                            # compile
        call()
    ti.sync()
    runs = {name: [] for name in ways}
    for _ in range(a.rounds):
        for name, call in ways.items():
            t = time.perf_counter()
            for _ in range(a.launches):
                call()
            ti.sync()
            runs[name].append((time.perf_counter() - t) / a.launches * 1e6)
    lines = [f"# What a kernel's arguments cost a launch ({a.arch})", "",
             f"    python bench/argpack.py --arch {a.arch} --launches {a.launches} "
             f"--rounds {a.rounds}", "",
             "Six arrays and a scalar into a kernel of a serial loop over 4 elements; the "
             f"median over {a.rounds} round-robin rounds of {a.launches} launches.", "",
             "| arguments | us a launch |", "|---|---|"]
    lines += [f"| {name} | {statistics.median(v):.1f} |" for name, v in runs.items()]
    text = "\n".join(lines) + "\n"
    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"argpack-{a.arch}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
