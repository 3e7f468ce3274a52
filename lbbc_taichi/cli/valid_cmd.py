"""``lbbc valid SCENE``: the share of cells from which plain descent reaches the goal."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_quiet_arg,
                     add_representation_arg, add_scene_args, at_least, emit, load, representation)

HELP = "percent of goal-connected free cells whose steepest descent reaches the goal"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--scen", help="a Moving AI .scen file: use the goals of its queries")
    p.add_argument("--limit", type=at_least(1), default=None, help="with --scen: the first K goals")
    p.add_argument("--smooth", action="store_true",
                   help="also the percent whose continuous curve (plan --smooth) reaches it: "
                        "one curve from every such cell")
    add_method_arg(p)
    add_representation_arg(p)
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    import numpy as np

    from .. import backend
    from ..agents import label_regions, mean_valid, percent_valid
    from ..errors import LbbcError
    from ..progress import Progress
    from ..scene import GOAL, scenarios_for
    from ..solvers import solve, solve_many

    scene = load(args)
    if args.scen:
        goals = list(dict.fromkeys(q.goal for q in scenarios_for(scene, args.scen)))
        goals = goals[:args.limit]
        if not goals:
            raise LbbcError(f"{args.scen}: the file holds no queries; expected at least one")
    else:
        scene.require_goal()
    backend.init(args.arch, args.precision)
    labels = label_regions(scene)
    rep = representation(args)
    with Progress(f"valid {scene.name}", total=len(goals) if args.scen else 1,
                  quiet=args.quiet or args.json) as bar:
        if args.scen:
            scenes = [scene.with_goal(g) for g in goals]
            fields = solve_many(scene, goals, args.method, representation=rep)
        else:
            scenes, fields = [scene], [solve(scene, args.method, representation=rep)]
        rows = []
        for k, (g, r) in enumerate(zip(scenes, fields)):
            extra = ({"smooth_percent_valid": percent_valid(g, r, regions=labels, smooth=True)}
                     if args.smooth else {})
            rows.append({"goal": [int(v) for v in np.argwhere(g.kind == GOAL)[0]],
                         "percent_valid": percent_valid(g, r, regions=labels), **extra,
                         "iterations": r.iterations, "converged": r.converged,
                         "seconds": r.seconds})
            bar.update(k + 1)
    mean = mean_valid([r["percent_valid"] for r in rows])
    smooth = mean_valid([r["smooth_percent_valid"] for r in rows]) if args.smooth else None
    kept = sum(r["percent_valid"] == r["percent_valid"] for r in rows)

    def pct(v):
        return f"{v:.1f} % valid" if v == v else "no free cell joins it (not counted)"

    def curves(v):
        return f"; curves {pct(v)}" if args.smooth else ""

    lines = [f"goal {tuple(r['goal'])}: {pct(r['percent_valid'])}"
             f"{curves(r.get('smooth_percent_valid'))} ({r['iterations']} iterations, "
             f"{r['seconds']:.2f} s)" for r in rows]
    lines.append(f"{scene.name}, {rep}: {pct(mean)}{curves(smooth)} on average over the {kept} "
                 f"of {len(rows)} goal(s) that free cells join")
    emit(args, {"scene": scene.name, "representation": rep, "goals": rows,
                "mean_percent_valid": mean}
         | ({"mean_smooth_percent_valid": smooth} if args.smooth else {}), "\n".join(lines))
    return 0
