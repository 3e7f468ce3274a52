"""Figures with matplotlib (Agg), from NumPy arrays and results only.

Every figure is written through :func:`files.atomic_path`, as PNG or SVG by suffix.
"""

import numpy as np

from .files import atomic_path
from .representation import field_values
from .scene import GOAL, WALL

PATH_COLOURS = ("tab:red", "tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink")
#: Up to this many paths, each has its own legend entry; beyond, one entry a status.
LEGEND_PATHS = 8
#: A map wider than this many times its height gets its colour bar below it, not beside.
WIDE = 1.6


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, dest, dpi=110):
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=str(dest).rsplit(".", 1)[-1])
    _plt().close(fig)
    return dest


def readable(field, scene, representation=None):
    """``log10 w = log10(1 - u)`` of the free cells, so that values next to 1 stay apart
    (exact from the log field), and the mask of the cells where float64 keeps nothing of
    ``w`` (``1 - u`` exactly 0 in the temperature, an underflow in the complement): NaN
    there and on walls."""
    u, rep = field_values(field, representation)
    gap = u if rep == "log" else (u if rep == "complement" else 1.0 - u)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = gap / np.log(10.0) if rep == "log" else np.log10(gap)
    flat = ~np.isfinite(out) & (scene.kind != WALL)
    out = np.where(np.isfinite(out) & (scene.kind != WALL), out, np.nan)
    return out, flat


def _axes(ax, scene):
    """Row and column axes; on a ROS map (``resolution`` in ``meta``) its x and y in metres
    (the map's unrotated frame: the origin's yaw is not drawn)."""
    h, w = scene.shape
    free = np.argwhere(_open_part(scene))              # the map's open part, and a margin
    if len(free):                                      # (a ROS map is mostly unknown)
        (r0, c0), (r1, c1) = free.min(axis=0), free.max(axis=0)
        pad = max(2, int(0.03 * max(h, w)))
        ax.set_xlim(max(c0 - pad, 0) - 0.5, min(c1 + pad, w - 1) + 0.5)
        ax.set_ylim(min(r1 + pad, h - 1) + 0.5, max(r0 - pad, 0) - 0.5)
    else:
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
    res = scene.meta.get("resolution")
    if res:
        from matplotlib.ticker import MaxNLocator

        x0, y0 = (float(v) for v in scene.meta.get("origin", (0.0, 0.0))[:2])
        (ca, cb), (ra, rb) = ax.get_xlim(), ax.get_ylim()        # the view, in metres
        xa, xb = x0 + (ca + 0.5) * res, x0 + (cb + 0.5) * res
        ya, yb = y0 + (h - 0.5 - ra) * res, y0 + (h - 0.5 - rb) * res
        xs = [x for x in MaxNLocator(6).tick_values(xa, xb) if xa <= x <= xb]
        ys = [y for y in MaxNLocator(6).tick_values(ya, yb) if ya <= y <= yb]
        ax.set_xticks([(x - x0) / res - 0.5 for x in xs], [f"{x:g}" for x in xs])
        ax.set_yticks([h - 0.5 - (y - y0) / res for y in ys], [f"{y:g}" for y in ys])
        ax.set_xlim(ca, cb)
        ax.set_ylim(ra, rb)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    else:
        ax.set_xlabel("col")
        ax.set_ylabel("row")


def _open_part(scene):
    """The cells a figure frames: those joined to the goal, or every open one without a
    goal (a ROS map's few stray free pixels far out in its unknown area left out)."""
    from .scene.regions import goal_connected, label_regions

    if (scene.kind == GOAL).any():
        return goal_connected(scene, label_regions(scene)) | (scene.kind == GOAL)
    return scene.kind != WALL


