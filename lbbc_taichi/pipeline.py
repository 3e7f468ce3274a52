"""``lbbc run``: one scene end to end -- solve, plan with both controllers, figures, summary."""

from pathlib import Path

import numpy as np

from .errors import LbbcError
from .files import json_text, write_text
from .progress import Progress
from .representation import DEFAULT
from .scene import random_free_cells

#: The controllers a run compares: plain descent against LBBC (Fig. 3).
COMPARED = ("descent", "lbbc")


def run_scene(scene, out, method=None, omega=None, seed=0, swarm=300, quiet=False,
              prefix="", representation=DEFAULT, smooth=False, shorten=False):
    """Solve ``scene``, plan its starts with descent and LBBC, draw Fig. 3(a)-(d), the
    convergence and a swarm GIF, and write ``summary.json`` and ``summary.md`` to ``out``.
    With ``smooth`` (and ``shorten``), also each start's continuous curve (its taut curve)
    beside LBBC's walk: the ``curves`` figure and the summary's ``curves`` rows.

    Returns
    -------
    dict
        The summary (also in ``summary.json``); ``figures`` maps names to files.
    """
    from . import plot
    from .agents import label_regions, plan
    from .fieldio import save_field
    from .solvers import solve

    scene.require_goal()
    if smooth and scene.meta.get("events"):
        raise LbbcError(f"{scene.name or 'scene'}: smooth: curves are not drawn for a scene whose "
                        "map changes ([[events]]); expected no --smooth with it")
    out = Path(out)
    with Progress(f"solve {scene.name}", quiet=quiet) as bar:
        field = solve(scene, method, omega=omega, progress=bar.solver_callback(),
                      representation=representation)
    save_field(out / f"{prefix}field.npz", scene, field)
    if scene.meta.get("events"):
        return _scripted_run(scene, field, out, method, omega, seed, swarm, prefix,
                             representation)
    labels = label_regions(scene)
    plans = {c: plan(scene, field, controller=c, seed=seed, regions=labels) for c in COMPARED}
    figures = {}

    def fig(name, draw, *a, **k):
        for ext in ("png", "svg"):
            draw(*a, dest=out / f"{prefix}{name}.{ext}", **k)
        figures[name] = f"{prefix}{name}.png"

    for c, r in plans.items():
        fig(f"field-{c}", plot.save_field_figure, scene, field, paths=r.paths, statuses=r.status,
            title=f"{scene.name}: {c} ({sum(s == 'reached' for s in r.status)}/"
                  f"{len(r.status)} reached)")
    fig("surface", plot.save_surface, scene, field, paths=plans["lbbc"].paths)
    curves = (_curve_rows(scene, field, plans["lbbc"], labels, seed, shorten, fig)
              if smooth else None)
    if len(field.history):                            # the direct method has no iterations
        fig("convergence", plot.save_convergence, {f"{field.method} (omega {field.omega:.4f})"
                                                   if field.omega == field.omega else field.method:
                                                   field.history},
            title=f"{scene.name}: convergence")
    if swarm:
        starts = random_free_cells(scene, swarm, seed, labels=labels)
        many = plan(scene, field, starts=starts, controller="lbbc", seed=seed, regions=labels)
        plot.save_animation(scene, field, many.paths, out / f"{prefix}swarm.gif")
        figures["swarm"] = f"{prefix}swarm.gif"
        swarm_summary = {"agents": len(starts),
                         "reached": int(sum(s == "reached" for s in many.status)),
                         "agent_steps_per_second": many.agent_steps_per_second}
    else:
        swarm_summary = None
    summary = {
        "scene": scene.name, "shape": list(scene.shape), "goal": list(map(int, scene.goal)),
        "solve": _solve_summary(field),
        "controllers": {c: {"reached": int(sum(s == "reached" for s in r.status)),
                            "agents": r.rows(paths=True)} for c, r in plans.items()},
        "swarm": swarm_summary, "field": f"{prefix}field.npz", "figures": figures,
        "curves": curves, "resolution": scene.resolution}
    write_text(out / f"{prefix}summary.json", json_text(summary))
    write_text(out / f"{prefix}summary.md", summary_markdown(summary))
    return summary


