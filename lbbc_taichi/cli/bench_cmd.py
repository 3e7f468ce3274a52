"""``lbbc bench``: Table I and Fig. 2 across backends, each arch in its own process."""

from pathlib import Path

from .common import add_json_arg, add_quiet_arg, at_least, emit, out_folder, real

HELP = ("benchmark the solvers on scenes and real maps, every row checked against a reference "
        "before it is timed: per arch, input, representation, method and omega")


def add_args(p):
    from ..backend import ARCHS
    from ..bench import DEFAULT_SCENES

    p.add_argument("inputs", nargs="*", metavar="MAP_OR_SCENE", default=list(DEFAULT_SCENES),
                   help="scene files or names in scenes/ (drawn at --sizes), or maps (.map, "
                        ".yaml, .png, .pgm: their own cells, with --goal, --goal-xy, --goals or "
                        "--random-goals); default: the paper's scenes")
    p.add_argument("--sizes", type=at_least(8), nargs="+", default=None,
                   help="scene files only: draw each at these sizes (default 128 256)")
    goal = p.add_mutually_exclusive_group()
    goal.add_argument("--goal", type=at_least(0), nargs=2, metavar=("ROW", "COL"))
    goal.add_argument("--goal-xy", type=real, nargs=2, metavar=("X", "Y"),
                      help="a ROS map's goal in metres")
    goal.add_argument("--goals", metavar="FILE.scen", help="the distinct goals of a .scen")
    goal.add_argument("--random-goals", type=at_least(1), metavar="K",
                      help="K random connected free cells (with --seed)")
    p.add_argument("--limit", type=at_least(1), metavar="K", help="with --goals: the first K")
    p.add_argument("--seed", type=at_least(0), default=0, help="--random-goals' seed (0)")
    p.add_argument("--representation", nargs="+", default=None, dest="representations",
                   choices=("temperature", "complement", "log", "all"),
                   help="fields to solve (default: temperature for scene files, log for maps)")
    p.add_argument("--methods", nargs="+", default=None,
                   help="any registered methods (default: gs sor egsor 4egsor for the "
                        "temperature; with other fields every method that solves them)")
    p.add_argument("--omega", nargs="+", default=["1.88", "auto"], dest="omegas",
                   help="for the methods that relax (sor, egsor, 4egsor and their half-sweep "
                        "and nine-point kin): fixed values and/or "
                        "auto (default: 1.88 auto); the others run once")
    p.add_argument("--arch", nargs="+", default=["cpu"], choices=ARCHS, dest="archs")
    p.add_argument("--repeats", type=at_least(1), default=3, help="median of this many runs (3)")
    p.add_argument("--skip-gs-above", type=at_least(1), metavar="N",
                   help="leave out Gauss-Seidel at sizes above N (it takes long)")
    p.add_argument("--budget", type=real, metavar="SECONDS",
                   help="per arch: skip a case whose estimate (from its method's last row, "
                        "scaled as cells^1.5) would not fit in what is left")
    p.add_argument("--out", type=out_folder, default="bench-results", help="folder for the results")
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from .. import bench
    from ..errors import LbbcError
    from ..solvers import METHODS

    if args.limit is not None and args.goals is None:
        raise LbbcError("--limit: the first K goals of --goals FILE.scen; expected --goals with it")
    if args.budget is not None and not args.budget > 0:
        raise LbbcError(f"--budget: expected seconds > 0, got {args.budget:g}")
    maps = [i for i in args.inputs if Path(i).suffix.lower() in (".map", ".yaml", ".yml",
                                                                    ".png", ".pgm")]
    reps = args.representations or (["log"] if maps and len(maps) == len(args.inputs)
                                    else ["temperature"])
    methods = args.methods
    if methods is None:
        methods = (["gs", "sor", "egsor", "4egsor"] if reps == ["temperature"] else
                   [m for m in METHODS if m not in ("jacobi", "gs")])
    sizes = args.sizes if args.sizes is not None else (None if maps else [128, 256])
    goals = {"goal": args.goal, "goal_xy": args.goal_xy, "goals": args.goals,
             "limit": args.limit, "random_goals": args.random_goals, "seed": args.seed} \
        if maps else {}
    cases = bench.plan(args.inputs, sizes, methods, args.omegas, args.skip_gs_above,
                       reps, **goals)
    from ..backend import probe

    for arch in args.archs:                       # before any work: every arch must probe
        info = probe(arch)
        if not info["available"]:
            raise LbbcError(f"--arch {arch}: the backend does not start here "
                            f"({info['reason']}); expected one that `lbbc backends` lists")
    import time

    started = time.time()
    rows = bench.run(cases, args.archs, args.repeats, out=args.out, quiet=args.quiet or args.json,
                     budget=args.budget)
    out = Path(args.out)
    written = sorted(p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")
                     and p.stat().st_mtime >= started - 1.0)
    text = bench.rows_markdown(rows) + f"\nResults in {out}/ ({', '.join(written)})"
    emit(args, {"out": str(out), "rows": rows}, text)
    return 0
