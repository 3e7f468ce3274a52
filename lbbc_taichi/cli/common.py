"""Options and output shared by the subcommands."""

import argparse
import math
import sys

from ..backend import ARCHS

#: Seeds are integers in [0, 2^63).
SEED_LIMIT = 1 << 63


def at_least(minimum):
    """An argparse type: an integer ``>= minimum``."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


def out_file(*suffixes):
    """An argparse type: a file to write, refused before any work unless it names a file
    (not a folder) ending in one of ``suffixes`` (any, when none) in a folder that exists."""
    from pathlib import Path

    want = " or ".join(suffixes)

    def parse(text):
        path = Path(text)
        if not path.name or path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder; expected a file name"
                                             + (f" ending in {want}" if suffixes else ""))
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"expected a file name ending in {want}, got {text!r}")
        if not path.parent.is_dir():
            what = "is a file" if path.parent.exists() else "no such folder"
            raise argparse.ArgumentTypeError(f"{str(path.parent)!r}: {what}; expected an "
                                             f"existing folder to write {path.name} in")
        return text
    parse.__name__ = f"file name ({want})" if suffixes else "file name"
    return parse


def out_folder(text):
    """An argparse type: a folder to write into (made when missing), refused before any work
    when it, or the nearest of its parents that exists, is a file."""
    from pathlib import Path

    path = Path(text)
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise argparse.ArgumentTypeError(
                    f"{str(p)!r} is a file; expected a folder to write into (made when missing)")
            break
    return text


def seed(text):
    """An argparse type: a seed, an integer in [0, 2^63)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, 2^63), got {text!r}") from None
    if not 0 <= value < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, 2^63), got {value}")
    return value


def span(text):
    """An argparse type: ``A:B``, two integers >= 0 with A <= B."""
    try:
        a, b = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected A:B, two integers, got {text!r}") from None
    if not 0 <= a <= b:
        raise argparse.ArgumentTypeError(f"expected 0 <= A <= B, got {text!r}")
    return a, b


def add_query_args(p):
    """Which queries of a .scen: a slice, buckets, then the first K or a random sample."""
    p.add_argument("--queries", type=span, metavar="I:J",
                   help="the queries with 0-based index I <= i < J")
    p.add_argument("--buckets", type=span, metavar="A:B", help="the queries of buckets A to B")
    pick = p.add_mutually_exclusive_group()
    pick.add_argument("--limit", type=at_least(1), metavar="K",
                      help="the first K (a .scen lists its shortest first)")
    pick.add_argument("--sample", type=at_least(1), metavar="K",
                      help="K queries drawn at random with --seed")


