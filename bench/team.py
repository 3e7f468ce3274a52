"""Robots that see each other, on the MAPF benchmark maps: success, makespan, sum of costs
against the lower bound, seconds, conflicts; and robot-steps per second for a big team.

    python bench/team.py [--repeats 3] [--big 10000 100000] [--big-1024 100000]
                         [--big-steps 200] [--moves 8 4] [--scale-only] [--out bench/results]

Teams are the first N queries of each map's ``.scen`` (N = 50, 100, 200, 300, 400 and the
file's full count on random-32-32-20 and warehouse, 100 and 400 on maze-128), run complete
(PIBT, then LaCAM's search where it stops short: the default), with PIBT alone, and with
LBBC's wander then LaCAM, round-robin: every repeat runs every case once.  Seconds are ``TeamResult.seconds``
(stepping; the fields' direct solves and set-up apart), medians of the repeats; the plans
themselves do not change between repeats (same seed).  The lower bound is the sum of the
``.scen`` optimal lengths.  Conflicts are counted by :mod:`lbbc_taichi.agents.conflicts`.
The big teams: each ``--big`` count of robots on distinct random free cells of
random512-20-0 (each ``--big-1024`` count: of that map tiled 2 x 2, 1024^2 in an outer wall),
heading for 64 shared goals, ``--big-steps`` steps without recorded paths;
milliseconds a step and robot-steps a second, medians of the repeats, after a short run that
loads the kernels.  Lifelong: 100, 200 and 400 robots on the warehouse map for
1,000 steps (:data:`LIFELONG`).  Writes team.md and team.json; with ``--scale-only`` only
the big teams, to team-scale.md and team-scale.json.
"""

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

import lbbc_taichi as lt
from lbbc_taichi.files import write_text

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "movingai"
#: N = None: the ``.scen``'s full count.
CASES = [("random-32-32-20", "random-32-32-20-random-1.scen", (50, 100, 200, 300, 400, None)),
         ("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-even-3.scen",
          (50, 100, 200, 300, 400, None)),
         ("maze-128-128-10", "maze-128-128-10-even-2.scen", (100, 400))]
#: (controller, complete): PIBT then LaCAM where it stops short (the default), PIBT alone,
#: and LBBC's wander then LaCAM.
VARIANTS = (("descent", True), ("descent", False), ("lbbc", True))


def run_case(scene, team, controller, complete):
    r = lt.plan_together(scene, [q.start for q in team], [q.goal for q in team],
                         controller=controller, complete=complete)
    bound = sum(q.optimal_length for q in team)
    return {"reached_percent": 100.0 * r.reached.mean(), "success": r.success,
            "makespan": r.makespan, "soc_ratio": r.sum_of_costs / bound,
            "conflicts": r.total_conflicts, "steps": r.steps,
            "seconds": r.seconds, "setup_seconds": r.setup_seconds,
            "status": {s: r.status.count(s) for s in sorted(set(r.status))}}


def big_map(tiles):
    """random512-20-0, tiled ``tiles x tiles`` (in an outer wall where tiled)."""
    scene = lt.load_scene(DATA / "random512-20-0.map")
    if tiles == 1:
        return scene
    kind = np.tile(scene.kind, (tiles, tiles))
    kind[[0, -1], :] = lt.WALL
    kind[:, [0, -1]] = lt.WALL
    return lt.Scene(kind, np.where(kind == lt.WALL, 1.0, 0.0), name=f"random512-20-0 x{tiles}^2")


def big_team(n, steps, tiles=1, moves=8):
    scene = big_map(tiles)
    cells = np.unique(np.asarray(lt.random_free_cells(scene, 2 * n, seed=1)), axis=0)
    np.random.default_rng(0).shuffle(cells)
    goals = cells[n:n + 64][np.arange(n) % 64]
    r = lt.plan_together(scene, cells[:n], goals, record_paths=False, max_steps=steps,
                         patience=steps, moves=moves)
    return {"map": scene.name, "size": scene.shape[0], "robots": n, "goals": 64, "moves": moves,
            "steps": r.steps, "seconds": r.seconds,
            "setup_seconds": r.setup_seconds, "robot_steps_per_second": r.robot_steps_per_second,
            "reached": int(r.reached.sum()), "density": n / int(np.count_nonzero(scene.free))}


