"""A scene file's tables read and checked: the :class:`Reader` of keys, numbers and cells,
and the shape table that the file's ``[[shapes]]`` and ``[[events]]`` and
:meth:`.SceneBuilder.event` share."""

import math

from ..errors import LbbcError

SHAPE_KEYS = {
    "rectangle": {"from", "to"},
    "segment": {"from", "to", "thickness"},
    "circle": {"center", "radius"},
    "polygon": {"points"},
}
REQUIRED = {"rectangle": {"from", "to"}, "segment": {"from", "to"},
            "circle": {"center", "radius"}, "polygon": {"points"}}


class Reader:
    """Fails in one line naming the file, the key and what was expected."""

    def __init__(self, path):
        self.path = str(path)

    def fail(self, key, expected):
        raise LbbcError(f"{self.path}: {key}: {expected}")

    def keys(self, table, allowed, key_prefix=""):
        for k in table:
            if k not in allowed:
                self.fail(f"{key_prefix}{k}", f"unknown key; expected one of {', '.join(sorted(allowed))}")

    def number(self, value, key, positive=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, f"expected a number, got {value!r}")
        if positive and value <= 0:
            self.fail(key, f"expected a positive number, got {value!r}")
        return float(value)

    def integer(self, value, key, low):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            self.fail(key, f"expected an integer >= {low}, got {value!r}")
        return value

    def cell(self, value, key, size):
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            self.fail(key, f"expected [row, col], got {value!r}")
        r, c = value
        if not (0 <= r < size[0] and 0 <= c < size[1]):
            self.fail(key, f"[{r}, {c}] is outside the {size[0]}x{size[1]} grid; "
                           f"expected 0 <= row < {size[0]}, 0 <= col < {size[1]}")
        return (r, c)

    def size(self, value):
        if isinstance(value, int) and not isinstance(value, bool):
            value = [value, value]
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, int) or v < 4 for v in value)):
            self.fail("size", f"expected an integer >= 4 or [rows, cols], got {value!r}")
        return tuple(value)


def read_shape(rd, s, key, size, roles=True):
    """``(kind, args, role)`` of a shape table, every key checked."""
    if not isinstance(s, dict):
        rd.fail(key, "expected a table with a type")
    kind = s.get("type")
    if kind not in SHAPE_KEYS:
        rd.fail(f"{key}.type", f"expected one of {', '.join(SHAPE_KEYS)}, got {kind!r}")
    rd.keys(s, SHAPE_KEYS[kind] | {"type"} | ({"role"} if roles else set()), f"{key}.")
    for k in sorted(REQUIRED[kind] - set(s)):
        rd.fail(f"{key}.{k}", f"missing; a {kind} needs {', '.join(sorted(REQUIRED[kind]))}")
    role = s.get("role", "wall" if kind == "segment" else "obstacle")
    if role not in ("wall", "obstacle"):
        rd.fail(f"{key}.role", f"expected 'wall' or 'obstacle', got {role!r}")
    if kind == "rectangle":
        args = (rd.cell(s["from"], f"{key}.from", size), rd.cell(s["to"], f"{key}.to", size))
    elif kind == "segment":
        args = (rd.cell(s["from"], f"{key}.from", size), rd.cell(s["to"], f"{key}.to", size),
                rd.number(s.get("thickness", 1), f"{key}.thickness", positive=True))
    elif kind == "circle":
        args = (rd.cell(s["center"], f"{key}.center", size),
                rd.number(s["radius"], f"{key}.radius", positive=True))
    else:
        pts = s["points"]
        if not isinstance(pts, list) or len(pts) < 3:
            rd.fail(f"{key}.points", "expected at least 3 [row, col] points")
        args = ([rd.cell(p, f"{key}.points[{j}]", size) for j, p in enumerate(pts)],)
    return kind, args, role
