"""How far the half-sweep's field is from the full grid's: both systems solved by SuperLU.

A half-sweep method (``hs-sor``, ``hs-egsor``, ``hs-4egsor``) converges to its own system --
the rotated stencil on one colour of the checkerboard, the five-point one on the other --
not to the five-point field (:mod:`lbbc_taichi.solvers.halfsweep`).  For the paper's scenes
at each size this prints the largest and the median difference of the two solutions over
the free cells, in ``u`` and relative to ``1 - u``.

    python bench/halfsweep.py [--sizes 128 256 512] [--out bench/results/halfsweep/difference.md]
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.bench import DEFAULT_SCENES, _superlu, scene_path  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512])
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    lines = ["# The half-sweep's field against the full grid's (both by SuperLU)", "",
             f"`python bench/halfsweep.py --sizes {' '.join(map(str, args.sizes))}`", "",
             "| scene | size | max abs(u_hs - u) | median | median relative to 1 - u |",
             "|---|---|---|---|---|"]
    for name in DEFAULT_SCENES:
        for n in args.sizes:
            s = lt.load_scene(scene_path(name), size=n)
            full = _superlu(s.kind, s.values, s.outside)
            half = _superlu(s.kind, s.values, s.outside, "half-sweep")
            free = s.kind == lt.FREE
            d = np.abs(full - half)[free]
            rel = d / np.maximum(1.0 - full[free], 1e-300)
            lines.append(f"| {name} | {n} | {d.max():.3g} | {np.median(d):.3g} | "
                         f"{np.median(rel):.3g} |")
            print(lines[-1], flush=True)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
