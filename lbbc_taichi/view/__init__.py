"""``lbbc view``: one self-contained HTML page for a field, a plan, a team or a lifelong run.

The page needs no server and no network: its script, style and data are inlined.  The data
is one JSON object (:func:`page_data`) whose large arrays -- the map's cell kinds, the field,
the robots' steps -- are zlib-compressed and base64-coded, and that the page inflates with
the browser's own ``DecompressionStream``.

Reading an input (:func:`read_input`) is strict: a file that is not one of the four kinds,
a truncated one, or a plan of another map is one :class:`LbbcError` line, and no page is
written.
"""

import base64
import json
import zlib
from importlib.resources import files
from pathlib import Path

import numpy as np

from ..errors import LbbcError
from ..files import json_text, write_text
from ..scene.model import FREE, GOAL, WALL

#: What ``lbbc view`` reads, for its error lines.
EXPECTED = ("expected a saved field (.npz), a 'plan --json', 'team --json' or 'lifelong --json' "
            "output, a 'run' folder, or a MAPF result file with its map")
#: The robots' steps in outputs and pages: step 0 absolute, then each step's change.
STEPS_ENCODING = "zlib-int16-delta"
#: Cell kinds on the page: the scene's three, and the body's margin (grown walls).
MARGIN = 3
#: The colour map of the field's heat map (matplotlib's), as 256 colours on the page.
COLOUR_MAP = "viridis"


def encode_steps(paths):
    """``{"encoding", "shape", "data"}`` of ``(T+1, n, 2)`` integer cells: int16 little-endian,
    step 0 as it is and every later step as its change from the one before (mostly 0 and
    +-1, which zlib packs tightly), compressed and base64-coded (:func:`decode_steps`)."""
    a = np.asarray(paths, dtype=np.int64)
    if a.ndim != 3 or a.shape[2] != 2:
        raise LbbcError(f"paths: expected (T+1, n, 2) cells, got shape {a.shape}")
    if a.size and (a.min() < 0 or a.max() > np.iinfo(np.int16).max):
        raise LbbcError("paths: cells beyond int16's 32,767; expected a map under 32,768 cells "
                        "a side")
    delta = np.diff(a, axis=0, prepend=np.zeros((1,) + a.shape[1:], dtype=np.int64))
    data = zlib.compress(delta.astype("<i2").tobytes(), 9)
    return {"encoding": STEPS_ENCODING, "shape": list(a.shape),
            "data": base64.b64encode(data).decode("ascii")}


def decode_steps(obj, source="paths"):
    """The ``(T+1, n, 2)`` int64 cells of :func:`encode_steps`' dict; one line naming
    ``source`` for anything else."""
    try:
        if obj.get("encoding") != STEPS_ENCODING:
            raise ValueError(f"encoding {obj.get('encoding')!r}, not {STEPS_ENCODING!r}")
        shape = tuple(int(v) for v in obj["shape"])
        if len(shape) != 3 or shape[2] != 2 or min(shape) < 0:
            raise ValueError(f"shape {list(shape)}")
        raw = zlib.decompress(base64.b64decode(obj["data"], validate=True))
        delta = np.frombuffer(raw, dtype="<i2").astype(np.int64).reshape(shape)
    except (AttributeError, KeyError, TypeError, ValueError, zlib.error) as e:
        raise LbbcError(f"{source}: not the robots' steps ({str(e)[:80]}); expected "
                        f"{{'encoding': {STEPS_ENCODING!r}, 'shape': [T+1, n, 2], 'data': "
                        "base64}") from None
    return np.cumsum(delta, axis=0)


def _packed(array, dtype):
    return base64.b64encode(zlib.compress(np.ascontiguousarray(array, dtype=dtype).tobytes(),
                                          6)).decode("ascii")


def _frame(meta):
    """The page's ``frame`` of a map with metres (a ROS map's resolution and origin)."""
    if meta.get("resolution") and meta.get("origin") is not None:
        return {"resolution": float(meta["resolution"]),
                "origin": [float(v) for v in meta["origin"]]}
    return None


def _cells(kind, walls=None):
    """The page's cell kinds: ``kind``, with the cells a body's margin made wall apart."""
    out = np.asarray(kind, dtype=np.uint8).copy()
    if walls is not None:
        walls = np.asarray(walls, dtype=bool)
        if walls.shape == out.shape:
            out[(out == WALL) & ~walls] = MARGIN
    return out