def _curve_rows(scene, field, lbbc, labels, seed, shorten, fig):
    """The summary's ``curves`` rows: each of LBBC's starts' walk (``lbbc``, measured as a
    curve), streamline and (``shorten``) taut curve, their metrics and points; the
    ``curves`` figure drawn by ``fig``."""
    from . import plot
    from .agents import plan
    from .agents.certified import shortest_certified
    from .agents.curves import metrics

    smooth_plan = plan(scene, field, starts=lbbc.starts, controller="lbbc", seed=seed,
                       regions=labels, smooth=True)
    taut = (shortest_certified(scene, smooth_plan.curves, smooth_plan.curve_status)
            if shorten else None)                  # these curves, as plan(shorten=True)
    fig("curves", plot.save_curves_figure, scene, field, walks=lbbc.paths,
        curves=smooth_plan.curves, taut=taut,
        title=f"{scene.name}: LBBC walks, streamlines" + (", taut curves" if taut else ""))
    walks = metrics(scene, [p.astype(float) for p in lbbc.paths])   # measured as curves
    curves = [{"start": a["start"], "walk_status": a["status"],
               **{f"walk_{k}": v for k, v in w.items()},
               **{k: v for k, v in c.items() if k.startswith("smooth_")}}
              for a, w, c in zip(lbbc.rows(), walks, smooth_plan.rows())]
    if taut:
        for row, t in zip(curves, metrics(scene, taut)):
            row |= {"taut_status": row["smooth_status"]} | {f"taut_{k}": v
                                                           for k, v in t.items()}
    for k, row in enumerate(curves):          # the points, for 'lbbc view', as rows() rounds
        row["streamline"] = np.round(smooth_plan.curves[k], 6).tolist()
        if taut:
            row["taut"] = np.round(taut[k], 6).tolist()
    return curves


def _scripted_run(scene, field, out, method, omega, seed, swarm, prefix, representation):
    """:func:`run_scene` of a scene whose map changes (``[[events]]``): both controllers
    re-plan after each event (:meth:`.Planner.plan_events`); the field figures show the
    last map, the swarm GIF every map in turn."""
    from . import plot
    from .planner import Planner

    options = {} if omega is None else {"omega": omega}
    planner = Planner(scene, method, representation, **options)
    runs = {c: planner.plan_events(scene.starts, scene.goal, controller=c, seed=seed)
            for c in COMPARED}
    last_scene, last_field = runs["lbbc"].timeline[-1][1], runs["lbbc"].fields[-1]
    figures = {}
    for c, r in runs.items():
        for ext in ("png", "svg"):
            plot.save_field_figure(last_scene.with_goal(scene.goal), last_field,
                                   out / f"{prefix}field-{c}.{ext}", paths=r.paths,
                                   statuses=r.status,
                                   title=f"{scene.name}: {c} through {len(r.events)} map "
                                         f"change(s) ({r.status.count('reached')}/"
                                         f"{len(r.status)} reached)")
        figures[f"field-{c}"] = f"{prefix}field-{c}.png"
    swarm_summary = None
    if swarm:
        starts = random_free_cells(scene, swarm, seed)
        many = planner.plan_events(starts, scene.goal, controller="lbbc", seed=seed)
        plot.save_animation(scene, field, many.paths, out / f"{prefix}swarm.gif",
                            timeline=many.timeline)
        figures["swarm"] = f"{prefix}swarm.gif"
        swarm_summary = {"agents": len(starts), "reached": many.status.count("reached"),
                         "blocked": many.status.count("blocked")}
    summary = {
        "scene": scene.name, "shape": list(scene.shape), "goal": list(map(int, scene.goal)),
        "solve": _solve_summary(field),
        "controllers": {c: {"reached": r.status.count("reached"), "agents": r.rows()}
                        for c, r in runs.items()},
        "events": runs["lbbc"].events, "swarm": swarm_summary, "field": f"{prefix}field.npz",
        "figures": figures, "curves": None, "resolution": scene.resolution}
    write_text(out / f"{prefix}summary.json", json_text(summary))
    write_text(out / f"{prefix}summary.md", summary_markdown(summary))
    return summary


