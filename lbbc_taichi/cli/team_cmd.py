"""``lbbc team MAP SCEN --agents N``: the first N queries of a MAPF scenario as one team."""

from pathlib import Path

from .common import add_backend_args, add_json_arg, at_least, emit, seed

HELP = "plan the first N queries of a .scen file as one team that never collides"


def add_args(p):
    p.add_argument("map", help="the .map file")
    p.add_argument("scen", help="the .scen file (a MAPF instance: the first N lines are N robots)")
    p.add_argument("--agents", type=at_least(1), required=True, metavar="N",
                   help="robots: the first N queries")
    p.add_argument("--controller", default="descent", choices=("descent", "lbbc"),
                   help="descent (default: down the field, PIBT's pushes out of the way) or "
                        "lbbc (and LBBC's wander when the team is deadlocked)")
    p.add_argument("--max-steps", type=at_least(1), default=None,
                   help="synchronous steps at most (default 8 (H + W))")
    p.add_argument("--seed", type=seed, default=0, help="the priorities' tie-breaking seed (0)")
    p.add_argument("--gif", metavar="OUT", help="write an animation of the team to OUT (.gif)")
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    from .. import backend
    from ..agents.team import plan_together
    from ..errors import LbbcError
    from ..scene import load_scene, scenarios_for

    if args.gif is not None and (Path(args.gif).suffix.lower() != ".gif" or Path(args.gif).is_dir()):
        raise LbbcError(f"--gif: expected a file name ending in .gif, got {args.gif!r}")
    scene = load_scene(args.map)
    queries = scenarios_for(scene, args.scen)
    if args.agents > len(queries):
        raise LbbcError(f"{args.scen}: --agents {args.agents}: the file holds {len(queries)} "
                        f"queries; expected at most {len(queries)}")
    team = queries[:args.agents]
    backend.init(args.arch, args.precision)
    r = plan_together(scene, [q.start for q in team], [q.goal for q in team],
                      controller=args.controller, max_steps=args.max_steps, seed=args.seed)
    bound = sum(q.optimal_length for q in team)
    if args.gif is not None:
        from ..plot import save_animation

        save_animation(scene, None, [r.paths[:, i] for i in range(len(team))], args.gif,
                       frames=200, goals=r.goals)
    summary = r.summary() | {"map": scene.name, "lower_bound": bound,
                             "cost_ratio": r.sum_of_costs / bound if bound else None}
    rows = [{"start": list(q.start), "goal": list(q.goal), "status": r.status[k],
             "arrival": int(r.arrival[k]), "length": float(r.length[k]),
             "cost": float(r.cost[k]), "optimal": q.optimal_length} for k, q in enumerate(team)]
    c = r.conflicts
    text = (f"{scene.name}: {len(team)} robots, {args.controller}: "
            f"{'success' if r.success else 'not all home'} ({int(r.reached.sum())}/{len(team)} on "
            f"their goals), makespan {r.makespan}, sum of costs {r.sum_of_costs:.1f} = "
            + (f"{r.sum_of_costs / bound:.3f} x the lower bound {bound:.1f}" if bound else
               "n/a x the lower bound 0")
            + f", conflicts {r.total_conflicts} (vertex {c['vertex']}, swap {c['swap']}, cross "
            f"{c['cross']}); {r.seconds:.2f} s stepping, {r.setup_seconds:.2f} s set-up"
            + (f"\nAnimation in {args.gif}" if args.gif else ""))
    emit(args, {"summary": summary, "robots": rows}, text)
