"""``lbbc plan SCENE``: solve (or load) the field and move robots from their starts to the goal."""

from .common import (add_backend_args, add_json_arg, add_method_arg, add_representation_arg,
                     add_scene_args, add_starts_args, at_least, check_shorten, emit,
                     load_for_solving, out_file, representation, solve_progress, starts_of)

HELP = "plan paths from start points to the scene's goal"
#: Above this many agents the output lists the totals, not one row per agent.
LISTED_AGENTS = 10_000
#: ``--figure`` draws the first this many robots.
FIGURE_ROBOTS = 20


def add_args(p):
    add_scene_args(p)
    add_starts_args(p)
    p.add_argument("--field", help="use a field saved by 'lbbc solve --save' instead of solving")
    p.add_argument("--controller", default="lbbc", choices=("lbbc", "lbbc-paper", "descent"),
                   help="lbbc (default: down the slope first, behaviours where there is "
                        "none), lbbc-paper (the paper's arbitration) or descent")
    p.add_argument("--max-steps", type=at_least(1), default=None,
                   help="steps before an agent times out (default 8 (H + W))")
    p.add_argument("--smooth", action="store_true",
                   help="also follow the field's gradient continuously: each agent's curve "
                        "(row, col floats; x, y in metres on ROS maps) and its length, exact "
                        "clearance, turning and curvature")
    p.add_argument("--shorten", action="store_true",
                   help="with --smooth: pull each curve taut by exact line of sight")
    p.add_argument("--export", metavar="FILE", type=out_file(".csv", ".yaml", ".yml", ".json"),
                   help="write each robot's curve (with --smooth; else its walk) as waypoints "
                        "x, y, yaw: metres in the map frame on ROS maps, cells (x the column) "
                        "otherwise; .csv, .yaml (one nav_msgs/Path per robot) or .json")
    p.add_argument("--frame-id", default="map", help="the frame the exported paths are in "
                                                    "(default map)")
    p.add_argument("--figure", metavar="OUT", type=out_file(".png", ".svg"),
                   help=f"draw the plan over its field to OUT (.png or .svg): each robot's walk "
                        f"and, with --smooth, its curve (and with --shorten its taut curve), the "
                        f"body's outline and margin; metres on ROS maps; the first "
                        f"{FIGURE_ROBOTS} robots")
    add_method_arg(p)
    add_representation_arg(p)
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    import time

    import numpy as np

    from ..agents import plan

    check_shorten(args)
    t_field = time.perf_counter()
    scene = load_for_solving(args)
    starts = starts_of(args, scene)
    u, rep = _field(args, scene)
    field_seconds = time.perf_counter() - t_field
    listed = len(starts) <= LISTED_AGENTS
    drawn = args.figure is not None
    r = plan(scene, u, starts=starts, controller=args.controller, seed=args.seed,
             max_steps=args.max_steps, representation=rep,
             record_paths=listed or args.export is not None or drawn,
             smooth=args.smooth)
    streamlines = r.curves
    if args.shorten:                   # the figure and the JSON show the streamline and its taut curve
        from dataclasses import replace

        from ..agents.certified import shortest_certified

        r = replace(r, curves=shortest_certified(scene, r.curves, r.curve_status),
                    _metrics=None)
    if drawn:
        _figure(args.figure, scene, u, rep, r, streamlines, args)
    if args.export is not None:
        _export(args, scene, starts, r)
    from ..scene.model import map_record

    res = scene.resolution                        # rows() gives metres on a ROS map itself
    reached = sum(s == "reached" for s in r.status)
    data = {"output": "plan", "scene": scene.name, "map": map_record(scene, args.scene, args.size,
                                                                      args.field),
            "shorten": bool(args.shorten), "controller": args.controller, "seed": args.seed,
            "representation": rep, "agents_total": len(r.status), "reached": reached,
            "agents": r.rows(paths=True) if listed else None,
            "seconds": r.seconds, "setup_seconds": r.setup_seconds,
            "field_seconds": field_seconds}
    lines = [f"{scene.name}: {args.controller}, {reached}/{len(r.status)} reached in {r.seconds:.3f} s "
             f"of stepping (the map and its field {field_seconds:.2f} s "
             f"{'loaded' if args.field else 'solved'}, the plan's set-up {r.setup_seconds:.2f} s)"]
    if listed:
        for k, a in enumerate(data["agents"]):
            if args.shorten:
                a["streamline"] = np.round(streamlines[k], 6).tolist()
            if args.smooth and res:
                a["curve_xy"] = scene.poses_of(a["curve"])
            lines += _agent_lines(a, res, args.smooth)
    else:
        lines.append(f"  ({len(r.status)} agents: totals only, no rows above {LISTED_AGENTS})")
    if args.export is not None:
        lines.append(f"Paths ({'curves' if args.smooth else 'walks'}) in {args.export}")
        data["export"] = args.export
    if drawn:
        lines.append(f"Figure in {args.figure}")
        data["figure"] = args.figure
    emit(args, data, "\n".join(lines))


