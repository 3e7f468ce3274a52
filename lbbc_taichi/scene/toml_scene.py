"""Scene files: declarative TOML read into a :class:`SceneBuilder`.

Format (every key checked; unknown keys are errors)::

    name = "fig3a"                  # optional, defaults to the file's stem
    description = "what it shows"   # optional
    size = 128                      # or [rows, cols]: the grid the coordinates refer to
    outer_wall = 1                  # border thickness in cells (0: none); default 1
    goal = [100, 64]                # [row, col], optional
    goal_size = 1                   # odd side of a square goal (cells, at every size)
    starts = [[10, 10], [10, 64]]   # optional

    [temperatures]                  # optional; these are the defaults
    wall = 1.0
    obstacle = 1.0
    goal = 0.0
    outside = 1.0                   # beyond the grid; defaults to wall

    [[shapes]]
    type = "rectangle"              # from = [r, c], to = [r, c] (both included)
    type = "segment"                # from, to, thickness (cells, default 1)
    type = "circle"                 # center = [r, c], radius
    type = "polygon"                # points = [[r, c], ...] (at least 3)
    role = "wall"                   # or "obstacle" (default: wall for segments)

    [[events]]                      # optional: the map changes while robots move
    step = 40                       # after this many steps (an integer >= 1)
    action = "block"                # or "free"
    cells = [[62, 24], [62, 25]]    # cells, and/or one shape (as in [[shapes]], no role):
    shape = { type = "rectangle", from = [62, 21], to = [65, 28] }
"""

import tomllib

from ..errors import LbbcError
from .builder import SceneBuilder
from .tables import Reader, read_shape

TOP_KEYS = {"name", "description", "size", "outer_wall", "goal", "goal_size", "starts",
            "temperatures", "shapes", "events"}
EVENT_KEYS = {"step", "action", "cells", "shape"}
ACTIONS = ("block", "free")
TEMP_KEYS = {"wall", "obstacle", "goal", "outside"}


def read_scene_file(path):
    """Parse a TOML scene file into a :class:`SceneBuilder` (nothing drawn yet)."""
    rd = Reader(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise LbbcError(f"{path}: cannot read the file ({e.strerror}); expected a readable TOML scene") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise LbbcError(f"{path}: not valid TOML ({e})") from None
    rd.keys(data, TOP_KEYS)
    if "size" not in data:
        rd.fail("size", "missing; expected the grid size, e.g. size = 128")
    size = rd.size(data["size"])
    name = data.get("name", _stem(path))
    if not isinstance(name, str):
        rd.fail("name", f"expected a string, got {name!r}")
    if not isinstance(data.get("description", ""), str):
        rd.fail("description", "expected a string")
    temps = data.get("temperatures", {})
    if not isinstance(temps, dict):
        rd.fail("temperatures", "expected a table")
    rd.keys(temps, TEMP_KEYS, "temperatures.")
    t = {k: rd.number(v, f"temperatures.{k}") for k, v in temps.items()}
    b = SceneBuilder(size, name=name, wall=t.get("wall", 1.0), obstacle=t.get("obstacle", 1.0),
                     goal_value=t.get("goal", 0.0), outside=t.get("outside"), source=path)
    b.outer_wall(rd.integer(data.get("outer_wall", 1), "outer_wall", 0))
    shapes = data.get("shapes", [])
    if not isinstance(shapes, list):
        rd.fail("shapes", "expected an array of tables ([[shapes]])")
    for i, s in enumerate(shapes):
        _add_shape(rd, b, s, f"shapes[{i}]", size)
    goal_size = rd.integer(data.get("goal_size", 1), "goal_size", 1)
    if goal_size % 2 == 0:
        rd.fail("goal_size", f"expected an odd integer, got {goal_size}")
    if "goal" in data:
        b.goal(rd.cell(data["goal"], "goal", size), goal_size)
    elif "goal_size" in data:
        rd.fail("goal_size", "given without a goal; expected goal = [row, col] too")
    events = data.get("events", [])
    if not isinstance(events, list):
        rd.fail("events", "expected an array of tables ([[events]])")
    for i, ev in enumerate(events):
        _add_event(rd, b, ev, f"events[{i}]", size)
    starts = data.get("starts", [])
    if not isinstance(starts, list):
        rd.fail("starts", "expected a list of [row, col]")
    b.starts([rd.cell(s, f"starts[{i}]", size) for i, s in enumerate(starts)])
    return b


def _add_shape(rd, b, s, key, size):
    kind, args, role = read_shape(rd, s, key, size)
    getattr(b, kind)(*args, role=role)


def _add_event(rd, b, ev, key, size):
    if not isinstance(ev, dict):
        rd.fail(key, "expected a table with step, action and cells or shape")
    rd.keys(ev, EVENT_KEYS, f"{key}.")
    if "step" not in ev:
        rd.fail(f"{key}.step", "missing; expected the step it happens after (an integer >= 1)")
    step = rd.integer(ev["step"], f"{key}.step", 1)
    action = ev.get("action")
    if action not in ACTIONS:
        rd.fail(f"{key}.action", f"expected 'block' or 'free', got {action!r}")
    cells = ev.get("cells", [])
    if not isinstance(cells, list):
        rd.fail(f"{key}.cells", "expected a list of [row, col]")
    cells = [rd.cell(c, f"{key}.cells[{j}]", size) for j, c in enumerate(cells)]
    shape = read_shape(rd, ev["shape"], f"{key}.shape", size, roles=False)[:2] if "shape" in ev else None
    if not cells and shape is None:
        rd.fail(key, "no cells; expected cells = [[row, col], ...] or a shape")
    b.event(step, action, cells, shape)


def _stem(path):
    from pathlib import Path

    return Path(path).stem
