"""``lbbc check-plan MAP RESULT``: check a team plan in the MAPF result format, ours or a peer's."""

from .common import add_json_arg, emit

HELP = "check a MAPF result file (LaCAM's format) on its map and print its figures"


def add_args(p):
    p.add_argument("map", help="the map the plan is on (.map, .yaml, .png, .toml)")
    p.add_argument("result", help="the result file (lbbc team --out, or LaCAM's -o)")
    p.add_argument("--moves", type=int, default=None, metavar="4|8",
                   help="the model to check it on (default: the file's moves=, else 4)")
    add_json_arg(p)


def run(args):
    from ..agents.plan_file import check_plan
    from ..scene import load_scene

    scene = load_scene(args.map)
    got = check_plan(scene, args.result, moves=args.moves, map_file=args.map)
    text = (f"{args.result}: a valid plan of {got['agents']} robots on {scene.name} "
            f"({got['moves']}-connected): {'solved' if got['solved'] else 'not solved'}, "
            f"sum of costs {got['soc']} (lower bound {got['soc_lb']}), makespan "
            f"{got['makespan']}, 0 conflicts")
    emit(args, got | {"map": scene.name, "result": args.result}, text)
    return 0