def _decorate(ax, scene, paths=(), statuses=()):
    original = scene.meta.get("walls")                 # a body's scene: the walls it grew from
    if original is not None:
        original = np.asarray(original, dtype=bool)
        margin = (scene.kind == WALL) & ~original
        if margin.any():
            ax.imshow(np.ma.masked_where(~margin, np.ones(scene.shape)), cmap="Greys", vmin=0,
                      vmax=3.0, interpolation="nearest")
            r = float(scene.meta.get("radius", 0.0))
            ax.plot([], [], "s", color="0.7", label=f"body margin (r {_length_text(scene, r)})")
    solid = scene.kind == WALL if original is None else original
    walls = np.ma.masked_where(~solid, np.ones(scene.shape))
    ax.imshow(walls, cmap="Greys", vmin=0, vmax=1.2, interpolation="nearest")
    gr, gc = np.nonzero(scene.kind == GOAL)
    if gr.size:
        ax.plot(gc, gr, "s", color="lime", markersize=5, markeredgecolor="k", label="goal")
    labelled = set()           # a legend entry a path (its start and status), or a status
    each = len(paths) <= LEGEND_PATHS
    for k, p in enumerate(paths):
        p = np.asarray(p)
        col = PATH_COLOURS[k % len(PATH_COLOURS)]
        status = statuses[k] if k < len(statuses) else None
        if each:
            label = f"from ({p[0, 0]:g}, {p[0, 1]:g})" + (f": {status}" if status else "")
        else:
            label = status if status not in labelled else None
        labelled.add(status)
        ax.plot(p[:, 1], p[:, 0], "-", color=col, linewidth=1.2, label=label)
        if status not in (None, "reached"):              # where it stopped, or nothing is seen
            ax.plot(p[-1, 1], p[-1, 0], "X", color=col, markersize=9, markeredgecolor="k")
    for r, c in scene.starts:
        ax.plot(c, r, "o", color="yellow", markersize=6, markeredgecolor="k")
    _axes(ax, scene)


def _length_text(scene, cells):
    """``cells`` as a user reads it: metres on a ROS map, cells elsewhere."""
    res = scene.resolution
    return f"{cells * res:.3g} m" if res else f"{cells:g} cells"


def _bodies(ax, scene, points):
    """A body's outline, ``meta["radius"]`` round, at each of ``points`` (row, col)."""
    from matplotlib.patches import Circle

    r = float(scene.meta.get("radius", 0.0))
    for y, x in points if r > 0 else ():
        ax.add_patch(Circle((x, y), r, fill=False, edgecolor="k", linewidth=0.8))


def _colour_bar(fig, ax, im, scene, label):
    """The field's colour bar: beside a map, below a wide one (:data:`WIDE`), so that the
    map keeps its size."""
    h, w = scene.shape
    if w > WIDE * h:
        fig.colorbar(im, ax=ax, orientation="horizontal", fraction=0.08, pad=0.18, aspect=40,
                     label=label)
    else:
        fig.colorbar(im, ax=ax, shrink=0.8, label=label)


def _title(ax, text, width=60):
    """A title wrapped to ``width`` characters a line, so that a long one is not cut."""
    import textwrap

    ax.set_title("\n".join(textwrap.wrap(text, width)) or text, fontsize=10)


