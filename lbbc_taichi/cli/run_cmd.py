"""``lbbc run SCENE``: solve, plan with descent and LBBC, draw the figures, write a summary."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_quiet_arg,
                     add_representation_arg, add_scene_args, emit, load_for_solving, representation)

HELP = "one scene end to end: field, descent and LBBC paths, figures, summary.json/.md"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--out", default="lbbc-run", help="folder for the results (lbbc-run)")
    add_method_arg(p)
    p.add_argument("--omega", default="auto")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--swarm", type=int, default=300, help="agents in the swarm GIF (0: none)")
    add_representation_arg(p)
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from ..pipeline import run_scene

    scene = load_for_solving(args)
    s = run_scene(scene, args.out, method=args.method, omega=args.omega, seed=args.seed,
                  swarm=args.swarm, quiet=args.quiet or args.json,
                  representation=representation(args))
    reached = ", ".join(f"{c} {v['reached']}/{len(v['agents'])}" for c, v in s["controllers"].items())
    emit(args, s | {"out": args.out},
         f"{scene.name}: {s['solve']['iterations']} iterations; reached: {reached}\n"
         f"Results in {args.out}/ (summary.md, summary.json, figures)")
