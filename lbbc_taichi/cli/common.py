"""Options and output shared by the subcommands."""

import json
import math
import sys

from ..backend import ARCHS


def add_scene_args(p):
    p.add_argument("scene", help="scene file (.toml) or map (.map, .yaml, .png, .pgm)")
    p.add_argument("--size", type=int, help="draw a scene file at this many cells per side")
    p.add_argument("--goal", type=int, nargs=2, metavar=("ROW", "COL"), help="set the goal cell")


def add_backend_args(p):
    p.add_argument("--arch", default="cpu", choices=ARCHS, help="Taichi backend (default cpu)")
    p.add_argument("--precision", default="f64", choices=("f64", "f32"))


def add_representation_arg(p):
    from ..representation import DEFAULT, REPRESENTATIONS

    p.add_argument("--representation", default=None, choices=REPRESENTATIONS,
                   help=f"the field as log(1 - u) ({DEFAULT}, the default: guides from every "
                        "connected cell), the paper's temperature u, or its complement 1 - u")


def representation(args):
    """The representation asked for, or the default."""
    from ..representation import DEFAULT

    return args.representation or DEFAULT


def add_method_arg(p):
    p.add_argument("--method", default=None,
                   help="direct, jacobi, gs, sor, egsor or 4egsor (default: direct for the log "
                        "field, 4egsor for the temperature and the complement)")


def add_quiet_arg(p):
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def add_json_arg(p):
    p.add_argument("--json", action="store_true", help="print only JSON on stdout")


def load(args):
    from ..scene import load_scene

    scene = load_scene(args.scene, size=args.size)
    if getattr(args, "goal", None):
        scene = scene.with_goal(tuple(args.goal))
    return scene


def load_for_solving(args):
    """The scene of ``args``, which must have a goal, with Taichi started on ``args``' backend."""
    from .. import backend

    scene = load(args)
    scene.require_goal()
    backend.init(args.arch, args.precision)
    return scene


def plain(data):
    """``data`` with NaN and infinities as ``None``, so that it is strict JSON."""
    if isinstance(data, dict):
        return {k: plain(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [plain(v) for v in data]
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def emit(args, data, text):
    """Print ``data`` as JSON with ``--json``, else ``text``."""
    if getattr(args, "json", False):
        json.dump(plain(data), sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        print(text)