def big_teams(counts, steps, repeats, counts_1024=(), moves=(8,)):
    """Each count's big team (``counts`` on the 512^2 map, ``counts_1024`` on it tiled to
    1024^2), round-robin over ``repeats``: the last run's row with the medians of the
    seconds, the milliseconds a step and the robot-steps a second."""
    cases = [(n, 1, m) for n in counts for m in moves] + [(n, 2, m) for n in counts_1024
                                                           for m in moves]
    runs = {c: [] for c in cases}
    for m in moves:
        big_team(1000, 5, moves=m)          # loads the kernels: no repeat times Taichi's start
    for _ in range(repeats):
        for n, tiles, m in cases:
            runs[(n, tiles, m)].append(big_team(n, steps, tiles, m))
            print("big", json.dumps(runs[(n, tiles, m)][-1]), file=sys.stderr, flush=True)
    out = []
    for v in runs.values():
        row = dict(v[-1])
        for k in ("seconds", "setup_seconds", "robot_steps_per_second"):
            row[k] = statistics.median(b[k] for b in v)
        row["ms_per_step"] = statistics.median(1e3 * b["seconds"] / b["steps"] for b in v)
        out.append(row)
    return out


def big_lines(big, repeats):
    lines = [f"Big teams on random512-20-0 and on it tiled 2 x 2 (1024^2; 64 shared goals, no "
             f"recorded paths; medians of {repeats}):", "",
             "| map | moves | robots | density | steps | ms / step | robot-steps / s | set-up s |",
             "|---|---|---|---|---|---|---|---|"]
    for b in big:
        lines.append(f"| {b['size']}^2 | {b['moves']} | {b['robots']:,} | "
                     f"{100 * b['density']:.1f} % | "
                     f"{b['steps']} | "
                     f"{b['ms_per_step']:.2f} | {b['robot_steps_per_second']:.3g} | "
                     f"{b['setup_seconds']:.2f} |")
    return lines + [""]


#: Lifelong runs: robots on the warehouse, steps, random tasks (seeded) per robot.
LIFELONG = ("warehouse-10-20-10-2-1", (100, 200, 400), 1000, 20)


def lifelong(scene, n, steps, per_robot, complete):
    """``n`` robots on distinct random cells of the largest region serving a shared queue of
    ``per_robot * n`` random tasks for ``steps`` steps (windowed PIBT; ``complete``: LaCAM's
    search for a window once a task has waited too long)."""
    from lbbc_taichi.scene import largest_region

    region = largest_region(scene)
    rng = np.random.default_rng(n)
    starts = region[rng.choice(len(region), n, replace=False)]
    tasks = region[rng.choice(len(region), per_robot * n)]
    r = lt.plan_lifelong(scene, starts, tasks, steps=steps, complete=complete)
    return {"robots": n, "complete": complete, "searches": r.searches, "steps": steps, "tasks_done": r.tasks_done, "throughput": r.throughput,
            "service_median": float(np.median(r.service)) if len(r.service) else None,
            "longest_wait": r.longest_wait, "conflicts": r.conflicts,
            "ms_per_step": 1e3 * r.seconds_per_step}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--big", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--big-1024", type=int, nargs="*", default=[100_000])
    ap.add_argument("--big-steps", type=int, default=200)
    ap.add_argument("--scale-only", action="store_true")
    ap.add_argument("--moves", type=int, nargs="+", default=[8], choices=(4, 8),
                    help="the big teams' models (8: and diagonals; 4: the MAPF benchmarks')")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    lt.init("cpu")
    if a.scale_only:
        big = big_teams(a.big, a.big_steps, a.repeats, a.big_1024, a.moves)
        write_text(Path(a.out) / "team-scale.json", json.dumps(big, indent=1))
        text = "\n".join(["# Big teams (cpu, 2 cores)", "",
                          f"`python bench/team.py --repeats {a.repeats} --big "
                          f"{' '.join(map(str, a.big))} --big-1024 "
                          f"{' '.join(map(str, a.big_1024))} --big-steps {a.big_steps} "
                          f"--moves {' '.join(map(str, a.moves))} --scale-only`.",
                          ""] + big_lines(big, a.repeats))
        write_text(Path(a.out) / "team-scale.md", text)
        print(text)
        return
    maps = {name: (lt.load_scene(DATA / f"{name}.map"), lt.load_scenarios(DATA / scen))
            for name, scen, _ in CASES}
    keys = [(name, n or len(maps[name][1]), c, full) for name, _, ns in CASES for n in ns
            for c, full in VARIANTS]
    runs = {k: [] for k in keys}
    for _ in range(a.repeats):
        for name, n, c, full in keys:
            scene, queries = maps[name]
            runs[(name, n, c, full)].append(run_case(scene, queries[:n], c, full))
            print(name, n, c, full, json.dumps(runs[(name, n, c, full)][-1]), file=sys.stderr,
                  flush=True)
    rows = []
    for k, v in runs.items():
        row = dict(v[-1])
        row["seconds"] = statistics.median(x["seconds"] for x in v)
        row["setup_seconds"] = statistics.median(x["setup_seconds"] for x in v)
        rows.append({"map": k[0], "robots": k[1], "controller": k[2], "complete": k[3]} | row)
    big = big_teams(a.big, a.big_steps, a.repeats, a.big_1024, a.moves)
    name, counts, steps, per = LIFELONG
    life = [lifelong(lt.load_scene(DATA / f"{name}.map"), n, steps, per, full)
            for n in counts for full in (True, False)]
    for row in life:
        print("lifelong", json.dumps(row), file=sys.stderr, flush=True)
    write_text(Path(a.out) / "team.json", json.dumps({"teams": rows, "big": big,
                                                      "lifelong": life}, indent=1))
    text = markdown(rows, big, a, life)
    write_text(Path(a.out) / "team.md", text)
    print(text)


