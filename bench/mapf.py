"""Teams on the MAPF field's own model beside LaCAM3, in one run on one machine.

    python bench/mapf.py --lacam3 BUILD_DIR [--maps NAME ...] [--agents 50 100 200 300 400 0]
                         [--limits 1 10] [--out bench/results]

LaCAM3 (Okumura, "Engineering LaCAM*", AAMAS 2024) is run as its own executable, built from
``../shared/peers/lacam3`` by its ``build.sh`` into ``BUILD_DIR`` when ``BUILD_DIR/main`` is
missing; none of its code is in this project.  Instances: the first N queries of each map's
``.scen`` (N = 0: the file's full count).  For each instance and time limit the two run one
after the other, in alternating order: LaCAM3 as ``main -m MAP -i SCEN -N N -t LIMIT``, we as
``plan_together(moves=4, refine=True, time_limit=LIMIT)`` (PIBT, LaCAM's search where it stops
short, then the refinement for what the limit leaves).  Every plan of both is written in
LaCAM's result format and checked by :func:`lbbc_taichi.agents.plan_file.check_plan`, the
check behind ``lbbc check-plan``; its figures are the ones tabled.  *first*: seconds to the
first plan (LaCAM3's ``comp_time_initial_solution``; ours ``first_plan_seconds``, the fields
and set-up included); *seconds*: the whole run (LaCAM3's ``comp_time``; ours the call);
SoC / LB against the sum of 4-connected BFS distances.

The second table is the SoC over time, at the checkpoints ``--at`` (seconds from the call,
default 1 2 5 10), of the run with the longest limit: ours from its refinement's trace
(``TeamResult.refinement``, after ``first_plan_seconds``); LaCAM3's from its runs with each
limit (checked, as in the first table: its SoC at a time is what a user stopping it then
gets) and its own ``checkpoints=`` (``--checkpoints-duration 1``), which hold its search's
cost, the *sum of loss* (a robot resting on its goal costs nothing until it leaves again), not
the SoC.  Writes mapf.md and mapf.json.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import lbbc_taichi as lt
from lbbc_taichi.agents.plan_file import check_plan, read_header, write_plan
from lbbc_taichi.errors import LbbcError
from lbbc_taichi.files import write_text

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "movingai"
PEER = ROOT.parent / "shared" / "peers" / "lacam3"
MAPS = {"random-32-32-20": "random-32-32-20-random-1.scen",
        "warehouse-10-20-10-2-1": "warehouse-10-20-10-2-1-even-3.scen",
        "maze-128-128-10": "maze-128-128-10-even-2.scen",
        "random512-20-0": "random512-20-0.map.scen",
        "maze512-1-1": "maze512-1-1.map.scen"}


def lacam3(build):
    """The LaCAM3 executable in ``build``, built there first when it is missing."""
    exe = Path(build) / "main"
    if not exe.exists():
        print(f"mapf: building LaCAM3 into {build} (about a minute)", file=sys.stderr)
        subprocess.run(["bash", str(PEER / "build.sh"), str(build)], check=True,
                       stdout=subprocess.DEVNULL)
    return exe


def run_lacam3(exe, m, scen, n, limit, folder):
    out = Path(folder) / f"lacam3-{m.stem}-{n}-{limit}.txt"
    t0 = time.perf_counter()
    subprocess.run([str(exe), "-m", str(m), "-i", str(scen), "-N", str(n), "-t", str(limit),
                    "-o", str(out), "-v", "0", "--checkpoints-duration", "1"], check=True,
                   stdout=subprocess.DEVNULL, timeout=limit + 120)
    wall = time.perf_counter() - t0
    header = read_header(out) if out.exists() else {}
    first = float(header.get("comp_time_initial_solution", "nan")) / 1000.0
    loss = [int(v) for v in header.get("checkpoints", "").split(",") if v.strip()]
    # checkpoint k is the cost at k seconds; -1 where there was no plan yet
    return out, first, wall, {k: v for k, v in enumerate(loss) if v >= 0}


def run_ours(scene, m, queries, limit, folder):
    out = Path(folder) / f"ours-{m.stem}-{len(queries)}-{limit}.txt"
    t0 = time.perf_counter()
    r = lt.plan_together(scene, [q.start for q in queries], [q.goal for q in queries], moves=4,
                         refine=True, time_limit=limit)
    wall = time.perf_counter() - t0
    write_plan(out, r, m, comp_time_ms=1000.0 * wall)
    trace = [(r.first_plan_seconds + s, soc) for s, soc in r.refinement]
    if r.success and not trace:
        trace = [(r.first_plan_seconds, r.sum_of_costs)]
    if trace and trace[-1][1] != r.sum_of_costs:
        raise SystemExit(f"mapf: the refinement's last SoC {trace[-1][1]} is not the plan's "
                         f"{r.sum_of_costs}")
    return out, r.first_plan_seconds, wall, trace


def row(solver, name, n, limit, scene, result, first, wall, m, trace):
    try:
        if read_header(result).get("solved") == "0":
            raise LbbcError("no plan in the limit")
        got = check_plan(scene, result, moves=4, map_file=m)
        check = "ok"
    except LbbcError as e:                       # a plan that breaks a rule: tabled as such
        got, check = {"solved": False, "soc": None, "soc_lb": None, "makespan": None}, str(e)
    solved = bool(got["solved"]) and check == "ok"
    return {"map": name, "agents": n, "limit": limit, "solver": solver, "solved": solved,
            "first_seconds": first if solved else None, "seconds": wall, "soc": got["soc"],
            "soc_lb": got["soc_lb"], "soc_over_lb": (got["soc"] / got["soc_lb"]
                                                    if solved and got["soc_lb"] else None),
            "makespan": got["makespan"] if solved else None, "check": check,
            "trace": trace if solved else ([] if solver == "lbbc-taichi" else {})}


def soc_at(trace, t):
    """Our SoC at ``t`` seconds from the call: the last of the trace's ``(seconds, SoC)`` by
    then (None before the first plan)."""
    got = [soc for s, soc in trace if s <= t]
    return got[-1] if got else None


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lacam3", required=True, metavar="BUILD_DIR",
                    help="where LaCAM3's executable is, or is to be built")
    ap.add_argument("--maps", nargs="*", default=["random-32-32-20", "warehouse-10-20-10-2-1"],
                    choices=sorted(MAPS))
    ap.add_argument("--agents", nargs="*", type=int, default=[50, 100, 200, 300, 400, 0])
    ap.add_argument("--limits", nargs="*", type=float, default=[1.0, 10.0])
    ap.add_argument("--at", nargs="*", type=float, default=[1.0, 2.0, 5.0, 10.0],
                    help="the SoC-over-time table's checkpoints, seconds from the call")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args()
    exe = lacam3(a.lacam3)
    lt.init("cpu")
    rows, k = [], 0
    with tempfile.TemporaryDirectory() as folder:
        for name in a.maps:
            m, scen = DATA / f"{name}.map", DATA / MAPS[name]
            scene = lt.load_scene(m)
            every = lt.load_scenarios(scen)
            lt.plan_together(scene, [every[0].start], [every[0].goal], moves=4)   # kernels
            for n in a.agents:
                queries = every[:n] if n else every
                for limit in a.limits:
                    runs = [("lacam3", lambda: run_lacam3(exe, m, scen, len(queries), limit,
                                                          folder)),
                            ("lbbc-taichi", lambda: run_ours(scene, m, queries, limit, folder))]
                    for solver, go in (runs if k % 2 == 0 else runs[::-1]):
                        result, first, wall, trace = go()
                        rows.append(row(solver, name, len(queries), limit, scene, result,
                                        first, wall, m, trace))
                        r = rows[-1]
                        print(f"{name} N={r['agents']} t={limit:g} {solver}: solved "
                              f"{r['solved']}, first {fmt(r['first_seconds'], '.2f')} s, "
                              f"SoC/LB {fmt(r['soc_over_lb'], '.3f')}, {r['check']}",
                              file=sys.stderr, flush=True)
                    k += 1
    out = Path(a.out)
    write_text(out / "mapf.json", json.dumps(rows, indent=1) + "\n")
    lines = ["# MAPF on the 4-connected model: lbbc-taichi beside LaCAM3, one run", "",
             f"`python bench/mapf.py --lacam3 BUILD --maps {' '.join(a.maps)} --agents "
             f"{' '.join(map(str, a.agents))} --limits {' '.join(f'{v:g}' for v in a.limits)}`"
             " (2-core VM, the CPU backend). Every plan checked by `check_plan` (the check "
             "behind `lbbc check-plan`); *first*: seconds to the first plan; *seconds*: the "
             "whole run; SoC / LB against the sum of 4-connected BFS distances.", "",
             "| map | N | limit s | solver | solved | first s | seconds | SoC | LB | SoC/LB | "
             "makespan | check |", "|---|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['agents']} | {r['limit']:g} | {r['solver']} | "
                     f"{'yes' if r['solved'] else 'no'} | {fmt(r['first_seconds'], '.3f')} | "
                     f"{r['seconds']:.2f} | {fmt(r['soc'], '')} | {fmt(r['soc_lb'], '')} | "
                     f"{fmt(r['soc_over_lb'], '.3f')} | {fmt(r['makespan'], '')} | "
                     f"{r['check'][:60]} |")
    top = max(a.limits)
    at = [t for t in a.at if t <= top]
    lines += ["", f"## SoC over time ({top:g} s runs)", "",
              "Ours: the refinement's trace of the one run. LaCAM3 SoC: its runs with each "
              "limit, checked. LaCAM3 loss: its own checkpoints, the sum of loss, not the SoC "
              "(a robot resting on its goal costs nothing until it leaves again).", "",
              "| map | N | LB | " + " | ".join(f"ours @{t:g} s" for t in at) + " | "
              + " | ".join(f"LaCAM3 SoC @{t:g} s" for t in a.limits) + " | "
              + " | ".join(f"LaCAM3 loss @{t:g} s" for t in at) + " |",
              "|---|---:|---:|" + "---:|" * (2 * len(at) + len(a.limits))]
    keyed = {(r["map"], r["agents"], r["limit"], r["solver"]): r for r in rows}
    for (name, n, limit, solver), r in keyed.items():
        if limit != top or solver != "lbbc-taichi":
            continue
        peer = keyed[name, n, top, "lacam3"]
        lb = r["soc_lb"] or peer["soc_lb"]
        lines.append(f"| {name} | {n} | {fmt(lb, '')} | "
                     + " | ".join(fmt(soc_at(r["trace"], t), ".0f") for t in at) + " | "
                     + " | ".join(fmt(keyed[name, n, v, "lacam3"]["soc"], "")
                                  for v in a.limits) + " | "
                     + " | ".join(fmt(peer["trace"].get(int(t)), "") for t in at) + " |")
    write_text(out / "mapf.md", "\n".join(lines) + "\n")
    print(f"wrote {out / 'mapf.md'}")


if __name__ == "__main__":
    main()