def _solve_summary(field):
    return {"method": field.method, "representation": field.representation,
            "omega": field.omega, "iterations": field.iterations,
            "converged": field.converged, "max_change": field.max_change,
            "criterion": field.criterion, "residual": field.residual,
            "seconds": field.seconds, "compile_seconds": field.compile_seconds}


def summary_markdown(s, heading="#"):
    sv = s["solve"]
    per_cell = s.get("resolution")                  # metres a cell on a ROS map
    unit = "m" if per_cell else "cells"

    def size(v, digits=1):                    # a length or a clearance, in the table's unit
        return f"{v * per_cell:.{digits + 2}f}" if per_cell else f"{v:.{digits}f}"

    omega = f", omega {sv['omega']:.4f}" if sv["omega"] is not None and sv["omega"] == sv["omega"] else ""
    how = (f"{sv['method']}{omega}, {sv['iterations']} iterations to {sv['criterion']} "
           f"{sv['max_change']:.3g}" if sv["iterations"] else f"{sv['method']} (exact, no iterations)")
    lines = [f"{heading} {s['scene']} ({s['shape'][0]}x{s['shape'][1]}, goal {tuple(s['goal'])})", "",
             f"Field: {sv['representation']}, {how}, {sv['seconds']:.3f} s "
             f"(+{sv['compile_seconds']:.2f} s compile). Saved as `{s['field']}`.", "",
             f"| controller | start | status | length ({unit}) | steps | turns | "
             f"clearance ({unit}) |", "|---|---|---|---|---|---|---|"]
    for c, res in s["controllers"].items():
        for a in res["agents"]:
            clear = size(a["clearance"]) if "clearance" in a else "-"
            lines.append(f"| {c} | {tuple(a['start'])} | {a['status']} | {size(a['length'])} | "
                         f"{a['steps']} | {a['turns']} | {clear} |")
    lines.append("")
    for e in s.get("events") or []:
        lines.append(f"- after step {e['step']}: {e['action']} {e['cells']} cell(s); every robot "
                     f"on its way planned again on the new field"
                     + (f"; robots {e['stopped']} stood there and stopped" if e["stopped"] else ""))
    if s.get("events"):
        lines.append("")
    if s.get("curves"):
        taut = "taut_length" in s["curves"][0]
        lines += [f"| start | LBBC walk length ({unit}) | curve | curve length ({unit}) | "
                  f"clearance walk / curve ({unit}) | turning walk / curve (rad) |"
                  + (f" taut length ({unit}) | taut turning (rad) |" if taut else ""),
                  "|---|---|---|---|---|---|" + ("---|---|" if taut else "")]
        for c in s["curves"]:
            lines.append(f"| {tuple(c['start'])} | {size(c['walk_length'])} | "
                         f"{c['smooth_status']} | {size(c['smooth_length'])} | "
                         f"{size(c['walk_clearance'], 2)} / {size(c['smooth_clearance'], 2)} | "
                         f"{c['walk_turning']:.2f} / {c['smooth_turning']:.2f} |"
                         + (f" {size(c['taut_length'])} | {c['taut_turning']:.2f} |"
                            if taut else ""))
        lines.append("")
    names = {"field-descent": "Fig. 3(a)/(b): plain descent", "field-lbbc": "Fig. 3(c): LBBC",
             "surface": "Fig. 3(d): surface",
             "curves": "grid walks and continuous curves", "convergence": "convergence", "swarm": "swarm"}
    for key, f in s["figures"].items():
        lines += [f"![{names.get(key, key)}]({f})", ""]
    if s["swarm"]:
        sw = s["swarm"]
        speed = (f" ({sw['agent_steps_per_second']:.3g} agent-steps/s)"
                 if "agent_steps_per_second" in sw else "")
        lines += [f"Swarm: {sw['reached']}/{sw['agents']} LBBC agents from random free cells "
                  f"reached the goal{speed}.", ""]
    return "\n".join(lines)