def real(text):
    """An argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def add_scene_args(p):
    p.add_argument("scene", help="scene file (.toml) or map (.map, .yaml, .png, .pgm)")
    p.add_argument("--size", type=at_least(1), help="draw a scene file at this many cells per side")
    goal = p.add_mutually_exclusive_group()
    goal.add_argument("--goal", type=at_least(0), nargs=2, metavar=("ROW", "COL"),
                      help="set the goal cell")
    goal.add_argument("--goal-xy", type=real, nargs=2, metavar=("X", "Y"),
                      help="set the goal by its map coordinates in metres (ROS maps)")
    add_body_args(p)
    add_planner_arg(p)


def add_body_args(p):
    body = p.add_mutually_exclusive_group()
    body.add_argument("--radius", type=real, metavar="M",
                      help="a round robot of this radius in metres (ROS maps): fields, walks "
                           "and curves keep its centre that far from every wall")
    body.add_argument("--radius-cells", type=real, metavar="R",
                      help="the same in cells, on any map")


def with_body(args, scene):
    """``scene`` as the configuration space of the body ``--radius`` (metres) or
    ``--radius-cells`` give (:meth:`.Scene.with_radius`), errors in the unit given."""
    from ..errors import LbbcError

    if getattr(args, "radius", None) is not None:
        res = scene.meta.get("resolution")
        if not res:
            raise LbbcError(f"{scene.name}: --radius: metres need a ROS map (its YAML's "
                            "resolution); expected --radius-cells R on this map")
        if not args.radius >= 0:
            raise LbbcError(f"--radius: expected metres >= 0, got {args.radius:g}")
        h, w = scene.shape
        room = max(h, w) / 2 * float(res)
        if args.radius >= room:
            raise LbbcError(f"{scene.name}: --radius: {args.radius:g} m leaves no room on the "
                            f"{w * float(res):g} x {h * float(res):g} m map; expected less "
                            f"than {room:g} m")
        return scene.with_radius(args.radius / float(res))
    if getattr(args, "radius_cells", None) is not None:
        return scene.with_radius(args.radius_cells)
    return scene


#: Frames of a team's or lifelong run's GIF at most, unless ``--gif-frames`` says.
GIF_FRAMES = 300


def add_gif_arg(p, what):
    p.add_argument("--gif", metavar="OUT", type=out_file(".gif"),
                   help=f"write an animation of {what} to OUT (.gif)")
    p.add_argument("--gif-frames", type=at_least(1), default=GIF_FRAMES, metavar="N",
                   help=f"the GIF's frames: one a step up to N steps, N spread over a longer "
                        f"run ({GIF_FRAMES})")


def add_planner_arg(p):
    p.add_argument("--planner", metavar="FILE",
                   help="a planner of this map (lbbc prepare): its set-up instead of a new one")


def use_planner(args, scene):
    """With ``--planner FILE``: check the file against ``scene``'s map and let its first
    solve take the saved set-up (:func:`..planner.preload`); a ``--method`` or
    ``--representation`` whose solves would not use that set-up is refused, not ignored."""
    if getattr(args, "planner", None):
        from ..errors import LbbcError
        from ..planner import preload
        from ..solvers import DEFAULT_METHOD

        header = preload(args.planner, scene)
        planned = header.get("resolved_method") or header.get("method") or "direct"
        rep = representation(args) if hasattr(args, "representation") else "log"
        asked = getattr(args, "method", None) or DEFAULT_METHOD[rep]
        if asked != planned:
            how = (f"--method {args.method}" if getattr(args, "method", None)
                   else f"--representation {rep} (solved by {asked})")
            raise LbbcError(f"--planner: {args.planner} holds the {planned} method's set-up, "
                            f"which {how} does not use; expected --method {planned}, or no "
                            "--planner")
    return scene


def add_starts_args(p):
    p.add_argument("--start", type=at_least(0), nargs=2, action="append", metavar=("ROW", "COL"),
                   help="a start cell (repeatable)")
    p.add_argument("--start-xy", type=real, nargs=2, action="append", metavar=("X", "Y"),
                   help="a start by its map coordinates in metres (ROS maps; repeatable)")
    p.add_argument("--starts", metavar="FILE", help="a CSV file of start cells: row,col per line")
    p.add_argument("--random-starts", type=at_least(1), metavar="N",
                   help="N distinct random free cells joined to the goal (drawn with --seed)")
    p.add_argument("--seed", type=seed, default=0, help="the agents' and the random starts' seed (0)")


def starts_of(args, scene):
    """The starts the options give (cells, ``(n, 2)`` int), the scene's own when none is
    given, and a clear error when there are none at all."""
    import numpy as np

    from ..errors import LbbcError
    from ..scene import random_free_cells, read_cells

    given = []
    if args.start:
        given.append(np.array(args.start, dtype=np.int64))
    if args.start_xy:
        given.append(np.array([scene.cell_at(x, y) for x, y in args.start_xy], dtype=np.int64))
    if args.starts:
        given.append(read_cells(args.starts))
    if args.random_starts:
        given.append(random_free_cells(scene, args.random_starts, args.seed))
    cells = np.concatenate(given) if given else np.array(scene.starts, dtype=np.int64).reshape(-1, 2)
    if not len(cells):
        raise LbbcError(f"{scene.name}: starts: the scene has none; expected --start ROW COL, "
                        "--start-xy X Y, --starts FILE or --random-starts N")
    return scene.with_starts([tuple(c) for c in cells]).starts


def read_cells_of(scene, path, columns, metres=False):
    """``(cells, lines)`` from the CSV ``path``: integer ``columns`` (cells: ``row, col``
    pairs), or with ``metres`` their ``x, y`` in metres on a ROS map (each pair the cell
    :meth:`.Scene.cell_at` holds it in, an error naming the line where it is off the map)."""
    import numpy as np

    from ..errors import LbbcError
    from ..scene import read_cells

    if not metres:
        return read_cells(path, columns, lines=True)
    if not scene.meta.get("resolution"):
        raise LbbcError(f"{path}: metres need a ROS map (its YAML's resolution); expected "
                        "cells (row, col) on this map")
    names = [c.replace("row", "x").replace("col", "y") for c in columns]   # start_x, ...
    values, lines = read_cells(path, names, lines=True, real=True)
    cells = np.empty(values.shape, dtype=np.int64)
    for k, (line, row) in enumerate(zip(lines, values.tolist())):
        for j in range(0, len(row), 2):
            try:
                cells[k, j:j + 2] = scene.cell_at(row[j], row[j + 1])
            except LbbcError as e:
                raise LbbcError(f"{path}: line {line}: {str(e).split(': ', 1)[1]}") from None
    return cells, lines


def check_free_line(scene, path, line, cell, what=""):
    """A one-line error naming ``path``'s ``line`` unless ``cell`` (read from it) is a free
    cell of ``scene`` (``what``: "the start ", ...)."""
    from ..errors import LbbcError
    from ..scene import WALL

    r, c = (int(v) for v in cell)
    if not (0 <= r < scene.shape[0] and 0 <= c < scene.shape[1]):
        raise LbbcError(f"{path}: line {line}: {what}{[r, c]} is outside the "
                        f"{scene.shape[0]}x{scene.shape[1]} map; expected a free cell")
    if scene.kind[r, c] == WALL:
        raise LbbcError(f"{path}: line {line}: {what}{scene.describe((r, c))} "
                        f"{scene.why_blocked((r, c))}; expected a free cell")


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

    return getattr(args, "representation", None) or DEFAULT


def add_method_arg(p):
    from ..solvers import STENCILS, available_methods

    p.add_argument("--method", default=None,
                   help=f"log field: {', '.join(available_methods('log'))}; temperature: "
                        f"{', '.join(available_methods('temperature'))}; complement: "
                        f"{', '.join(available_methods('complement'))} (default: direct for the "
                        "log field, 4egsor for the others)")
    p.add_argument("--stencil", choices=STENCILS, default=None,
                   help="the Laplacian: 9 runs --method's nine-point kin (gs, sor, egsor, 4egsor "
                        "-> gs9 ... 4egsor9, the temperature only); default the method's own")
    p.add_argument("--force", action="store_true",
                   help=f"run an iterative method even where its estimate passes {SLOW_FACTOR}x "
                        "the direct method's (refused otherwise)")


def resolve_stencil(args):
    """``--stencil`` folded into ``--method`` (:func:`..solvers.on_stencil`) before a command
    runs, so that every command taking a method honours it; a combination not built is a
    one-line error."""
    if getattr(args, "stencil", None) is not None:
        from ..solvers import on_stencil

        args.method = on_stencil(args.method, args.stencil, representation(args))


#: An iterative solve whose estimate passes this many times the direct method's (and
#: ``SLOW_FLOOR`` seconds) is stopped in one line that names the faster way, unless --force.
SLOW_FACTOR, SLOW_FLOOR = 10, 60.0


def solve_progress(args, scene, bar, rep):
    """The progress callback of the CLI's solve of ``scene``: the bar's line, with the
    seconds left once the change has fallen, and -- without ``--force`` -- a one-line
    refusal of an iterative method whose estimate passes ``SLOW_FACTOR`` times the direct
    method's (:func:`..solvers.direct.estimate_seconds`) and ``SLOW_FLOOR`` seconds."""
    import numpy as np

    from ..errors import LbbcError
    from ..scene import WALL
    from ..solvers import DEFAULT_METHOD, direct, get_method

    method = get_method(args.method or DEFAULT_METHOD[rep])
    if not method.iterative:
        return bar.solver_callback()
    tol = args.tol if getattr(args, "tol", None) is not None else method.tols.get(rep)
    fast = direct.estimate_seconds(int(np.count_nonzero(scene.kind != WALL)))

    def guard(left):
        if getattr(args, "force", False) or not left.seconds > max(SLOW_FACTOR * fast, SLOW_FLOOR):
            return
        ahead = f"about {left.seconds:,.0f} s more" if np.isfinite(left.seconds) else \
            "no end in sight"
        raise LbbcError(f"{method.name} on {scene.name or 'the map'}: {ahead} ({left.iterations:,} "
                        f"iterations, change {left.change:.3g} falling to tol {tol:g}), over "
                        f"{SLOW_FACTOR}x the direct method's estimated {fast:.1f} s; expected "
                        "--method direct, or --force to run it")
    return bar.solver_callback(tol, guard)


