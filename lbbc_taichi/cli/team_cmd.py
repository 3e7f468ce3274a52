"""``lbbc team MAP SCEN --agents N``: the first N queries of a MAPF scenario as one team
(or ``--robots FILE``: starts and goals from a CSV)."""

import sys

from .common import (add_backend_args, add_body_args, add_gif_arg, add_json_arg, add_planner_arg,
                     add_quiet_arg,
                     at_least, check_free_line, emit, out_file, read_cells_of, real, seed, use_planner,
                     with_body)

HELP = "plan the first N queries of a .scen file (or a CSV of robots) as one team that never collides"


def add_args(p):
    p.add_argument("map", help="the map (.map, .yaml, .png, .toml)")
    p.add_argument("scen", nargs="?", default=None,
                   help="the .scen file (a MAPF instance: the first N lines are N robots)")
    p.add_argument("--robots", metavar="FILE", default=None,
                   help="a CSV of start_row,start_col,goal_row,goal_col, one robot a line "
                        "(instead of SCEN)")
    p.add_argument("--robots-xy", metavar="FILE", default=None,
                   help="the same in metres on a ROS map: start_x,start_y,goal_x,goal_y")
    p.add_argument("--agents", type=at_least(1), default=None, metavar="N",
                   help="robots: the first N queries (required with SCEN; with --robots, "
                        "default all)")
    p.add_argument("--patience", type=at_least(1), default=None,
                   help="steps in which no robot comes closer before the team stops (default "
                        "H + W): then robots that kept moving are 'livelock', those that stood "
                        "still 'stuck'")
    p.add_argument("--controller", default="descent", choices=("descent", "lbbc"),
                   help="descent (default: down the field, PIBT's pushes out of the way) or "
                        "lbbc (and LBBC's wander when the team is deadlocked)")
    p.add_argument("--max-steps", type=at_least(1), default=None,
                   help="synchronous steps at most (default 8 (H + W))")
    p.add_argument("--moves", type=int, default=8, metavar="4|8",
                   help="the model: 8 (and diagonals, the default) or 4 (up, down, left, "
                        "right or wait: the MAPF benchmarks')")
    p.add_argument("--seed", type=seed, default=0, help="the priorities' tie-breaking seed (0)")
    p.add_argument("--incomplete", action="store_true",
                   help="PIBT alone: no LaCAM search where it stops short of bringing every "
                        "robot home")
    p.add_argument("--time-limit", type=real, default=None, metavar="SECONDS",
                   help="seconds LaCAM's search (and --refine) may take after PIBT alone "
                        "(default 10): then robots not home are 'timeout'")
    p.add_argument("--refine", action="store_true",
                   help="when every robot got home, spend what remains of --time-limit "
                        "lowering the sum of costs (large-neighbourhood search; never raises it)")
    p.add_argument("--out", metavar="RESULT", type=out_file(),
                   help="write the plan in the MAPF result format (LaCAM's, which its "
                        "visualizers read; lbbc check-plan checks it)")
    add_body_args(p)
    add_gif_arg(p, "the team")
    add_planner_arg(p)
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from .. import backend
    from ..agents.conflicts import check_moves
    from ..agents.team import plan_together
    from ..errors import LbbcError
    from ..progress import Progress
    from ..scene import load_scene

    check_moves(args.moves)
    given = [v for v in (args.scen, args.robots, args.robots_xy) if v is not None]
    if len(given) != 1:
        raise LbbcError("scen, --robots, --robots-xy: expected a .scen file, --robots FILE or "
                        "--robots-xy FILE, one of them")
    scene = use_planner(args, with_body(args, load_scene(args.map)))
    team = _robots(args, scene)
    _warn_shared_goal(team)
    backend.init(args.arch, args.precision)
    with Progress(f"team {scene.name}", quiet=args.quiet or args.json) as bar:
        r = plan_together(scene, [q.start for q in team], [q.goal for q in team],
                          controller=args.controller, max_steps=args.max_steps, seed=args.seed,
                          patience=args.patience, complete=not args.incomplete,
                          time_limit=args.time_limit, refine=args.refine, moves=args.moves,
                          progress=lambda step, home: bar.update(step, f"steps, {home}/{len(team)} home"))
    known = [q.optimal_length for q in team if q.optimal_length == q.optimal_length]
    bound = (sum(known) if len(known) == len(team) and args.moves == 8   # .scen: octile
             else r.lower_bound if args.moves == 4 else None)
    if args.gif is not None:
        from ..plot import save_animation

        save_animation(scene, None, [r.paths[:, i] for i in range(len(team))], args.gif,
                       frames=args.gif_frames, goals=r.goals)
    summary = r.summary() | {"map": scene.name, "lower_bound": bound,
                             "cost_ratio": r.sum_of_costs / bound if bound else None}
    status = ", ".join(f"{k} {v}" for k, v in summary["status"].items())
    rows = [{"start": list(q.start), "goal": list(q.goal), "status": r.status[k],
             "arrival": int(r.arrival[k]), "length": float(r.length[k]),
             "cost": float(r.cost[k]), "optimal": q.optimal_length} for k, q in enumerate(team)]
    c = r.conflicts
    unit = "cells (a wait 1)" if args.moves == 8 else "steps"   # 8-connected: move lengths
    text = (f"{scene.name}: {len(team)} robots, {args.controller}, {args.moves}-connected: "
            f"{'success' if r.success else 'not all home'} ({int(r.reached.sum())}/{len(team)} on "
            f"their goals: {status}), makespan {r.makespan} steps, sum of costs "
            f"{r.sum_of_costs:.1f} {unit}"
            + (f" = {r.sum_of_costs / bound:.3f} x the lower bound {bound:.1f}" if bound else
               " (no lower bound: the robots' optimal lengths are not known)" if bound is None
               else " (lower bound 0)")
            + (f" (refined from {r.refinement[0][1]:.1f} in {len(r.refinement) - 1} steps)"
               if r.refinement else "")
            + f", conflicts {r.total_conflicts} (vertex {c['vertex']}, swap {c['swap']}, cross "
            f"{c['cross']}); {r.seconds:.2f} s stepping, {r.setup_seconds:.2f} s set-up"
            + (f"\nAnimation in {args.gif}" if args.gif else ""))
    if args.out is not None:
        from ..agents.plan_file import write_plan

        write_plan(args.out, r, args.map)
        text += f"\nPlan in {args.out}"
    from ..scene.model import map_record
    from ..view import encode_steps

    emit(args, {"output": "team", "summary": summary, "robots": rows,
                "map": map_record(scene, args.map), "paths": encode_steps(r.paths)}, text)


