"""``lbbc run``: one scene end to end -- solve, plan with both controllers, figures, summary."""

from pathlib import Path


from .files import json_text, write_text
from .progress import Progress
from .representation import DEFAULT
from .scene import random_free_cells

#: The controllers a run compares: plain descent against LBBC (Fig. 3).
COMPARED = ("descent", "lbbc")


def run_scene(scene, out, method=None, omega=None, seed=0, swarm=300, quiet=False,
              prefix="", representation=DEFAULT):
    """Solve ``scene``, plan its starts with descent and LBBC, draw Fig. 3(a)-(d), the
    convergence and a swarm GIF, and write ``summary.json`` and ``summary.md`` to ``out``.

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
    out = Path(out)
    with Progress(f"solve {scene.name}", quiet=quiet) as bar:
        field = solve(scene, method, omega=omega, progress=bar.solver_callback(),
                      representation=representation)
    save_field(out / f"{prefix}field.npz", scene, field)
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
        "solve": {"method": field.method, "representation": field.representation,
                  "omega": field.omega, "iterations": field.iterations,
                  "converged": field.converged, "max_change": field.max_change,
                  "criterion": field.criterion, "residual": field.residual,
                  "seconds": field.seconds, "compile_seconds": field.compile_seconds},
        "controllers": {c: {"reached": int(sum(s == "reached" for s in r.status)),
                            "agents": r.rows()} for c, r in plans.items()},
        "swarm": swarm_summary, "field": f"{prefix}field.npz", "figures": figures}
    write_text(out / f"{prefix}summary.json", json_text(summary))
    write_text(out / f"{prefix}summary.md", summary_markdown(summary))
    return summary


def summary_markdown(s, heading="#"):
    sv = s["solve"]
    omega = f", omega {sv['omega']:.4f}" if sv["omega"] is not None and sv["omega"] == sv["omega"] else ""
    how = (f"{sv['method']}{omega}, {sv['iterations']} iterations to {sv['criterion']} "
           f"{sv['max_change']:.3g}" if sv["iterations"] else f"{sv['method']} (exact, no iterations)")
    lines = [f"{heading} {s['scene']} ({s['shape'][0]}x{s['shape'][1]}, goal {tuple(s['goal'])})", "",
             f"Field: {sv['representation']}, {how}, {sv['seconds']:.3f} s "
             f"(+{sv['compile_seconds']:.2f} s compile). Saved as `{s['field']}`.", "",
             "| controller | start | status | length | steps | turns | clearance |",
             "|---|---|---|---|---|---|---|"]
    for c, res in s["controllers"].items():
        for a in res["agents"]:
            lines.append(f"| {c} | {tuple(a['start'])} | {a['status']} | {a['length']:.1f} | "
                         f"{a['steps']} | {a['turns']} | {a['clearance']:.1f} |")
    lines.append("")
    names = {"field-descent": "Fig. 3(a)/(b): plain descent", "field-lbbc": "Fig. 3(c): LBBC",
             "surface": "Fig. 3(d): surface", "convergence": "convergence", "swarm": "swarm"}
    for key, f in s["figures"].items():
        lines += [f"![{names.get(key, key)}]({f})", ""]
    if s["swarm"]:
        sw = s["swarm"]
        lines += [f"Swarm: {sw['reached']}/{sw['agents']} LBBC agents from random free cells "
                  f"reached the goal ({sw['agent_steps_per_second']:.3g} agent-steps/s).", ""]
    return "\n".join(lines)
