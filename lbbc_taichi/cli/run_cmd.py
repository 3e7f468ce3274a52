"""``lbbc run SCENE``: solve, plan with descent and LBBC, draw the figures, write a summary."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_quiet_arg,
                     add_representation_arg, add_scene_args, add_starts_args, at_least,
                     check_shorten, emit,
                     load_for_solving, out_folder, representation, starts_of)

HELP = "one scene end to end: field, descent and LBBC paths, figures, summary.json/.md"


def add_args(p):
    add_scene_args(p)
    p.add_argument("--out", type=out_folder, default="lbbc-run", help="folder for the results (lbbc-run)")
    add_method_arg(p)
    p.add_argument("--omega", default=None, help="sor, egsor, 4egsor only: 'auto' or a number "
                   "in (0, 2)")
    add_starts_args(p)
    p.add_argument("--smooth", action="store_true",
                   help="also each start's continuous curve: the curves figure and table")
    p.add_argument("--shorten", action="store_true", help="with --smooth: curves pulled taut")
    p.add_argument("--swarm", type=at_least(0), default=300, help="agents in the swarm GIF (0: none)")
    add_representation_arg(p)
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from ..pipeline import run_scene

    from pathlib import Path

    from ..scene.model import check_agents_fit
    from ..solvers import check_omega

    check_shorten(args)
    scene = load_for_solving(args)
    scene = scene.with_starts(starts_of(args, scene))     # every argument checked before
    check_agents_fit(args.swarm, scene.name, "--swarm")
    if args.omega is not None:                             # the first file is written
        check_omega(args.omega)
    s = run_scene(scene, args.out, method=args.method, omega=args.omega, seed=args.seed,
                  swarm=args.swarm, quiet=args.quiet or args.json,
                  representation=representation(args), smooth=args.smooth,
                  shorten=args.shorten)
    reached = ", ".join(f"{c} {v['reached']}/{len(v['agents'])}" for c, v in s["controllers"].items())
    emit(args, s | {"out": str(Path(args.out))},
         f"{scene.name}: {s['solve']['method']} ({s['solve']['representation']}); reached: "
         f"{reached}\nResults in {Path(args.out)}/ (summary.md, summary.json, figures)")