def add_omega_tol_args(p):
    """``--omega`` and ``--tol``, their help from the registry."""
    from ..solvers.registry import relaxing, tol_help

    p.add_argument("--omega", default=None,
                   help=f"{', '.join(relaxing())} only: 'auto' (their default) or a number in "
                        "(0, 2)")
    p.add_argument("--tol", type=real, default=None,
                   help=f"iterative methods: where to stop (defaults: {tol_help()})")


def check_shorten(args):
    """``--shorten`` only with ``--smooth``, refused before any work."""
    from ..errors import LbbcError

    if getattr(args, "shorten", False) and not getattr(args, "smooth", False):
        raise LbbcError("--shorten: pulls a continuous curve taut; expected --smooth with it")


def add_quiet_arg(p):
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def add_json_arg(p):
    p.add_argument("--json", action="store_true", help="print only JSON on stdout")


def load(args):
    from ..scene import load_scene

    scene = load_scene(args.scene, size=args.size)
    if getattr(args, "goal", None):
        scene = scene.with_goal(tuple(args.goal))
    elif getattr(args, "goal_xy", None):
        scene = scene.with_goal(scene.cell_at(*args.goal_xy))
    return use_planner(args, with_body(args, scene))


def load_for_solving(args):
    """The scene of ``args``, which must have a goal, with Taichi started on ``args``' backend."""
    from .. import backend

    scene = load(args)
    scene.require_goal()
    backend.init(args.arch, args.precision)
    return scene


def emit(args, data, text):
    """Print ``data`` as strict JSON with ``--json``, else ``text``."""
    from ..files import json_text

    if getattr(args, "json", False):
        sys.stdout.write(json_text(data, indent=2) + "\n")
    else:
        print(text)
