"""``lbbc scene show FILE``: a summary of a scene or map and a picture of it."""

from .common import add_json_arg, add_scene_args, emit, load, out_file

HELP = "inspect scenes and maps"


def add_args(p):
    sub = p.add_subparsers(dest="action", required=True)
    show = sub.add_parser("show", help="summarise a scene and draw it")
    add_scene_args(show)
    show.add_argument("--out", type=out_file(".png", ".svg"),
                      help="write a picture of the grid (PNG or SVG)")
    add_json_arg(show)


def run(args):
    scene = load(args)
    if args.out:
        from ..plot import save_scene_picture

        save_scene_picture(scene, args.out)
    h, w = scene.shape
    data = {"name": scene.name, "rows": h, "cols": w,
            "free": int((scene.kind == 0).sum()), "wall": int((scene.kind == 1).sum()),
            "goal_cells": int((scene.kind == 2).sum()),
            "goal": list(scene.goal) if scene.goal else None,
            "starts": [list(s) for s in scene.starts], "picture": args.out}
    emit(args, data, scene.summary() + (f"\nPicture: {args.out}" if args.out else ""))