def save_scene_picture(scene, dest):
    """The grid: walls, goal, starts, with row and column axes."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 5 * scene.shape[0] / max(scene.shape[1], 1) + 0.3))
    _decorate(ax, scene)
    ax.set_title(f"{scene.name}: {scene.shape[0]}x{scene.shape[1]}")
    return _save(fig, dest)


def save_field_figure(scene, u, dest, paths=(), statuses=(), title=None, representation=None):
    """Fig. 3(a)-(c): the field as ``log10(1 - u)`` with walls, goal, starts and paths (an
    X where a walk stopped short); the colours span the cells float64 resolves, the cells
    where it keeps nothing of ``1 - u`` are shown flat, in light grey, and those no path
    joins to the goal (``unreachable``) in a darker grey.  ``u`` is a
    SolveResult or an array in ``representation``."""
    plt = _plt()
    from matplotlib.patches import Patch

    from .scene.regions import goal_connected, label_regions

    values, flat = readable(u, scene, representation)
    joined = goal_connected(scene, label_regions(scene))
    lost, cut = flat & joined, flat & ~joined      # 1 - u underflowed; no path to the goal
    fig, ax = plt.subplots(figsize=(6, 6 * scene.shape[0] / max(scene.shape[1], 1)))
    for mask, grey in ((lost, 1.0), (cut, 2.0)):
        if mask.any():
            ax.imshow(np.ma.masked_where(~mask, np.full(scene.shape, grey)), cmap="Greys",
                      vmin=0, vmax=4, interpolation="nearest")
    if np.isfinite(values).any():
        im = ax.imshow(values, cmap="viridis", interpolation="nearest")
        _colour_bar(fig, ax, im, scene, "log10(1 - u)")
    _decorate(ax, scene, paths, statuses)
    handles, labels = ax.get_legend_handles_labels()
    if lost.any():
        handles.append(Patch(color="0.85", label=f"flat: 1 - u lost ({100 * lost.mean():.0f} %)"))
    if cut.any():
        handles.append(Patch(color="0.65", label=f"unreachable ({100 * cut.mean():.0f} %)"))
    if statuses or flat.any():
        ax.legend(handles=handles, loc="lower right", fontsize=7)
    _title(ax, title or scene.name)
    return _save(fig, dest)


def save_curves_figure(scene, u, dest, walks, curves, taut=None, title=None,
                       representation=None):
    """Continuous paths over the field: each start's grid walk (dashed, through its cell
    centres), its streamline (solid) and, given, the streamline pulled taut (dotted), one
    colour per start; walls and goal as in Fig. 3.  ``curves`` and ``taut`` in (row, col)
    cell units."""
    plt = _plt()
    values, _ = readable(u, scene, representation)
    from matplotlib.lines import Line2D

    h, w = scene.shape
    fig, ax = plt.subplots(figsize=(7, 7 * h / max(w, 1) + (1.6 if w > WIDE * h else 0.6)))
    if np.isfinite(values).any():
        im = ax.imshow(values, cmap="viridis", interpolation="nearest", alpha=0.85)
        _colour_bar(fig, ax, im, scene, "log10(1 - u)")
    _decorate(ax, scene)
    kinds = [("grid walk", walks, "--", 0.9), ("streamline", curves, "-", 1.4)]
    if taut is not None:
        kinds.append(("taut", taut, ":", 1.6))
    for label, lines, style, width in kinds:
        for k, p in enumerate(lines):
            p = np.asarray(p, dtype=np.float64)
            ax.plot(p[:, 1], p[:, 0], style, color=PATH_COLOURS[k % len(PATH_COLOURS)],
                    linewidth=width)
    for p in walks:
        ax.plot(p[0][1], p[0][0], "o", color="yellow", markersize=5, markeredgecolor="k")
    _bodies(ax, scene, [np.asarray(p, dtype=np.float64)[0] for p in walks])
    handles = [Line2D([], [], linestyle=style, color="k", linewidth=width, label=label)
               for label, _, style, width in kinds]        # the styles, in no start's colour
    handles += [Line2D([], [], marker="o", linestyle="", color="yellow", markeredgecolor="k",
                       label="start")]
    handles += [h for h in ax.get_legend_handles_labels()[0]]          # the goal
    if w > WIDE * h:                                   # the colour bar below: the legend beside
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                  title="one colour a start", title_fontsize=7)
    else:                                              # the colour bar beside: the legend below
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=7,
                  ncol=4, title="one colour a start", title_fontsize=7)
    _title(ax, title or f"{scene.name}: grid walks and continuous curves")
    return _save(fig, dest)


def save_surface(scene, u, dest, paths=(), title=None, representation=None):
    """Fig. 3(d): the field as a 3-D surface with the paths on it: the temperature with the
    walls raised, or ``log10(1 - u)`` (complement, log field) with the walls lowered."""
    plt = _plt()
    h, w = scene.shape
    values, rep = field_values(u, representation)
    if rep == "temperature":
        z, label, what = values.copy(), "u", "temperature surface, walls raised"
        z[scene.kind == WALL] = 1.05
    else:
        z, label, what = readable(u, scene, representation)[0], "log10(1 - u)", \
            "log10(1 - u) surface, walls lowered"
        low = np.nanmin(z) if np.isfinite(z).any() else 0.0
        z = np.where(np.isnan(z), low - 0.05 * max(1.0, -low), z)
    step = max(1, max(h, w) // 128)
    rr, cc = np.mgrid[0:h:step, 0:w:step]
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d", computed_zorder=False)   # the paths over the surface
    ax.plot_surface(cc, rr, z[::step, ::step], cmap="viridis", linewidth=0, antialiased=False,
                    alpha=0.6, zorder=1)
    lift = 0.02 * (np.nanmax(z) - np.nanmin(z) or 1.0)
    for k, p in enumerate(paths):
        p = np.asarray(p)
        col = PATH_COLOURS[k % len(PATH_COLOURS)]
        zp = z[p[:, 0], p[:, 1]] + lift
        ax.plot(p[:, 1], p[:, 0], zp, color=col, linewidth=2.5, zorder=3)
        ax.plot(p[:1, 1], p[:1, 0], zp[:1], "o", color="yellow", markeredgecolor="k",
                markersize=6, zorder=4)
    ax.set_xlabel("col")
    ax.set_ylabel("row")
    ax.set_zlabel(label)
    ax.invert_yaxis()
    paths_note = f", {len(paths)} paths" if len(paths) else ""
    ax.set_title(title or f"{scene.name}: {what}{paths_note}")
    return _save(fig, dest)


def _finish_chart(fig, ax, dest, xlabel, ylabel, title, legend=True, grid="major"):
    """Labels, grid, legend and title of a line chart; writes it to ``dest``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which=grid, alpha=0.3)
    if legend:
        ax.legend()
    ax.set_title(title)
    return _save(fig, dest)


