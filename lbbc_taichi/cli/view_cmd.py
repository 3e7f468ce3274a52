"""``lbbc view INPUT --out view.html``: one self-contained interactive page (no server, no
network) for a saved field, a plan, a team, a lifelong run or a MAPF result file."""

from .common import add_json_arg, emit, out_file

HELP = ("write one offline HTML page to explore a field, a plan, a team or a lifelong run: "
        "zoom, pan, hover, a time slider, robots in a table")


def add_args(p):
    p.add_argument("input", help="a field (lbbc solve --save), a 'plan', 'team' or 'lifelong' "
                                 "--json output, an 'lbbc run' folder, or a MAPF result file")
    p.add_argument("--out", type=out_file(".html"), default="view.html",
                   help="the page to write (view.html)")
    p.add_argument("--map", default=None, metavar="MAP",
                   help="the map the input is of (default: the one it names; a result file's "
                        "map_file= beside it)")
    add_json_arg(p)


def run(args):
    import os

    from ..view import write_view

    data = write_view(args.input, args.out, args.map)
    size = os.path.getsize(args.out)
    robots = data["fleet"]["n"] if data["fleet"] else 0
    steps = data["fleet"]["steps"] if data["fleet"] else 0
    emit(args, {"out": args.out, "kind": data["kind"], "shape": data["shape"], "robots": robots,
                "steps": steps, "bytes": size},
         f"{data['title']}: a {data['kind']} page"
         + (f" of {robots} robots over {steps} steps" if robots else "")
         + f", {size / 1e6:.2f} MB, in {args.out}")
