"""``lbbc demo``: the paper's story -- Table I, Fig. 2, Fig. 3(a)-(d) -- with a report."""

from .common import add_json_arg, add_quiet_arg, emit, out_folder

HELP = "the paper's story on fig3a/fig3b: solver table, Fig. 2, Fig. 3, report.md"


def add_args(p):
    p.add_argument("--out", type=out_folder, default="lbbc-demo", help="folder for the report (lbbc-demo)")
    p.add_argument("--quick", action="store_true", help="smaller sizes: under 30 s")
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from ..demo import demo

    report = demo(args.out, quick=args.quick, quiet=args.quiet or args.json)
    emit(args, {"report": str(report)}, f"Report: {report}")
