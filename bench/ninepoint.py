"""What planning gains from the nine-point field: plain descent's and LBBC's plans on the
paper's temperature field solved by 4EGSOR (five-point) and by 4EG9L (nine-point).

For each scene at 128^2, 200 random free starts (seed 0): the percent of goal-connected
cells plain descent gets home from (``percent_valid``), and for descent and LBBC the
percent of the starts that reached the goal and their mean length (cells, octile moves).

    python bench/ninepoint.py [--size 128] [--starts 200] [--out bench/results/ninepoint-planning.md]
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import lbbc_taichi as lt  # noqa: E402
from lbbc_taichi.bench import scene_path  # noqa: E402
from lbbc_taichi.scene import random_free_cells  # noqa: E402

SCENES = ("fig3b", "rooms", "maze", "cluttered")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--starts", type=int, default=200)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    lt.init("cpu", "f64")
    lines = ["# Planning on the five-point and the nine-point temperature field", "",
             f"`python bench/ninepoint.py --size {args.size} --starts {args.starts}`", "",
             "| scene | field | % valid | descent reached % | descent mean length | "
             "LBBC reached % | LBBC mean length |", "|---|---|---|---|---|---|---|"]
    for name in SCENES:
        s = lt.load_scene(scene_path(name), size=args.size)
        starts = random_free_cells(s, args.starts, 0)
        for method in ("4egsor", "4egsor9"):
            u = lt.solve(s, method, representation="temperature").u
            cells = [f"{lt.percent_valid(s, u, representation='temperature'):.1f}"]
            for controller in ("descent", "lbbc"):
                r = lt.plan(s, u, starts=starts, controller=controller, representation="temperature")
                ok = np.array([x == "reached" for x in r.status])
                mean = np.mean(np.asarray(r.lengths)[ok]) if ok.any() else float("nan")
                cells += [f"{100 * ok.mean():.1f}", f"{mean:.2f}"]
            lines.append(f"| {name} | {method} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