def _warn_shared_goal(team):
    """One line on stderr where two robots share a goal (only one can stand on it)."""
    first = {}
    for k, q in enumerate(team):
        j = first.setdefault(tuple(q.goal), k)
        if j != k:
            print(f"team: robots {j} and {k} share the goal {list(q.goal)}: only one can stand "
                  "on it, so the other ends 'livelock' or 'stuck' (and LaCAM's search is off)",
                  file=sys.stderr)
            return


def _robots(args, scene):
    """The team's queries (:class:`.Scenario`, a start and a goal each): the first
    ``--agents`` of the ``.scen`` file, or every line of ``--robots`` (cells) or
    ``--robots-xy`` (metres), each start and goal free and no start twice."""
    from ..errors import LbbcError
    from ..scene import Scenario, scenarios_for

    if args.scen is None:
        source = args.robots_xy or args.robots
        cells, lines = read_cells_of(scene, source, ("start_row", "start_col", "goal_row",
                                                     "goal_col"), args.robots_xy is not None)
        seen = {}
        for line, (a, b, c, d) in zip(lines, cells.tolist()):
            check_free_line(scene, source, line, (a, b), "the start ")
            check_free_line(scene, source, line, (c, d), "the goal ")
            if (a, b) in seen:
                raise LbbcError(f"{source}: line {line}: the start {[a, b]} repeats line "
                                f"{seen[(a, b)]}'s; expected one robot a cell")
            seen[(a, b)] = line
        queries = [Scenario(0, scene.name, (int(a), int(b)), (int(c), int(d)), float("nan"))
                   for a, b, c, d in cells]
        agents = args.agents or len(queries)
    else:
        if args.agents is None:
            raise LbbcError("--agents: expected the number of robots N with a .scen file")
        queries, source, agents = scenarios_for(scene, args.scen), args.scen, args.agents
    if agents > len(queries):
        raise LbbcError(f"{source}: --agents {agents}: the file holds {len(queries)} "
                        f"robots; expected at most {len(queries)}")
    return queries[:agents]
