"""``lbbc bench``: Table I and Fig. 2 across backends, each arch in its own process."""

from pathlib import Path

from .common import add_json_arg, add_quiet_arg, at_least, emit

HELP = "benchmark the solvers: Table I and Fig. 2, per arch, size, method and omega"


def add_args(p):
    from ..backend import ARCHS
    from ..bench import DEFAULT_SCENES

    p.add_argument("--scenes", nargs="+", default=list(DEFAULT_SCENES),
                   help="scene files or names in scenes/ (default: the paper's)")
    p.add_argument("--sizes", type=at_least(8), nargs="+", default=[128, 256])
    p.add_argument("--methods", nargs="+", default=["gs", "sor", "egsor", "4egsor"])
    p.add_argument("--omega", nargs="+", default=["1.88", "auto"], dest="omegas",
                   help="fixed values and/or auto (default: 1.88 auto)")
    p.add_argument("--arch", nargs="+", default=["cpu"], choices=ARCHS, dest="archs")
    p.add_argument("--repeats", type=at_least(1), default=3, help="median of this many runs (3)")
    p.add_argument("--skip-gs-above", type=at_least(1), metavar="N",
                   help="leave out Gauss-Seidel at sizes above N (it takes long)")
    p.add_argument("--out", default="bench-results", help="folder for the results")
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from .. import bench
    from ..errors import LbbcError

    if args.repeats < 1:
        raise LbbcError(f"--repeats: expected a positive integer, got {args.repeats}")
    cases = bench.plan(args.scenes, args.sizes, args.methods, args.omegas, args.skip_gs_above)
    rows = bench.run(cases, args.archs, args.repeats, out=args.out, quiet=args.quiet or args.json)
    out = Path(args.out)
    text = bench.table1_markdown(rows) + f"\nResults in {out}/ (bench.csv, bench.json, table1.md, fig2-*.png)"
    emit(args, {"out": str(out), "rows": rows}, text)
    return 0
