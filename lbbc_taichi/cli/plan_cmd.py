"""``lbbc plan SCENE``: solve (or load) the field and move the scene's robots to the goal."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_representation_arg,
                     add_scene_args, emit, load_for_solving, representation)

HELP = "plan paths from the scene's start points to its goal"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--field", help="use a field saved by 'lbbc solve --save' instead of solving")
    p.add_argument("--controller", default="lbbc", choices=("lbbc", "lbbc-paper", "descent"),
                   help="lbbc (default: down the slope first, behaviours where there is "
                        "none), lbbc-paper (the paper's arbitration) or descent")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-steps", type=int, default=None)
    add_method_arg(p)
    add_representation_arg(p)
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    from ..agents import plan
    from ..errors import LbbcError
    from ..solvers import solve

    scene = load_for_solving(args)
    if args.field:
        from ..fieldio import load_field
        from ..representation import check_representation

        u, meta = load_field(args.field, scene)
        rep = check_representation(meta.get("representation", "temperature"))
        if args.representation not in (None, rep):
            raise LbbcError(f"{args.field}: --representation: the saved field is a {rep} field; "
                            f"expected --representation {rep} or none")
    else:
        u, rep = solve(scene, args.method, representation=representation(args)).u, representation(args)
    r = plan(scene, u, controller=args.controller, seed=args.seed, max_steps=args.max_steps,
             representation=rep)
    agents = [{"start": list(map(int, s)), "status": st, "length": float(ln), "steps": int(n),
               "turns": int(t), "clearance": float(c), "path": p.tolist()}
              for s, st, ln, n, t, c, p in zip(r.starts, r.status, r.lengths, r.steps, r.turns,
                                               r.clearance, r.paths)]
    lines = [f"{scene.name}: {args.controller}, {sum(s == 'reached' for s in r.status)}/"
             f"{len(r.status)} reached in {r.seconds:.3f} s"]
    lines += [f"  start {a['start']}: {a['status']}, length {a['length']:.1f}, {a['steps']} steps, "
              f"{a['turns']} turns, clearance {a['clearance']:.1f}" for a in agents]
    emit(args, {"scene": scene.name, "controller": args.controller, "seed": args.seed,
                "agents": agents, "seconds": r.seconds}, "\n".join(lines))
