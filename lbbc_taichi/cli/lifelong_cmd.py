"""``lbbc lifelong MAP --agents N --steps T``: robots that take the next task when they
finish one (:func:`..lifelong.plan_lifelong`)."""

from .common import (add_backend_args, add_body_args, add_gif_arg, add_json_arg, add_planner_arg,
                     add_quiet_arg,
                     at_least, check_free_line, emit, read_cells_of, seed, use_planner, with_body)

HELP = "lifelong tasks: N robots serve a queue of goals for T steps, never colliding"


def add_args(p):
    p.add_argument("map", help="the map (.map, .yaml, .png, .toml)")
    p.add_argument("--agents", type=at_least(1), required=True, metavar="N",
                   help="robots, from distinct random free cells (with --seed)")
    tasks = p.add_mutually_exclusive_group(required=True)
    tasks.add_argument("--tasks", metavar="FILE", help="a CSV of goal cells, row,col per line: "
                                                      "the queue, in order")
    tasks.add_argument("--tasks-xy", metavar="FILE",
                       help="the same in metres on a ROS map: x,y per line")
    tasks.add_argument("--random-tasks", type=at_least(1), metavar="K",
                       help="K random free cells of the robots' region (with --seed)")
    p.add_argument("--steps", type=at_least(1), required=True, metavar="T")
    p.add_argument("--window", type=at_least(1), default=None, metavar="W",
                   help="steps planned together before arrivals take their next task (8)")
    p.add_argument("--controller", default="descent", choices=("descent", "lbbc"))
    p.add_argument("--incomplete", action="store_true",
                   help="PIBT windows only: no LaCAM search when a task has waited 2 (H + W) "
                        "steps")
    p.add_argument("--moves", type=int, default=8, metavar="4|8",
                   help="the model: 8 (and diagonals, the default) or 4 (up, down, left, "
                        "right or wait: the MAPF benchmarks')")
    p.add_argument("--seed", type=seed, default=0, help="the draws' and the priorities' seed (0)")
    add_body_args(p)
    add_gif_arg(p, "the robots")
    add_planner_arg(p)
    add_quiet_arg(p)
    add_backend_args(p)
    add_json_arg(p)


def run(args):
    import numpy as np

    from .. import backend
    from ..agents.conflicts import check_moves
    from ..errors import LbbcError
    from ..lifelong import BYTES_PER_TASK, WINDOW, plan_lifelong
    from ..planner import Planner
    from ..scene import largest_region, load_scene
    from ..scene.model import check_agents_fit

    check_moves(args.moves)
    scene = use_planner(args, with_body(args, load_scene(args.map)))
    region = largest_region(scene)
    if args.agents > len(region):
        raise LbbcError(f"--agents {args.agents}: the map's largest region has {len(region)} "
                        f"free cells; expected at most {len(region)}")
    rng = np.random.default_rng(args.seed)
    starts = region[rng.choice(len(region), size=args.agents, replace=False)]
    if args.tasks or args.tasks_xy:
        source = args.tasks or args.tasks_xy
        tasks, lines = read_cells_of(scene, source, ("row", "col"), bool(args.tasks_xy))
        for line, cell in zip(lines, tasks):
            check_free_line(scene, source, line, cell)
    else:
        check_agents_fit(args.random_tasks, scene.name, key="--random-tasks",
                         per=BYTES_PER_TASK, what="tasks")
        tasks = region[rng.choice(len(region), size=args.random_tasks)]
    backend.init(args.arch, args.precision)
    r = plan_lifelong(scene, starts, tasks, steps=args.steps, window=args.window or WINDOW,
                      controller=args.controller, seed=args.seed, planner=Planner(scene),
                      complete=not args.incomplete, moves=args.moves)
    if args.gif is not None:
        from ..plot import save_animation

        save_animation(scene, None, [r.paths[:, i] for i in range(args.agents)], args.gif,
                       frames=args.gif_frames, goals=r.open_tasks)
    service = r.service
    from ..scene.model import map_record
    from ..view import encode_steps

    summary = {"output": "lifelong", "map": map_record(scene, args.map), "scene": scene.name,
               "agents": args.agents, "steps": args.steps,
               "tasks_done": r.tasks_done, "throughput": r.throughput,
               "service_median": float(np.median(service)) if len(service) else None,
               "service_p90": float(np.percentile(service, 90)) if len(service) else None,
               "conflicts": r.conflicts, "seconds_per_step": r.seconds_per_step,
               "windows": r.windows, "longest_wait": r.longest_wait, "searches": r.searches,
               "finished": [[int(t), int(i), [int(c) for c in g]] for t, i, g in r.finished],
               "given": [[int(t), int(i), [int(c) for c in g]] for t, i, g in r.given],
               "paths": encode_steps(r.paths)}
    text = (f"{scene.name}: {args.agents} robots, {args.steps} steps: {r.tasks_done} tasks done "
            f"({r.throughput:.3f} per step), service median "
            f"{summary['service_median'] if summary['service_median'] is not None else '-'} "
            f"steps, longest wait {r.longest_wait} steps, conflicts {r.conflicts}; "
            f"{1e3 * r.seconds_per_step:.1f} ms per step over "
            f"{r.windows} windows" + (f"\nAnimation in {args.gif}" if args.gif else ""))
    emit(args, summary, text)