def save_convergence(histories, dest, title="Convergence"):
    """Max change per iteration (log scale), one line per method: ``{label: history}``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, h in histories.items():
        ax.loglog(np.arange(1, len(h) + 1), h, label=label)     # log x: Gauss-Seidel runs
    return _finish_chart(fig, ax, dest, "iteration", "max |u(k) - u(k-1)|", title, grid="both")


def save_iterations_vs_size(rows, dest, title="Fig. 2: iterations against size"):
    """Fig. 2: ``rows`` of ``{"method", "size", "iterations"}`` (and ``seconds``), one line
    per method: iterations, and beside them seconds, since an iteration of multigrid costs
    what dozens of SOR sweeps do."""
    plt = _plt()
    timed = any(r.get("seconds") is not None for r in rows)
    fig, axes = plt.subplots(1, 2 if timed else 1, figsize=(11 if timed else 6, 4))
    axes = np.atleast_1d(axes)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for ax, key in zip(axes, ("iterations", "seconds")):
        for m in methods:
            pts = sorted((r["size"], r[key]) for r in rows
                         if r["method"] == m and r.get(key) is not None)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=m)
        ax.set_yscale("log")
        ax.set_xlabel("size (cells per side)")
        ax.set_ylabel(key)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend()
    axes[0].set_title(title)
    return _save(fig, dest)


def _group(r):
    return (r["arch"], r["scene"], r["size"], str(r["goal"]), r["representation"])


def _method_name(r):
    return r["method"] + ("" if r["omega"] is None else f" {r['omega']}")


def _input_name(r):
    size = f" {r['size']}" if r.get("size") else ""
    return f"{r['scene']}{size} {r['arch']} {r['representation']}"


def save_seconds_by_method(rows, dest, title="seconds per method"):
    """Bars of each row's seconds, one group per input, goal and representation, one slot
    per method and omega: the solve and, beside it where there is one, the set-up (hatched;
    the direct method's factorisation, multigrid's hierarchy), on a log scale with room
    above the tallest; a row that failed, was skipped or could not run is named in its
    slot instead of a bar.  ``rows`` of :mod:`lbbc_taichi.bench`."""
    plt = _plt()
    groups = list(dict.fromkeys(_group(r) for r in rows))
    fig, axes = plt.subplots(len(groups), 1, figsize=(8, 2.8 * max(len(groups), 1)),
                             squeeze=False)
    ok = [r for r in rows if r.get("status") == "ok" and r.get("seconds") is not None]
    top = max((r["seconds"] for r in ok), default=1.0)
    low = min((min(r["seconds"] - (r.get("setup_seconds") or 0.0), r.get("setup_seconds")
                   or r["seconds"]) for r in ok), default=1e-3)
    for ax, g in zip(axes[:, 0], groups):
        mine = [r for r in rows if _group(r) == g]
        names = [_method_name(r) for r in mine]
        x = np.arange(len(mine))
        for k, r in enumerate(mine):
            if r.get("status") == "ok" and r.get("seconds") is not None:
                setup = r.get("setup_seconds") or 0.0
                ax.bar(k - 0.2 if setup > 0 else k, r["seconds"] - setup, width=0.4,
                       color="tab:blue",
                       label="solve" if "solve" not in ax.get_legend_handles_labels()[1] else None)
                if setup > 0:
                    ax.bar(k + 0.2, setup, width=0.4, color="tab:orange", hatch="//",
                           label="set-up" if "set-up" not in ax.get_legend_handles_labels()[1]
                           else None)
            else:
                what = str(r.get("status", "?")).split(":")[0]
                ax.text(k, np.sqrt(max(low, 1e-6) * top), what, ha="center", va="center",
                        rotation=90, fontsize=7, color="tab:red")
        ax.set_xticks(x, names, rotation=30, ha="right", fontsize=7)
        ax.set_yscale("log")
        ax.set_ylim(max(low, 1e-6) / 2, top * 3)        # the tallest bar whole, room above
        ax.set_ylabel("seconds")
        arch, scene, size, goal, rep = g
        ax.set_title(f"{scene}{f' {size}' if size else ''} goal {goal}: {rep} on {arch}",
                     fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, dest)


#: Line styles, one a map and size in :func:`save_residual_vs_seconds`.
LINE_STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)), (0, (8, 3)))


def save_residual_vs_seconds(rows, dest, title="convergence against time"):
    """Each checked iterative row's measure (``history``: its criterion per iteration) over
    its seconds, so that methods whose iterations cost differently compare: one colour a
    method (and omega), one line style a map, size, arch and representation, each told
    apart in its own legend."""
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(8, 5))
    drawn = [r for r in rows if r.get("status") == "ok" and r.get("history")
             and r.get("seconds")]
    methods = list(dict.fromkeys(_method_name(r) for r in drawn))
    inputs = list(dict.fromkeys(_input_name(r) for r in drawn))
    cmap = plt.get_cmap("tab10" if len(methods) <= 10 else "tab20")
    for r in drawn:
        h = r["history"]
        t = np.linspace(0.0, r["seconds"] - (r.get("setup_seconds") or 0.0), len(h) + 1)[1:]
        m, i = methods.index(_method_name(r)), inputs.index(_input_name(r))
        ax.plot(t, h, color=cmap(m % cmap.N), linestyle=LINE_STYLES[i % len(LINE_STYLES)],
                linewidth=1.2)
    ax.set_yscale("log")
    ax.set_xscale("log")
    if drawn:
        first = ax.legend(handles=[Line2D([], [], color=cmap(k % cmap.N), label=m)
                                   for k, m in enumerate(methods)],
                          fontsize=7, title="method", title_fontsize=7, loc="upper right")
        ax.add_artist(first)
        ax.legend(handles=[Line2D([], [], color="k", linestyle=LINE_STYLES[k % len(LINE_STYLES)],
                                  label=n) for k, n in enumerate(inputs)],
                  fontsize=7, title="map", title_fontsize=7, loc="lower left")
    return _finish_chart(fig, ax, dest, "seconds", "change (the method's criterion)", title,
                         legend=False)


def save_scan(scan, dest, title="iterations against omega"):
    """``{omega: iterations}`` from an omega scan."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    pts = sorted((w, n) for w, n in scan.items() if n is not None)
    ax.plot([p[0] for p in pts], [p[1] for p in pts], ".-")
    return _finish_chart(fig, ax, dest, "omega", "iterations", title, legend=False)


