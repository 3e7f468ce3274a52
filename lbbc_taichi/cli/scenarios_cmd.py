"""``lbbc scenarios MAP SCEN``: plan a Moving AI scenario file, one field per goal."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_planner_arg,
                     add_query_args, add_quiet_arg, add_representation_arg, check_shorten, emit,
                     representation, seed, use_planner)

HELP = "plan every query of a Moving AI .scen file"


def add_args(p):
    p.add_argument("map", help="the .map file")
    p.add_argument("scen", help="the .scen file")
    add_query_args(p)
    p.add_argument("--controller", default="lbbc", choices=("lbbc", "lbbc-paper", "descent"),
                   help="lbbc (default: down the slope first, behaviours where there is "
                        "none), lbbc-paper (the paper's arbitration) or descent")
    add_method_arg(p)
    p.add_argument("--smooth", action="store_true",
                   help="also each query's continuous curve: smooth_length, smooth_ratio, ...")
    p.add_argument("--shorten", action="store_true", help="with --smooth: curves pulled taut")
    p.add_argument("--seed", type=seed, default=0, help="the agents' and --sample's seed (0)")
    add_planner_arg(p)
    add_quiet_arg(p)
    add_representation_arg(p)
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    from .. import backend
    from ..progress import Progress
    from ..scenarios import run_scenarios
    from ..scene import load_scene

    check_shorten(args)
    scene = use_planner(args, load_scene(args.map))
    backend.init(args.arch, args.precision)
    with Progress(f"{scene.name} goals", quiet=args.quiet or args.json) as bar:
        queries, s = run_scenarios(scene, args.scen, limit=args.limit, sample=args.sample,
                                   buckets=args.buckets, index=args.queries,
                                   controller=args.controller, method=args.method, seed=args.seed,
                                   representation=representation(args),
                                   smooth=args.smooth, shorten=args.shorten,
                                   progress=lambda done, total: bar.update(done, f"of {total}"))
    text = [f"{o['start']} -> {o['goal']}: {o['status']}, length {o['length']:.2f} cells, "
            f"optimal {o['optimal']:.2f} cells" + (f", ratio {o['ratio']:.3f}" if o["ratio"] else "")
            + f", {o['turns']} turns, clearance {o['clearance']:.1f} cells" for o in queries]
    fmt = (lambda v: f"{v:.3f}" if v is not None else "n/a")
    text.append(f"{s['queries']} queries, {s['goals']} goals, {args.controller}: reached "
                f"{s['reached_percent']:.1f} % of solvable; unreachable reported "
                f"{s['unreachable_reported']}/{s['unreachable_queries']}; length ratio median "
                f"{fmt(s['median_ratio'])}, p90 {fmt(s['p90_ratio'])}; {s['seconds']:.1f} s"
                + (f"; curves: {s['smooth_reached']} reached, length ratio median "
                   f"{fmt(s['smooth_median_ratio'])}, p90 {fmt(s['smooth_p90_ratio'])}"
                   if args.smooth else ""))
    emit(args, {"summary": s, "queries": queries}, "\n".join(text))
