"""``lbbc suite SUITE.toml``: a benchmark suite on a Dask cluster, resumable."""

from .common import add_json_arg, add_quiet_arg, at_least, emit, out_folder

HELP = "run a suite of Moving AI scenarios (maps, cases) on a Dask cluster; rerun to resume"


def add_args(p):
    p.add_argument("suite", help="the suite file (TOML): [[maps]] map, scen, limit; [cases]")
    p.add_argument("--scheduler", default="local",
                   help="'local' (default: a LocalCluster of --workers processes) or "
                        "tcp://HOST:PORT of a running 'dask scheduler'")
    p.add_argument("--workers", type=at_least(1), default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--moves", type=int, default=None, metavar="4|8",
                   help="every case's model, in place of the file's cases.moves: 8 (and "
                        "diagonals) or 4 (up, down, left, right; measured against 4-connected "
                        "shortest paths)")
    p.add_argument("--out", type=out_folder, default="lbbc-suite", help="folder for rows/, summary.md, .json")
    add_quiet_arg(p)
    add_json_arg(p)


def run(args):
    from pathlib import Path

    from ..agents.conflicts import check_moves
    from ..progress import Progress
    from ..suite import run_suite

    if args.moves is not None:
        check_moves(args.moves)

    with Progress("suite", quiet=args.quiet or args.json, delay=0.0) as bar:
        def progress(event, info):
            if event == "plan":
                bar.total = info["to_run"] or None
                bar.stream.write(f"suite: {info['maps']} maps, {info['cases']} cases, "
                                 f"{info['queries']} queries in {info['tasks']} tasks "
                                 f"({info['to_run']} to run); up to "
                                 f"{info['memory_per_task_mib']} MiB per task\n")
            elif event == "cluster":
                bar.stream.write(f"suite: {info['workers']} workers; dashboard "
                                 f"{info['dashboard']}\n")
            else:
                bar.update(info["done"], f"tasks, {info['queries_per_second']:.1f} queries/s")

        s = run_suite(args.suite, scheduler=args.scheduler, workers=args.workers,
                      out=args.out, progress=None if args.quiet or args.json else progress,
                      moves=args.moves)
    out = Path(args.out)
    def fmt(v):
        return "-" if v is None else f"{v:.4f}"

    lines = [f"{e['map']} {e['controller']} {e['representation']} {e['method']} {e['paths']} "
             f"{e['moves']}-connected: "
             f"{e['queries']} queries, reached {e['reached_percent']:.1f} %, median ratio "
             f"{fmt(e['median_ratio'])}"
             + (f"; curves median ratio {fmt(e['smooth_median_ratio'])}"
                if "smooth_median_ratio" in e else "")
             for e in s["cases"]]
    lines.append(f"{s['rows']} rows in {out}/rows; summary in {out}/summary.md "
                 f"({s['wall_seconds']:.1f} s)")
    emit(args, s | {"out": str(out)}, "\n".join(lines))