def save_animation(scene, u, paths, dest, frames=60, fps=15, representation=None, goals=(),
                   timeline=None):
    """An animated GIF of many agents moving along their paths (Pillow writer), over the
    field ``u`` (or the bare map when ``u`` is None): one frame a step up to ``frames``
    steps, beyond that ``frames`` steps spread over the run.  ``goals``: cells marked as
    goals -- one per agent (``(n, 2)``, or a function of the step giving them, NaN where an
    agent has none, for tasks that change), each agent then in its own colour with its goal
    in the same colour; ``timeline`` (``[(step, scene), ...]``, a map that changes) draws
    each map's walls from its step on, in red where they were not walls before."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    longest = max((len(p) for p in paths), default=1)
    frames = max(1, min(frames, longest))
    h, w = scene.shape
    width = 6.0                                       # the map's own aspect, cells >= 1 px
    fig, ax = plt.subplots(figsize=(width, max(2.0, width * h / max(w, 1) + 0.8)))
    cell = 72 * width * 0.8 / max(w, 1)               # points a cell spans
    size = float(np.clip(0.8 * cell, 3, 12))
    if u is not None:
        ax.imshow(readable(u, scene, representation)[0], cmap="viridis", interpolation="nearest")
    _decorate(ax, scene)
    goals_at = goals if callable(goals) else (lambda t, g=np.asarray(goals, float): g)
    own = callable(goals) or (len(goals) and len(goals) == len(paths))   # one goal an agent
    colours = (plt.get_cmap("hsv")(np.linspace(0, 1, len(paths), endpoint=False))
               if own else "red")
    marks = None
    if own or len(goals):
        g = goals_at(0).reshape(-1, 2)
        marks = ax.scatter(g[:, 1], g[:, 0], s=(1.1 * size) ** 2, marker="s",
                           c=colours if own else "lime", alpha=0.6, edgecolors="none",
                           label="goal" + (" (its robot's colour)" if own else ""))
    dots = ax.scatter(np.zeros(len(paths)), np.zeros(len(paths)), s=size ** 2, marker="o",
                      c=colours, edgecolors="k", linewidths=0.3, label="robot", zorder=3)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ticks = np.linspace(0, longest - 1, frames).round().astype(int)
    changed = None
    if timeline:
        base = scene.kind == WALL
        changed = ax.imshow(np.zeros(scene.shape), cmap="Reds", vmin=0, vmax=1,
                            interpolation="nearest", alpha=0.0)

    def draw(k):
        t = ticks[k]
        if changed is not None:
            now = [s for step, s in timeline if step <= t][-1]
            extra = (now.kind == WALL) & ~base
            changed.set_data(extra.astype(float))
            changed.set_alpha(np.where(extra, 0.9, 0.0))
        pos = np.array([p[min(t, len(p) - 1)] for p in paths]) if paths else np.zeros((0, 2))
        dots.set_offsets(pos[:, ::-1])
        if callable(goals):
            marks.set_offsets(goals_at(t).reshape(-1, 2)[:, ::-1])
        every = "" if frames == longest else f" (every {(longest - 1) / max(frames - 1, 1):.3g})"
        ax.set_title(f"{scene.name}: {len(paths)} agents, step {t}{every}")
        return (dots,)

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    with atomic_path(dest) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return dest


def save_ratios(groups, dest, title="length / optimal length"):
    """Box plots of path-length ratios, ``{label: ratios}`` (one box per map and case)."""
    plt = _plt()
    labels = [k for k, v in groups.items() if len(v)]
    fig, ax = plt.subplots(figsize=(max(4, 1.2 * len(labels) + 2), 4))
    if labels:
        ax.boxplot([groups[k] for k in labels], showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    return _finish_chart(fig, ax, dest, "map, controller", "length / optimal", title, legend=False)
