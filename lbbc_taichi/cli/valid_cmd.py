"""``lbbc valid SCENE``: the share of cells from which plain descent reaches the goal."""

from .common import (add_backend_args, add_json_arg, add_quiet_arg, add_representation_arg,
                     add_scene_args, emit, load)

HELP = "percent of goal-connected free cells whose steepest descent reaches the goal"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--scen", help="a Moving AI .scen file: use the goals of its queries")
    p.add_argument("--limit", type=int, default=None, help="with --scen: the first K goals")
    p.add_argument("--method", default="4egsor")
    add_representation_arg(p)
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from .. import backend
    from ..agents import label_regions, percent_valid
    from ..errors import LbbcError
    from ..progress import Progress
    from ..scene import load_scenarios
    from ..solvers import solve

    if args.limit is not None and args.limit < 1:
        raise LbbcError(f"--limit: expected a positive integer, got {args.limit}")
    scene = load(args)
    if args.scen:
        goals = list(dict.fromkeys(q.goal for q in load_scenarios(args.scen, shape=scene.shape)))
        goals = goals[:args.limit]
    else:
        scene.require_goal()
        goals = [scene.goal]
    backend.init(args.arch, args.precision)
    labels = label_regions(scene)
    rows = []
    with Progress(f"valid {scene.name}", total=len(goals), quiet=args.quiet or args.json) as bar:
        for k, goal in enumerate(goals):
            g = scene.with_goal(goal, size=scene.goal_size) if args.scen else scene
            r = solve(g, args.method, representation=args.representation)
            rows.append({"goal": list(map(int, goal)), "percent_valid": percent_valid(g, r, regions=labels),
                         "iterations": r.iterations, "converged": r.converged,
                         "seconds": r.seconds})
            bar.update(k + 1)
    mean = sum(r["percent_valid"] for r in rows) / len(rows)
    lines = [f"goal {tuple(r['goal'])}: {r['percent_valid']:.1f} % valid ({r['iterations']} iterations, "
             f"{r['seconds']:.2f} s)" for r in rows]
    lines.append(f"{scene.name}, {args.representation}: {mean:.1f} % valid on average over "
                 f"{len(rows)} goal(s)")
    emit(args, {"scene": scene.name, "representation": args.representation, "goals": rows,
                "mean_percent_valid": mean}, "\n".join(lines))
    return 0 if all(r["converged"] for r in rows) else 1
