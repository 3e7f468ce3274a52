"""Auto omega against the best omega of a scan, 4EGSOR, on every scene and the Moving AI maze.

    python bench/auto_omega.py [--sizes 128 256] [--method 4egsor] [--out bench/results]

The scan is the paper's procedure: omega from 1.00 to 1.98 in steps of 0.02, then steps
of 0.002 within 0.03 of the best.  Iteration counts are deterministic, so this needs no
repeats.  Writes auto-omega.md.
"""

import argparse
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.files import write_text
from lbbc_taichi.solvers import omega_scan

ROOT = Path(__file__).resolve().parent.parent


def best_scanned(scene, method):
    coarse = omega_scan(scene, method, np.arange(1.0, 1.995, 0.02))
    w0 = min((n, w) for w, n in coarse.items() if n is not None)[1]
    fine = omega_scan(scene, method, np.arange(w0 - 0.03, min(w0 + 0.03, 1.999), 0.002))
    return min((n, w) for w, n in fine.items() if n is not None)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--method", default="4egsor")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    scenes = [(f"{p.stem} {n}", lt.load_scene(p, size=n)) for p in sorted((ROOT / "scenes").glob("*.toml"))
              for n in a.sizes]
    maze = ROOT / "tests" / "data" / "movingai" / "maze-128-128-10.map"
    scenes.append(("movingai maze-128-128-10, goal (68, 68)", lt.load_scene(maze).with_goal((68, 68))))
    lines = [f"# Auto omega against the best scanned omega ({a.method})", "",
             f"Command: `python bench/auto_omega.py --sizes {' '.join(map(str, a.sizes))}`. "
             "Auto: Lanczos estimate of the block Jacobi radius mu; Young's omega for it, "
             "raised by 2 % of 2 - omega.", "",
             "| scene | auto omega | auto iterations | best scanned omega | best iterations | ratio |",
             "|---|---|---|---|---|---|"]
    worst = 0.0
    for name, scene in scenes:
        auto = lt.solve(scene, a.method, representation="temperature")
        n, w = best_scanned(scene, a.method)
        worst = max(worst, auto.iterations / n)
        lines.append(f"| {name} | {auto.omega:.4f} | {auto.iterations} | {w:.3f} | {n} | "
                     f"{auto.iterations / n:.3f} |")
        print(lines[-1], flush=True)
    lines += ["", f"Worst ratio: {worst:.3f} (the issue asks for at most 1.10)."]
    write_text(Path(a.out) / "auto-omega.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
