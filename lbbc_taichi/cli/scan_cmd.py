"""``lbbc scan SCENE --method M --omegas START:STOP:STEP``: the paper's trials of omega."""

from .common import (add_backend_args, add_json_arg, add_quiet_arg, add_scene_args, at_least,
                     emit, load_for_solving, real)

HELP = "iterations against omega (the paper's procedure, on its temperature field), with a plot"


def parse_range(text):
    """``START:STOP:STEP`` (STOP included when the steps land on it) as a list of floats."""
    import numpy as np

    from ..errors import LbbcError

    try:
        start, stop, step = (float(x) for x in text.split(":"))
    except ValueError:
        raise LbbcError(f"--omegas: expected START:STOP:STEP, got {text!r}") from None
    if not (step > 0 and stop >= start):
        raise LbbcError(f"--omegas: expected STOP >= START and STEP > 0, got {text!r}")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    if n > 2000:
        raise LbbcError(f"--omegas: {n} values; expected at most 2000")
    return [round(start + k * step, 10) for k in range(n)]


def add_args(p):
    add_scene_args(p)
    p.add_argument("--method", default="4egsor")
    p.add_argument("--omegas", required=True, help="START:STOP:STEP, e.g. 1.80:1.98:0.01")
    p.add_argument("--tol", type=real, default=1e-10)
    p.add_argument("--max-iter", type=at_least(1), default=None)
    p.add_argument("--plot", help="write the plot here (.png or .svg)")
    add_backend_args(p)
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from ..progress import Progress
    from ..solvers import check_omega, get_method, omega_scan, solve

    omegas = [check_omega(w) for w in parse_range(args.omegas)]
    get_method(args.method)
    scene = load_for_solving(args)
    auto = solve(scene, args.method, tol=args.tol, max_iter=args.max_iter,
                 representation="temperature")
    with Progress(f"scan {scene.name} {args.method}", total=len(omegas),
                  quiet=args.quiet or args.json) as bar:
        scan = omega_scan(scene, args.method, omegas, tol=args.tol, max_iter=args.max_iter,
                          representation="temperature",
                          progress=lambda k, w, n: bar.update(k, f"omega {w}: {n}"))
    ok = {w: n for w, n in scan.items() if n is not None}
    best = min(ok, key=ok.get) if ok else None
    if args.plot:
        from ..plot import save_scan

        save_scan(scan, args.plot, title=f"{scene.name}, {args.method}: iterations against omega "
                                         f"(auto {auto.omega:.4f}: {auto.iterations})")
    lines = [f"{'omega':>8} iterations"] + [f"{w:8.4f} {n if n is not None else 'not converged'}"
                                           for w, n in scan.items()]
    if best is not None:
        lines.append(f"best: omega {best} with {ok[best]} iterations")
    lines.append(f"auto: omega {auto.omega:.4f} with {auto.iterations} iterations")
    emit(args, {"scene": scene.name, "method": args.method,
                "scan": [{"omega": w, "iterations": n} for w, n in scan.items()],
                "best": None if best is None else {"omega": best, "iterations": ok[best]},
                "auto": {"omega": auto.omega, "iterations": auto.iterations},
                "plot": args.plot}, "\n".join(lines))