def log_w(u, representation):
    """``log w = log(1 - u)`` of a field in any representation (NaN where float64 keeps
    nothing of it: ``1 - u`` is 0)."""
    u = np.asarray(u, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        if representation == "log":
            out = u.copy()
        elif representation == "complement":
            out = np.log(u)
        else:
            out = np.log1p(-u)
    out[~np.isfinite(out)] = np.nan
    return out


def _field(u, kind, representation):
    """The page's heat map: ``log w`` on the open cells as float32 (NaN elsewhere)."""
    from matplotlib import colormaps

    v = log_w(u, representation)
    v[(kind != FREE) & (kind != GOAL)] = np.nan
    shown = v[np.isfinite(v)]
    lut = (colormaps[COLOUR_MAP](np.linspace(0.0, 1.0, 256))[:, :3] * 255).round().astype(np.uint8)
    return {"data": _packed(v, "<f4"), "label": "log w = log(1 - u)",
            "representation": representation,
            "min": float(shown.min()) if len(shown) else 0.0,
            "max": float(shown.max()) if len(shown) else 0.0,
            "colours": lut.tobytes().hex()}


def _waits(paths, until):
    """Per robot, the steps it stood still before ``until[i]`` (every step where negative)."""
    still = (np.diff(paths, axis=0) == 0).all(axis=2)             # (T, n)
    t = np.arange(still.shape[0])[:, None]
    limit = np.where(np.asarray(until) < 0, still.shape[0], until)[None, :]
    return (still & (t < limit)).sum(axis=0)


def _fleet(paths, goals, table):
    """The page's robots: their steps, their goals over time (per robot ``[t0, t1, row,
    col]``, the goal held from step t0 until t1, -1 for the end) and their table."""
    paths = np.asarray(paths, dtype=np.int64)
    return {"n": int(paths.shape[1]), "steps": int(paths.shape[0] - 1),
            "paths": encode_steps(paths), "goals": goals, "table": table}


def page_data(kind, name, cells, frame=None, field=None, layers=(), fleet=None, tasks=None,
              title="", source=""):
    """The page's one JSON object (what ``window.lbbc`` is built from)."""
    h, w = cells.shape
    return {"version": 1, "kind": kind, "name": name, "title": title or name, "source": source,
            "shape": [int(h), int(w)], "frame": frame, "cells": _packed(cells, np.uint8),
            "field": field, "layers": list(layers), "fleet": fleet, "tasks": tasks}


def page_html(data):
    """The self-contained page: the template with its style, script and data inlined."""
    here = files(__name__)
    html = here.joinpath("page.html").read_text()
    payload = json_text(data, indent=None).replace("</", "<\\/")
    parts = {"/*LBBC_CSS*/": here.joinpath("page.css").read_text(),
             "/*LBBC_DATA*/": payload,
             "/*LBBC_JS*/": here.joinpath("page.js").read_text(),
             "LBBC_TITLE": _escape(data["title"])}
    for key, value in parts.items():
        html = html.replace(key, value)
    return html


def _escape(text):
    return str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_view(source, out, map_file=None):
    """Read ``source`` (:func:`read_input`) and write its page to ``out`` (whole or not at
    all); returns the page's data."""
    data = read_input(source, map_file)
    write_text(out, page_html(data))
    return data


# -- reading the inputs -------------------------------------------------------------------

def read_input(source, map_file=None):
    """The page's data for ``source``: a saved field (``.npz``), a ``run`` folder, a
    ``plan``, ``team`` or ``lifelong`` ``--json`` output, or a MAPF result file (its map from
    ``map_file``, else the file's ``map_file=`` beside it)."""
    path = Path(source)
    if path.is_dir():
        return _run_folder(path, map_file)
    if not path.is_file():
        raise LbbcError(f"{path}: no such file or folder; {EXPECTED}")
    if path.suffix.lower() == ".npz":
        return _field_file(path, map_file)
    head = path.read_bytes()[:4096]
    if head.lstrip()[:1] in (b"{", b"["):
        return _json_file(path, map_file)
    if b"solution=" in head or b"agents=" in head:
        return _result_file(path, map_file)
    raise LbbcError(f"{path}: not a page's input; {EXPECTED}")


def _scene_of(record, map_file, source):
    """The scene an output names (``record``: its ``map`` object), or ``map_file``."""
    from ..scene import load_scene

    record = record if isinstance(record, dict) else {}
    file = map_file or record.get("file")
    if not file:
        raise LbbcError(f"{source}: map: the file names no map; expected --map MAP")
    path = Path(file)
    if not path.is_file() and not path.is_absolute() and not map_file:
        beside = Path(source).parent / path
        path = beside if beside.is_file() else path
    if not path.is_file() and not map_file:
        raise LbbcError(f"{source}: map: {file}: no such file (here or beside it); expected "
                        "--map MAP")
    scene = load_scene(path, size=record.get("size") if path.suffix == ".toml" else None)
    if record.get("goal") is not None:
        scene = scene.with_goal(tuple(record["goal"]))
    if record.get("radius"):
        scene = scene.with_radius(float(record["radius"]))
    shape = record.get("shape")
    if shape is not None and list(shape) != list(scene.shape):
        raise LbbcError(f"{source}: map: a plan of a {shape[0]}x{shape[1]} map, but {path} is "
                        f"{scene.shape[0]}x{scene.shape[1]}; expected its own map")
    return scene


def _field_file(path, map_file, layers=(), title=None):
    from ..fieldio import load_field

    u, meta = load_field(path)
    with np.load(path, allow_pickle=False) as z:
        kind = z["kind"]
    frame = _frame(meta.get("map") or {})
    walls = None
    if map_file:
        scene = _scene_of({"shape": list(kind.shape)}, map_file, path)
        frame = _frame(scene.meta) or frame
        walls = scene.meta.get("walls")
    rep = meta.get("representation", "temperature")
    cells = _cells(kind, walls)
    return page_data("field" if not layers else "plan", meta.get("scene") or path.stem, cells,
                     frame, _field(u, kind, rep), layers, title=title or
                     f"{meta.get('scene') or path.stem}: {meta.get('method', '')} field "
                     f"({rep})", source=str(path))


def _read_json(path):
    try:
        return json.loads(Path(path).read_text())
    except UnicodeDecodeError:
        raise LbbcError(f"{path}: not text; {EXPECTED}") from None
    except json.JSONDecodeError as e:
        why = "truncated" if e.pos >= len(e.doc.rstrip()) else f"line {e.lineno} column {e.colno}: {e.msg}"
        raise LbbcError(f"{path}: not JSON ({why}); {EXPECTED}") from None


def _json_file(path, map_file):
    data = _read_json(path)
    kind = data.get("output") if isinstance(data, dict) else None
    if kind == "team":
        return _team(path, data, map_file)
    if kind == "lifelong":
        return _lifelong(path, data, map_file)
    if kind == "plan":
        return _plan(path, data, map_file)
    if isinstance(data, dict) and kind is None and "controllers" in data and "field" in data:
        return _run_summary(path, data, map_file)
    said = f"output {kind!r}" if kind else "no 'output' key"
    raise LbbcError(f"{path}: a JSON of another kind ({said}); expected the 'plan', 'team' "
                    "or 'lifelong' --json output")


def _need(path, data, key, kind):
    if key not in data or data[key] is None:
        raise LbbcError(f"{path}: {key}: missing; expected a '{kind} --json' output that "
                        f"carries it (written by this version)")
    return data[key]


def _table(columns, rows):
    return {"columns": list(columns), "rows": rows}


def _team(path, data, map_file):
    scene = _scene_of(_need(path, data, "map", "team"), map_file, path)
    paths = decode_steps(_need(path, data, "paths", "team"), f"{path}: paths")
    robots = _need(path, data, "robots", "team")
    return _team_page(scene, paths, [r["goal"] for r in robots],
                      [r["status"] for r in robots], [int(r["arrival"]) for r in robots],
                      str(path), data.get("summary", {}))


def team_page(scene, result, source=""):
    """The page's data of a :class:`.TeamResult` planned on ``scene`` (its paths recorded),
    as ``lbbc view`` makes from ``team --json``: for scripts, with :func:`page_html`."""
    return _team_page(scene, np.asarray(result.paths), np.asarray(result.goals).tolist(),
                      list(result.status), np.asarray(result.arrival).tolist(), source,
                      result.summary())


def _team_page(scene, paths, goals, status, arrival, source, summary):
    h, w = scene.shape
    n = paths.shape[1]
    if paths.shape[0] == 0 or len(goals) != n or paths.min(initial=0) < 0 \
            or (paths[..., 0] >= h).any() or (paths[..., 1] >= w).any():
        raise LbbcError(f"{source}: paths: {n} robots' steps of a {h}x{w} map; expected "
                        f"{len(goals)} robots inside the map")
    open_ = scene.kind[paths[..., 0], paths[..., 1]] != WALL
    if not open_.all():
        t, i = (int(v) for v in np.argwhere(~open_)[0])
        raise LbbcError(f"{source}: step {t}: robot {i} on a wall of {scene.name}; expected a "
                        "plan of this map")
    waits = _waits(paths, arrival)
    rows = [[i, status[i], int(arrival[i]), int(waits[i]), list(map(int, goals[i]))]
            for i in range(n)]
    fleet = _fleet(paths, [[[0, -1, int(g[0]), int(g[1])]] for g in goals],
                   _table(("robot", "status", "arrival", "waits", "goal"), rows))
    title = (f"{scene.name}: team of {n}, makespan {summary.get('makespan', paths.shape[0] - 1)}"
             + (f", sum of costs {summary['sum_of_costs']:.1f}" if "sum_of_costs" in summary
                else ""))
    return page_data("team", scene.name, _cells(scene.kind, scene.meta.get("walls")),
                     _frame(scene.meta), fleet=fleet, title=title, source=source)


def _result_file(path, map_file):
    from ..agents.plan_file import arrivals, check_plan, read_plan

    plan = read_plan(path)                             # read once, checked, then shown
    header, _, goals, paths, _ = plan
    scene = _scene_of({"file": header.get("map_file")}, map_file, path)
    check_plan(scene, path, map_file=scene.meta.get("source"), plan=plan)
    home, arrival = arrivals(paths, goals)
    arrival = np.where(home, arrival, -1)
    status = ["reached" if h else "not home" for h in home]
    summary = {k: header[k] for k in ("makespan",) if k in header}
    if "soc" in header:
        summary["sum_of_costs"] = float(header["soc"])
    return _team_page(scene, paths, goals.tolist(), status, arrival.tolist(), str(path), summary)


def _lifelong(path, data, map_file):
    scene = _scene_of(_need(path, data, "map", "lifelong"), map_file, path)
    paths = decode_steps(_need(path, data, "paths", "lifelong"), f"{path}: paths")
    given = _need(path, data, "given", "lifelong")
    finished = _need(path, data, "finished", "lifelong")
    n, last = paths.shape[1], paths.shape[0] - 1
    done = {}
    for t, i, _ in finished:
        done.setdefault(int(i), []).append(int(t))
    goals, count = [[] for _ in range(n)], [0] * n
    for t, i, cell in given:                          # a robot's k-th task, its k-th finish
        i = int(i)
        if not 0 <= i < n:
            raise LbbcError(f"{path}: given: robot {i}; expected 0 to {n - 1}")
        ends = done.get(i, [])
        end = ends[count[i]] if count[i] < len(ends) else -1
        goals[i].append([int(t), end, int(cell[0]), int(cell[1])])
        count[i] += 1
    tasks = [len(done.get(i, [])) for i in range(n)]
    held = np.zeros((last, n), dtype=bool)            # a task held from step t to t + 1
    for i, spans in enumerate(goals):
        for t0, t1, _, _ in spans:
            held[t0:(t1 if t1 >= 0 else last), i] = True
    waits = ((np.diff(paths, axis=0) == 0).all(axis=2) & held).sum(axis=0)
    rows = [[i, tasks[i], max(done.get(i, [-1])), int(waits[i])] for i in range(n)]
    fleet = _fleet(paths, goals, _table(("robot", "tasks done", "last arrival", "waits"), rows))
    times = sorted(int(t) for t, _, _ in finished)
    title = (f"{scene.name}: {n} robots, {last} steps, {data.get('tasks_done', len(times))} "
             "tasks done")
    return page_data("lifelong", scene.name, _cells(scene.kind, scene.meta.get("walls")),
                     _frame(scene.meta), fleet=fleet, tasks={"done": times}, title=title,
                     source=str(path))


#: The page's curves of a plan, in the order drawn: key in a plan's row, name, colour.
CURVES = (("path", "grid walk", "#ff7f0e"), ("streamline", "streamline", "#1f77b4"),
          ("curve", "curve", "#d62728"))


def _plan(path, data, map_file):
    from ..solvers import solve

    record = _need(path, data, "map", "plan")
    scene = _scene_of(record, map_file, path)
    rows = _need(path, data, "agents", "plan")
    layers = _layers(rows, "taut curve" if data.get("shorten") else "streamline")
    rep = data.get("representation") or "log"
    field = record.get("field")
    if field:
        from ..fieldio import load_field

        u, _ = load_field(field if Path(field).is_file() else Path(path).parent / field, scene)
    else:
        u = solve(scene, representation=rep).u
    return _plan_page(scene, u, rep, layers, rows, str(path),
                      f"{scene.name}: {data.get('controller', 'plan')}, "
                      f"{data.get('reached', '?')}/{len(rows)} reached")


#: A plan's curves drawn for this many robots at most (the rest move as dots).
LAYER_ROBOTS = 200


def _layers(rows, curve_name):
    """The page's curves of a plan's rows: each kind every row has, for the first
    :data:`LAYER_ROBOTS` robots, with every robot's length."""
    layers = []
    for key, name, colour in CURVES:
        if rows and all(key in r for r in rows):
            layers.append({"name": curve_name if key == "curve" else name, "colour": colour,
                           "robots": [r[key] for r in rows[:LAYER_ROBOTS]],
                           "lengths": [_length(r[key]) for r in rows]})
    return layers


def _length(points):
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


def _plan_page(scene, u, rep, layers, rows, source, title):
    kind = scene.kind
    data = page_data("plan", scene.name, _cells(kind, scene.meta.get("walls")),
                     _frame(scene.meta), _field(u, kind, rep), layers, title=title,
                     source=source)
    data["fleet"] = _walk_fleet(rows, scene.goal)
    return data


def _walk_fleet(rows, goal):
    """The page's robots of a plan: each along its grid walk, standing at its end once
    there (None where the rows carry no walks)."""
    walks = [np.asarray(r["path"], dtype=np.int64).reshape(-1, 2) for r in rows if "path" in r]
    if not walks or len(walks) != len(rows):
        return None
    steps = max(len(p) for p in walks)
    paths = np.stack([np.concatenate([p, np.repeat(p[-1:], steps - len(p), axis=0)])
                      for p in walks], axis=1)
    metres = all("length_m" in r for r in rows)       # a ROS map: metres, as its rows
    table = _table(("robot", "status", "steps", "length (m)" if metres else "length"),
                   [[i, r["status"], int(r["steps"]),
                     round(float(r["length_m" if metres else "length"]), 3)]
                    for i, r in enumerate(rows)])
    goal = [int(v) for v in goal] if goal is not None else [-1, -1]
    return _fleet(paths, [[[0, -1, *goal]]] * len(rows), table)


def _run_folder(path, map_file):
    summary_file = path / "summary.json"
    if not summary_file.is_file():
        raise LbbcError(f"{path}: a folder without summary.json; expected an 'lbbc run' folder")
    return _run_summary(summary_file, _read_json(summary_file), map_file)


def _run_summary(summary_file, summary, map_file):
    """The page of an ``lbbc run`` (its ``summary.json``): the field, LBBC's walks and,
    with ``--smooth``, the streamlines and taut curves."""
    if not isinstance(summary, dict) or "field" not in summary or "controllers" not in summary:
        raise LbbcError(f"{summary_file}: not a run's summary (no 'field' or 'controllers'); "
                        "expected an 'lbbc run' folder")
    rows = [dict(r) for r in summary["controllers"].get("lbbc", {}).get("agents", [])]
    for row, c in zip(rows, summary.get("curves") or ()):
        row |= {k: c[j] for j, k in (("streamline", "streamline"), ("taut", "curve")) if j in c}
    field = Path(summary_file).parent / str(summary["field"])
    data = _field_file(field, map_file, _layers(rows, "taut curve"),
                       title=f"{summary.get('scene', field.stem)}: lbbc run")
    data["fleet"] = _walk_fleet(rows, summary.get("goal"))
    return data
