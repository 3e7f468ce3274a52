"""Table I: iterations, max change and solve seconds per method, omega = 1.88 and auto.

    python bench/table1.py [--sizes 128 256 512] [--scenes empty fig3a fig3b] [--repeats 3]

Writes bench/results/table1.md and .json.  Paper's Table I (128/256/512):
SOR 1314/5059/18699, EGSOR 962/3768/13982, 4EGSOR 640/2609/9783 iterations.
"""

import argparse
import json
import statistics
import sys
from pathlib import Path

import lbbc_taichi as lt

PAPER = {"gs": (21552, 78522, 281220), "sor": (1314, 5059, 18699),
         "egsor": (962, 3768, 13982), "4egsor": (640, 2609, 9783)}
SIZES = (128, 256, 512)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--scenes", nargs="+", default=["empty", "fig3a", "fig3b"])
    ap.add_argument("--methods", nargs="+", default=["sor", "egsor", "4egsor"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    rows = []
    for name in a.scenes:
        for n in a.sizes:
            scene = lt.load_scene(Path(__file__).parent.parent / "scenes" / f"{name}.toml", size=n)
            for m in a.methods:
                for w in (1.88, "auto"):
                    runs = [lt.solve(scene, m, omega=w) for _ in range(a.repeats)]
                    r = runs[0]
                    row = {"scene": name, "size": n, "method": m, "omega": w,
                           "omega_used": r.omega, "iterations": r.iterations,
                           "max_change": r.max_change,
                           "seconds": statistics.median(x.seconds for x in runs),
                           "compile_seconds": r.compile_seconds,
                           "paper": PAPER[m][SIZES.index(n)] if n in SIZES else None}
                    rows.append(row)
                    print(json.dumps(row), file=sys.stderr)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table1.json").write_text(json.dumps(rows, indent=1))
    lines = ["| scene | size | method | omega | iterations | paper | max change | seconds (median) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w = "1.88" if r["omega"] == 1.88 else f"auto ({r['omega_used']:.4f})"
        lines.append(f"| {r['scene']} | {r['size']} | {r['method']} | {w} | {r['iterations']} | "
                     f"{r['paper'] if r['omega'] == 1.88 else ''} | {r['max_change']:.4g} | {r['seconds']:.3f} |")
    (out / "table1.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
