"""A team plan's sum of costs over time under refinement (``plan_together(refine=True)``):
large-neighbourhood search from PIBT's (or LaCAM's) plan on the MAPF benchmark maps.

    python bench/refine.py [--seconds 10] [--out bench/results]

Teams are the first N queries of each map's ``.scen`` (N = 100, 200, 300, 400 and the
file's full count), one run each with ``time_limit=--seconds`` (the search, where PIBT
stops short, and the refinement share it).  SoC / LB: the sum of costs over the sum of the
``.scen`` optimal lengths, before refinement and at the first improvement after 1, 2 and 5
seconds and at the end; conflicts by the independent check.  Writes refine.md and
refine.json.
"""

import argparse
import json
import sys
from pathlib import Path

import lbbc_taichi as lt
from lbbc_taichi.files import write_text

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "movingai"
CASES = [("random-32-32-20", "random-32-32-20-random-1.scen"),
         ("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-even-3.scen")]
COUNTS = (100, 200, 300, 400, None)
#: Seconds at which the cost is read off its history.
AT = (1.0, 2.0, 5.0)


def run(scene, team, seconds):
    r = lt.plan_together(scene, [q.start for q in team], [q.goal for q in team], refine=True,
                         time_limit=seconds)
    bound = sum(q.optimal_length for q in team)
    history = [(t, c / bound) for t, c in r.refinement] or [(0.0, r.sum_of_costs / bound)]
    at = {f"{t:g}": min((c for s, c in history if s <= t), default=history[0][1]) for t in AT}
    return {"robots": len(team), "success": r.success, "before": history[0][1], "at": at,
            "after": r.sum_of_costs / bound, "improvements": len(history) - 1,
            "makespan": r.makespan, "conflicts": r.total_conflicts, "seconds": r.seconds}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    rows = []
    for name, scen in CASES:
        scene, queries = lt.load_scene(DATA / f"{name}.map"), lt.load_scenarios(DATA / scen)
        lt.plan_together(scene, [q.start for q in queries[:8]], [q.goal for q in queries[:8]],
                         refine=True, time_limit=0.5)             # compile the kernels first
        for n in COUNTS:
            rows.append({"map": name} | run(scene, queries[:n or len(queries)], a.seconds))
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    write_text(Path(a.out) / "refine.json", json.dumps(rows, indent=1))
    text = markdown(rows, a)
    write_text(Path(a.out) / "refine.md", text)
    print(text)


def markdown(rows, a):
    lines = ["# A team's sum of costs under refinement (cpu, 2 cores)", "",
             f"`python bench/refine.py --seconds {a.seconds:g}`: the first N queries of each "
             "`.scen`, `plan_together(refine=True, time_limit=...)`, one run each; SoC / LB: "
             "the sum of costs over the sum of the `.scen` optimal lengths; *before*: the "
             "plan refinement starts from; *at 1 s* etc.: the best found by then; seconds: "
             "`TeamResult.seconds` (stepping, search and refinement).", "",
             "| map | robots | before | " + " | ".join(f"at {t:g} s" for t in AT)
             + " | after | improvements | makespan | conflicts | seconds |",
             "|---|---|---|" + "---|" * len(AT) + "---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['robots']} | {r['before']:.3f} | "
                     + " | ".join(f"{r['at'][f'{t:g}']:.3f}" for t in AT)
                     + f" | **{r['after']:.3f}** | {r['improvements']} | {r['makespan']} | "
                     f"{r['conflicts']} | {r['seconds']:.1f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
