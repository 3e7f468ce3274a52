"""Map loaders: Moving AI ``.map`` / ``.scen``, ROS map_server ``.yaml``, occupancy images.

Every loader is vectorised (no per-cell Python) and raises :class:`LbbcError`
naming the file, the line or key, and what was expected.  Format notes:
``shared/maps/README.md``.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LbbcError
from .model import WALL, Scene, check_fits

PASSABLE = b".GS"
BLOCKED = b"@OTW"


def _read_bytes(path, what):
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise LbbcError(f"{path}: cannot read the file ({e.strerror}); expected {what}") from None


def _blocked_scene(blocked, path, wall=1.0, meta=None):
    kind = np.where(blocked, WALL, 0).astype(np.uint8)
    values = np.where(blocked, wall, 0.0)
    return Scene(kind, values, name=Path(path).stem, outside=wall,
                 meta={"source": str(path), **(meta or {})})


# --- Moving AI -------------------------------------------------------------

_LUT = np.full(256, 2, dtype=np.uint8)          # 0 passable, 1 blocked, 2 invalid
_LUT[np.frombuffer(PASSABLE, np.uint8)] = 0
_LUT[np.frombuffer(BLOCKED, np.uint8)] = 1


def load_movingai_map(path):
    """A Moving AI ``.map`` (``type octile``, ``height``, ``width``, ``map``, rows)."""
    lines = _read_bytes(path, "a Moving AI .map file").split(b"\n")
    lines = [ln[:-1] if ln.endswith(b"\r") else ln for ln in lines]
    header = {}
    i = 0
    for i, ln in enumerate(lines[:5]):
        words = ln.split()
        if words == [b"map"]:
            break
        if len(words) != 2 or words[0] not in (b"type", b"height", b"width"):
            raise LbbcError(f"{path}: line {i + 1}: expected 'type octile', 'height H', 'width W' "
                            f"or 'map', got {ln[:40].decode('latin-1')!r}")
        header[words[0].decode()] = words[1].decode("latin-1")
    else:
        raise LbbcError(f"{path}: header: expected a 'map' line after type, height and width")
    for key in ("height", "width"):
        if key not in header or not header[key].isdigit() or int(header[key]) < 1:
            raise LbbcError(f"{path}: {key}: expected a positive integer in the header, "
                            f"got {header.get(key)!r}")
    h, w = int(header["height"]), int(header["width"])
    check_fits(h, w, path)
    rows = lines[i + 1:]
    while rows and rows[-1].strip() == b"":
        rows.pop()
    if len(rows) != h:
        raise LbbcError(f"{path}: header says height {h} but the map has {len(rows)} rows")
    lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=h)
    bad = np.flatnonzero(lengths != w)
    if bad.size:
        r = int(bad[0])
        raise LbbcError(f"{path}: line {i + 2 + r}: expected {w} characters (header width), got {lengths[r]}")
    grid = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(h, w)
    code = _LUT[grid]
    if (code == 2).any():
        r, c = np.argwhere(code == 2)[0]
        raise LbbcError(f"{path}: line {i + 2 + r}: column {c + 1}: unknown terrain "
                        f"{chr(grid[r, c])!r}; expected one of . G S @ O T W")
    return _blocked_scene(code == 1, path, meta={"format": "movingai"})


@dataclass(frozen=True)
class Scenario:
    """One Moving AI query; cells are ``(row, col)``."""

    bucket: int
    map_name: str
    start: tuple
    goal: tuple
    optimal_length: float


def load_scenarios(path, shape=None):
    """Read a Moving AI ``.scen`` file into a list of :class:`Scenario`.

    ``shape`` (rows, cols), when given, is checked against each query's map size.
    """
    text = _read_bytes(path, "a Moving AI .scen file")
    try:
        lines = text.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise LbbcError(f"{path}: line 1: expected text (a Moving AI .scen file)") from None
    if not lines or lines[0].split()[:1] != ["version"]:
        raise LbbcError(f"{path}: line 1: expected 'version 1'")
    out = []
    for n, ln in enumerate(lines[1:], start=2):
        if not ln.strip():
            continue
        f = ln.split("\t") if "\t" in ln else ln.split()
        if len(f) != 9:
            raise LbbcError(f"{path}: line {n}: expected 9 fields (bucket map width height "
                            f"start_x start_y goal_x goal_y optimal_length), got {len(f)}")
        try:
            bucket, w, h, sx, sy, gx, gy = (int(f[k]) for k in (0, 2, 3, 4, 5, 6, 7))
            opt = float(f[8])
        except ValueError:
            raise LbbcError(f"{path}: line {n}: expected integers in fields 1, 3-8 and a "
                            f"number in field 9, got {ln.strip()!r}") from None
        if shape is not None and (h, w) != tuple(shape):
            raise LbbcError(f"{path}: line {n}: query is for a {w}x{h} map (width x height); "
                            f"expected {shape[1]}x{shape[0]}")
        for name, x, y in (("start", sx, sy), ("goal", gx, gy)):
            if not (0 <= x < w and 0 <= y < h):
                raise LbbcError(f"{path}: line {n}: {name} ({x}, {y}) is outside the {w}x{h} map")
        out.append(Scenario(bucket, f[1], (sy, sx), (gy, gx), opt))
    return out


def scenarios_for(scene, path):
    """The queries of the ``.scen`` file ``path`` for ``scene`` (of its shape).  A file
    whose queries name another map than the one ``scene`` was read from is refused in one
    line naming both maps at its first start or goal on a wall here, and planned with a
    warning (:class:`LbbcWarning`) when every start and goal is free here."""
    import warnings

    from ..errors import LbbcWarning

    queries = load_scenarios(path, shape=scene.shape)
    mine = Path(scene.meta.get("source", "")).name
    other = sorted({Path(q.map_name).name for q in queries} - {mine})
    if not mine or not other or not queries:
        return queries
    cells = np.array([[q.start, q.goal] for q in queries])          # (n, 2, 2)
    walled = scene.kind[cells[..., 0], cells[..., 1]] == WALL
    if walled.any():
        k, which = (int(v) for v in np.argwhere(walled)[0])
        what, cell = ("start", "goal")[which], cells[k, which].tolist()
        raise LbbcError(f"{path}: its queries are for {other[0]!r}, not {mine!r}, and query {k}'s "
                        f"{what} {cell} is on a wall of {mine!r}; expected the .scen of this map")
    warnings.warn(LbbcWarning(f"{path}: its queries name {other[0]!r}, not {mine!r}; every start "
                              f"and goal is free on {mine!r}, so they are planned there"),
                  stacklevel=2)
    return queries


def read_cells(path, columns=("row", "col"), lines=False, real=False):
    """Integers (``real``: finite numbers) from a CSV file, one line of ``columns`` each
    (default a cell: ``row,col``; a header line and ``#`` comments are skipped);
    ``(n, len(columns))`` int64 (float64), and with ``lines`` the file's line number of each
    (for errors that name the line)."""
    what = ",".join(columns)
    kind = "numbers" if real else "integers"

    def number(f):
        if not real:
            return f.lstrip("-").isdigit()
        try:
            return math.isfinite(float(f))
        except ValueError:
            return False

    text = _read_bytes(path, f"a CSV file of {what} lines")
    try:
        text_lines = text.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise LbbcError(f"{path}: line 1: expected text (a CSV file of {what} lines)") from None
    cells, numbers, header = [], [], None
    for n, ln in enumerate(text_lines, start=1):
        ln = ln.split("#", 1)[0].strip()
        if not ln:
            continue
        fields = [f.strip() for f in ln.replace(";", ",").split(",")]
        if len(fields) != len(columns) or not all(number(f) for f in fields):
            if not cells and header is None and all(f.isidentifier() for f in fields):
                header = (n, ln)                           # a header such as "row,col"
                continue
            raise LbbcError(f"{path}: line {n}: expected {len(columns)} {kind} {what}, got "
                            f"{ln[:40]!r}")
        cells.append([float(f) if real else int(f) for f in fields])
        numbers.append(n)
    if not cells and header is not None:
        raise LbbcError(f"{path}: line {header[0]}: {header[1][:40]!r} taken for a header, and "
                        f"no lines after it; expected lines of {len(columns)} {kind} {what}")
    if not cells:
        raise LbbcError(f"{path}: no lines; expected lines of {what}")
    out = np.array(cells, dtype=np.float64 if real else np.int64)
    return (out, numbers) if lines else out


# --- images and ROS map_server ---------------------------------------------

def _read_image(path):
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("I;16", "I;16L", "I;16B", "I"):
                # Pillow scales a PGM's maxval to 0..65535, and a 16-bit PNG has that range:
                # the format's maxval, never the image's brightest pixel, is white
                return np.clip(np.asarray(im, dtype=np.float64) * (255.0 / 65535.0), 0, 255)
            return np.asarray(im.convert("L"), dtype=np.float64)
    except FileNotFoundError:
        raise LbbcError(f"{path}: no such file; expected an occupancy image") from None
    except (UnidentifiedImageError, OSError, ValueError) as e:
        raise LbbcError(f"{path}: not a readable image ({str(e).splitlines()[0] if str(e) else 'unknown format'}); "
                        "expected a PNG or PGM occupancy image") from None


def load_image(path, threshold=128):
    """A plain occupancy image: pixels darker than ``threshold`` (0-255) are blocked."""
    if not 0 < threshold <= 256:
        raise LbbcError(f"{path}: threshold: expected a value in (0, 256], got {threshold!r}")
    img = _read_image(path)
    check_fits(*img.shape, path)
    return _blocked_scene(img < threshold, path, meta={"format": "image"})


ROS_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


def _ros_yaml(path):
    """The YAML of a map_server map as a dict (``yaml.safe_load``), or a one-line error."""
    import yaml

    raw = _read_bytes(path, "a ROS map_server YAML file")
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise LbbcError(f"{path}: line 1: expected a text YAML file") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        what = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise LbbcError(f"{path}: {where}not valid YAML ({what}); expected map_server's "
                        "key: value lines") from None
    if not isinstance(data, dict):
        raise LbbcError(f"{path}: expected a YAML mapping of map_server keys, got "
                        f"{type(data).__name__}")
    return data


def _number(path, key, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or (positive and value <= 0):
        raise LbbcError(f"{path}: {key}: expected a {'positive ' if positive else ''}number, "
                        f"got {value!r}")
    return float(value)


def load_ros_yaml(path, unknown="blocked"):
    """A ROS map_server map: the YAML file and the image it names.

    ``unknown`` says what cells between ``free_thresh`` and ``occupied_thresh``
    become: ``"blocked"`` (default, safe for planning) or ``"free"``.
    """
    if unknown not in ("blocked", "free"):
        raise LbbcError(f"{path}: unknown: expected 'blocked' or 'free', got {unknown!r}")
    y = _ros_yaml(path)
    for key in ROS_REQUIRED:
        if key not in y:
            raise LbbcError(f"{path}: {key}: missing; a map_server YAML needs {', '.join(ROS_REQUIRED)}")
    mode = y.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise LbbcError(f"{path}: mode: expected trinary, scale or raw, got {mode!r}")
    res = _number(path, "resolution", y["resolution"], positive=True)
    if not isinstance(y["origin"], list) or len(y["origin"]) != 3:
        raise LbbcError(f"{path}: origin: expected [x, y, yaw], got {y['origin']!r}")
    origin = [_number(path, "origin", v) for v in y["origin"]]
    occ = _number(path, "occupied_thresh", y["occupied_thresh"])
    free = _number(path, "free_thresh", y["free_thresh"])
    if y["negate"] not in (0, 1):                          # True and False are 1 and 0
        raise LbbcError(f"{path}: negate: expected 0 or 1, got {y['negate']!r}")
    negate = bool(y["negate"])
    if not 0 <= free <= occ <= 1:
        raise LbbcError(f"{path}: free_thresh, occupied_thresh: expected 0 <= free_thresh <= "
                        f"occupied_thresh <= 1, got {free} and {occ}")
    if not isinstance(y["image"], str) or not y["image"]:
        raise LbbcError(f"{path}: image: expected the image's file name, got {y['image']!r}")
    image = Path(path).parent / y["image"]
    if not image.is_file():
        raise LbbcError(f"{path}: image: {y['image']!r} does not exist (looked for {image})")
    v = _read_image(image)
    check_fits(*v.shape, path)
    if mode == "raw":
        p = v / 100.0
        known = v <= 100
    else:
        p = v / 255.0 if negate else (255.0 - v) / 255.0
        known = np.ones(v.shape, dtype=bool)
    occupied = known & (p > occ)
    is_free = known & (p < free)
    blocked = occupied | (~is_free if unknown == "blocked" else np.zeros_like(occupied))
    meta = {"format": "ros", "resolution": res, "origin": origin, "mode": mode,
            "unknown_cells": int((~occupied & ~is_free).sum())}
    return _blocked_scene(blocked, path, meta=meta)