def markdown(rows, big, a, life=()):
    lines = ["# Robots that see each other (cpu, 2 cores)", "",
             f"`python bench/team.py --repeats {a.repeats} --big {' '.join(map(str, a.big))} "
             f"--big-1024 {' '.join(map(str, a.big_1024))} --big-steps {a.big_steps}`.  "
             "Teams: the first N queries of each `.scen`; SoC / LB: the sum "
             "of costs (1 per wait or orthogonal move, sqrt 2 per diagonal, up to each robot's "
             "last arrival) over the sum of the `.scen` optimal lengths; conflicts from the "
             "independent check (vertex + swap + crossing diagonals); seconds: stepping, "
             "median of the repeats (set-up: the direct solves of the fields and the device "
             "arrays; stepping includes LaCAM's search).", "",
             "| map | robots | controller | complete | reached % | makespan | SoC / LB | "
             "conflicts | stepping s | set-up s | end |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        end = ", ".join(f"{k} {v}" for k, v in r["status"].items())
        lines.append(f"| {r['map']} | {r['robots']} | {r['controller']} | "
                     f"{'LaCAM' if r['complete'] else 'PIBT alone'} | "
                     f"{r['reached_percent']:.1f} | {r['makespan']} | {r['soc_ratio']:.3f} | "
                     f"{r['conflicts']} | {r['seconds']:.3f} | {r['setup_seconds']:.3f} | {end} |")
    lines += [""] + big_lines(big, a.repeats)
    if life:
        lines += [f"Lifelong (`lt.plan_lifelong`, windowed PIBT, windows of 8 steps) on "
                  f"{LIFELONG[0]}: a shared queue of {LIFELONG[3]} random tasks per robot, "
                  f"{LIFELONG[2]} steps, one run each; the longest wait is the longest any task "
                  "waited, finished (its service) or not (its age at the end); *complete*: a "
                  "window goes on with LaCAM's search once a task has waited 2 (H + W) steps "
                  "(*searches*: how many), up to the jammed robots' arrival.", "",
                  "| robots | complete | searches | tasks done | throughput (tasks / step) | "
                  "service median | longest wait | conflicts | ms / step |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in life:
            lines.append(f"| {r['robots']} | {'LaCAM' if r['complete'] else 'PIBT alone'} | "
                         f"{r['searches']} | {r['tasks_done']} | {r['throughput']:.3f} | "
                         f"{r['service_median']} | {r['longest_wait']} | {r['conflicts']} | "
                         f"{r['ms_per_step']:.1f} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