def _field(args, scene):
    """``(field, representation)``: the saved field of ``--field`` (its representation the
    one ``--representation`` names, if any), or the map's solved."""
    from ..errors import LbbcError
    from ..solvers import solve

    if args.field:
        from ..fieldio import load_field
        from ..representation import check_representation

        u, meta = load_field(args.field, scene)
        rep = check_representation(meta.get("representation", "temperature"))
        if args.representation not in (None, rep):
            raise LbbcError(f"{args.field}: --representation: the saved field is a {rep} field; "
                            f"expected --representation {rep} or none")
        return u, rep
    from ..progress import Progress

    rep = representation(args)
    with Progress(f"{args.method or 'solve'} on {scene.name}",
                  quiet=getattr(args, "json", False)) as bar:
        return solve(scene, args.method, representation=rep,
                     progress=solve_progress(args, scene, bar, rep)).u, rep


def _agent_lines(a, res, smooth):
    """The text lines of one robot's row ``a``: in metres on a ROS map (``res``), else cells."""
    if res:                                   # a ROS map: metres throughout
        x, y = a["start_xy"]
        lines = [f"  start ({x:g}, {y:g}) m: {a['status']}, length {a['length_m']:.2f} m, "
                 f"{a['steps']} steps, {a['turns']} turns, clearance {a['clearance_m']:.2f} m"]
    else:
        lines = [f"  start {a['start']}: {a['status']}, length {a['length']:.1f} cells, "
                 f"{a['steps']} steps, {a['turns']} turns, clearance {a['clearance']:.1f} cells"]
    if smooth:
        unit, k = ("m", res) if res else ("cells", 1.0)
        lines.append(f"    smooth curve: {a['smooth_status']}, length "
                     f"{a['smooth_length'] * k:.2f} {unit}, clearance "
                     f"{a['smooth_clearance'] * k:.2f} {unit}, turning "
                     f"{a['smooth_turning']:.2f} rad, {a['fallbacks']} grid fall-backs")
    return lines


def _export(args, scene, starts, r):
    """``lbbc plan --export``: every robot's curve (``--smooth``) or walk, in one file."""
    import numpy as np

    from ..export import write_paths

    robots = [(start, r.curve_status[k] if args.smooth else r.status[k],
               r.curves[k] if args.smooth else r.paths[k])
              for k, start in enumerate(np.asarray(starts).tolist())]
    write_paths(args.export, scene, robots, frame_id=args.frame_id)


def _figure(dest, scene, u, rep, r, streamlines, args):
    """``lbbc plan --figure``: the first :data:`FIGURE_ROBOTS` robots' walks (and curves)
    over the field."""
    from .. import plot

    k = min(len(r.status), FIGURE_ROBOTS)
    shown = f" (the first {k} of {len(r.status)})" if k < len(r.status) else ""
    reached = sum(s == "reached" for s in r.status)
    title = f"{scene.name}: {args.controller}, {reached}/{len(r.status)} reached{shown}"
    if args.smooth:
        plot.save_curves_figure(scene, u, dest, walks=r.paths[:k], curves=streamlines[:k],
                                taut=r.curves[:k] if args.shorten else None, title=title,
                                representation=rep)
    else:
        plot.save_field_figure(scene, u, dest, paths=r.paths[:k], statuses=r.status[:k],
                               title=title, representation=rep)
