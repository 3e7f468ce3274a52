"""``lbbc solve SCENE``: compute the harmonic field and report the solve."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_omega_tol_args,
                     add_quiet_arg, add_representation_arg, add_scene_args, at_least, emit,
                     load_for_solving, out_file, representation, solve_progress)

HELP = "solve Laplace's equation on a scene"


def add_args(p):
    add_scene_args(p)
    add_method_arg(p)
    add_omega_tol_args(p)
    p.add_argument("--max-iter", type=at_least(1), default=None)
    add_representation_arg(p)
    add_backend_args(p)
    p.add_argument("--save", type=out_file(".npz"), help="write the field to this .npz")
    add_quiet_arg(p)
    add_json_arg(p)


def result_dict(r):
    return {"method": r.method, "iterations": r.iterations, "converged": r.converged,
            "max_change": r.max_change, "omega": r.omega, "tol": r.tol, "arch": r.arch,
            "precision": r.precision, "seconds": r.seconds, "compile_seconds": r.compile_seconds,
            "cell_updates_per_second": r.cell_updates_per_second, "radius": r.radius,
            "omega_seconds": r.omega_seconds, "representation": r.representation,
            "criterion": r.criterion, "residual": r.residual, "note": r.note}


def run(args):
    from ..progress import Progress
    from ..solvers import solve

    scene = load_for_solving(args)
    rep = representation(args)
    with Progress(f"{args.method} on {scene.name}", quiet=args.quiet or args.json) as bar:
        r = solve(scene, args.method, omega=args.omega, tol=args.tol, max_iter=args.max_iter,
                  progress=solve_progress(args, scene, bar, rep), representation=rep)
    if args.save:
        from ..fieldio import save_field

        save_field(args.save, scene, r)
    data = result_dict(r) | {"scene": scene.name, "saved": args.save}
    emit(args, data, r.summary() + (f"\nSaved: {args.save}" if args.save else ""))
    return 0
