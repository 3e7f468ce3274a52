"""The scene: a grid of cell kinds and the fixed temperatures (no Taichi here)."""

import math
import os
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import LbbcError

FREE, WALL, GOAL = 0, 1, 2

#: Bytes a cell costs across a scene, a solve and its results (kinds, values,
#: padded solver arrays, the result, plotting copies): used to refuse sizes
#: that cannot fit in memory before any array is made.
BYTES_PER_CELL = 64


#: Bytes an agent costs from its draw to its plan's result (its start as a cell and as a
#: scene tuple, device state, status and metrics): 205 measured at 10^6 agents on a 512^2
#: map (``lbbc plan --random-starts``), rounded up.
BYTES_PER_AGENT = 256


def physical_memory():
    """Bytes of memory this machine has (16 GiB when the system does not say)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**34


def available_memory():
    """Bytes of memory free for use now (``MemAvailable``), or all of it where the system
    does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return physical_memory()


def check_agents_fit(count, source=None, key="starts", per=BYTES_PER_AGENT, what="agents"):
    """Refuse ``count`` agents (or other ``what``, ``per`` bytes each) that would not fit in
    the memory available now, before any is drawn."""
    need = int(count) * per
    have = int(0.8 * available_memory())           # room for the map, its field and Python
    if need > have:
        raise LbbcError(f"{source or 'scene'}: {key}: {count:,} {what} need about "
                        f"{need / 2**30:.1f} GiB, more than 80 % of the memory available "
                        f"({have / 2**30:.1f} GiB); "
                        f"expected at most {have // per:,}")


def body_margin(walls, radius):
    """Cells whose centre is closer than ``radius`` (cells) to a wall square of ``walls`` or
    to the outside, exactly: the centre-to-square distance ``hypot(max(|dy| - 1/2, 0),
    max(|dx| - 1/2, 0))``, over the squares a distance transform leaves in doubt."""
    from scipy import ndimage
    from scipy.spatial import cKDTree

    pad = np.pad(walls, 1, constant_values=True)
    near = ndimage.distance_transform_edt(~pad)[1:-1, 1:-1]   # centre to the nearest centre
    out = near - 0.5 < radius               # the nearest square is at most near - 1/2 away
    doubt = ~out & (near - math.sqrt(0.5) < radius) & ~walls     # and at least near - 1/sqrt 2
    centres = np.argwhere(pad).astype(np.float64) - 1.0
    cells = np.argwhere(doubt)
    if len(cells):
        tree = cKDTree(centres)
        for k, found in enumerate(tree.query_ball_point(cells.astype(np.float64), radius + 0.75)):
            d = np.maximum(np.abs(centres[found] - cells[k]) - 0.5, 0.0)
            out[tuple(cells[k])] = bool((np.hypot(d[:, 0], d[:, 1]) < radius).any())
    return out | walls


def map_digest(kind):
    """A hex digest of a map's cells (shape, type and every cell)."""
    import hashlib
    import json

    h = hashlib.sha256()
    h.update(json.dumps([list(kind.shape), str(kind.dtype)]).encode())
    h.update(np.ascontiguousarray(kind).tobytes())
    return h.hexdigest()


def walls_digest(scene):
    """The digest a map is known by to its planners and fields: of its walls (a goal and the
    temperatures are no part of it)."""
    return map_digest((scene.kind == WALL).astype(np.uint8))


def require_map(scene, digest, what, other="", mine=None):
    """A one-line error unless ``digest`` (a field's or a planner's :func:`walls_digest`;
    "" where it is not known) is that of ``scene``'s walls (``mine``, where the caller has
    hashed them already); ``other`` describes the map it is of, where known."""
    if digest and digest != (walls_digest(scene) if mine is None else mine):
        h, w = scene.shape
        radius = scene.meta.get("radius")
        body = f", for a body of radius {radius:g} cells" if radius else ""
        raise LbbcError(f"{what}: of another map{' (' + other + ')' if other else ''}; expected "
                        f"one of {scene.name or 'this map'}'s walls ({h}x{w}{body})")


def check_fits(rows, cols, source=None):
    """Refuse a grid of ``rows x cols`` that would not fit in this machine's memory."""
    if rows < 1 or cols < 1:
        raise LbbcError(f"{source or 'scene'}: size: expected at least 1x1 cells, got {rows}x{cols}")
    need = int(rows) * int(cols) * BYTES_PER_CELL
    have = physical_memory()
    if need > have:
        raise LbbcError(f"{source or 'scene'}: size: {rows}x{cols} cells need about "
                        f"{need / 2**30:.1f} GiB, more than this machine's "
                        f"{have / 2**30:.1f} GiB; expected a smaller size")


@dataclass(frozen=True, eq=False)
class Scene:
    """A grid map with its fixed temperatures, goal and start points.

    Attributes
    ----------
    kind : ndarray of uint8, shape (H, W)
        ``FREE`` 0, ``WALL`` 1 (walls and obstacles), ``GOAL`` 2, indexed ``[row, col]``.
    values : ndarray of float64, shape (H, W)
        Fixed temperatures of wall and goal cells; free cells hold the initial 0.0.
    goal : (row, col) or None
    starts : tuple of (row, col)
    name : str
    outside : float
        Temperature of everything outside the grid (which counts as wall).
    goal_value : float
        Temperature a goal set by :meth:`with_goal` gets.
    goal_size : int
        Side of the square of goal cells centred on ``goal`` (odd; 1 is one cell).
    meta : dict
        Where the scene came from (file, resolution and origin of a ROS map, ...).
    """

    kind: np.ndarray
    values: np.ndarray
    goal: tuple = None
    starts: tuple = ()
    name: str = ""
    outside: float = 1.0
    goal_value: float = 0.0
    goal_size: int = 1
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        kind = np.ascontiguousarray(self.kind, dtype=np.uint8)
        values = np.ascontiguousarray(self.values, dtype=np.float64)
        if kind.ndim != 2 or kind.shape != values.shape:
            raise LbbcError(f"{self.name or 'scene'}: kind and values must be 2-D arrays "
                            f"of one shape, got {kind.shape} and {values.shape}")
        kind.setflags(write=False)
        values.setflags(write=False)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "values", values)
        if self.goal is not None:
            object.__setattr__(self, "goal", self._cell(self.goal, "goal"))
        object.__setattr__(self, "starts",
                           tuple(self._cell(s, f"starts[{i}]") for i, s in enumerate(self.starts)))
        for i, s in enumerate(self.starts):
            if self.kind[s] == WALL:
                raise LbbcError(f"{self.name or 'scene'}: starts[{i}]: {self.describe(s)} "
                                f"{self.why_blocked(s)}; expected a free cell")

    @property
    def shape(self):
        return self.kind.shape

    @property
    def free(self):
        """Boolean mask of the cells the solver updates."""
        return self.kind == FREE

    def why_blocked(self, cell):
        """Why a wall cell is no place to stand: a wall, or a body's margin
        (:meth:`with_radius`)."""
        walls = self.meta.get("walls")
        if walls is not None and not walls[tuple(cell)]:
            return (f"is closer than {self.meta['radius']:g} cells to a wall; a body of that "
                    "radius cannot stand there")
        return "is on a wall"

    def describe(self, cell):
        """A cell as errors name it: ``[r, c]``, and its centre in metres on a ROS map."""
        r, c = (int(v) for v in cell)
        if self.resolution:
            x, y = self.point_of((r, c))
            return f"[{r}, {c}] (x {x:g} m, y {y:g} m)"
        return f"[{r}, {c}]"

    def _cell(self, cell, key):
        try:
            r, c = (_index(v) for v in cell)
        except (TypeError, ValueError):
            raise LbbcError(f"{self.name or 'scene'}: {key}: expected [row, col] integers, "
                            f"got {cell!r}") from None
        h, w = self.kind.shape
        if not (0 <= r < h and 0 <= c < w):
            raise LbbcError(f"{self.name or 'scene'}: {key}: [{r}, {c}] is outside the "
                            f"{h}x{w} grid; expected 0 <= row < {h}, 0 <= col < {w}")
        return (r, c)

    def with_goal(self, cell, value=None, size=None):
        """A new scene whose only goal is ``cell`` (a free or goal cell).

        ``size`` (odd, default the scene's ``goal_size``) makes the goal the free
        cells of a ``size x size`` square centred on ``cell``.
        """
        r, c = self._cell(cell, "goal")
        if self.kind[r, c] == WALL:
            raise LbbcError(f"{self.name or 'scene'}: goal: {self.describe((r, c))} "
                            f"{self.why_blocked((r, c))}; expected a free cell")
        value = self.goal_value if value is None else float(value)
        size = self.goal_size if size is None else size
        if isinstance(size, bool) or not isinstance(size, int) or size < 1 or size % 2 == 0:
            raise LbbcError(f"{self.name or 'scene'}: goal_size: expected an odd integer >= 1, got {size!r}")
        kind = self.kind.copy()
        values = self.values.copy()
        was = kind == GOAL
        kind[was] = FREE
        values[was] = 0.0
        k = size // 2
        box = (slice(max(r - k, 0), r + k + 1), slice(max(c - k, 0), c + k + 1))
        square = kind[box] != WALL
        kind[box][square] = GOAL
        values[box][square] = value
        return replace(self, kind=kind, values=values, goal=(r, c), goal_value=value,
                       goal_size=size)

    def with_radius(self, radius):
        """The configuration space of a round robot of ``radius`` cells: every open cell
        whose centre is closer than ``radius`` to a wall square (or to the outside) becomes
        a wall.  Fields solved on it and the curves planned on it
        (:func:`lbbc_taichi.plan` with ``smooth``) keep the robot's centre at least
        ``radius`` from the original walls (``meta["walls"]``, ``meta["radius"]``); a goal
        or a start that the body cannot occupy is a one-line error, and regions the body
        cannot pass between become unreachable from each other.
        """
        name = self.name or "scene"
        h, w = self.shape
        if isinstance(radius, bool) or not isinstance(radius, (int, float, np.integer, np.floating)) \
                or not math.isfinite(radius) or radius < 0:
            raise LbbcError(f"{name}: radius: expected a finite number of cells >= 0, got {radius!r}")
        radius = float(radius)
        if radius >= max(h, w) / 2:
            raise LbbcError(f"{name}: radius: {radius:g} cells leaves no room on the {h}x{w} map; "
                            f"expected less than {max(h, w) / 2:g}")
        walls = self.kind == WALL
        blocked = body_margin(walls, radius) & ~walls
        kind = self.kind.copy()
        kind[blocked] = WALL
        values = self.values.copy()
        values[blocked] = 1.0
        meta = dict(self.meta, radius=radius, walls=self.meta.get("walls", walls))
        body = replace(self, kind=kind, values=values, meta=meta)   # refuses a start there
        for cell in np.argwhere(self.kind == GOAL):
            if blocked[tuple(cell)]:
                raise LbbcError(f"{name}: goal: {body.describe(cell)} {body.why_blocked(cell)}; "
                                "expected a free cell")
        return body

    def with_edits(self, block=(), free=()):
        """A new scene with the cells ``block`` made walls (temperature 1) and the cells
        ``free`` made free; on a body's scene (:meth:`with_radius`) the edit applies to
        the walls it was made from and the body's margin follows.  An empty edit, a cell
        outside the grid, or an edit of a goal cell is a one-line error."""
        name = self.name or "scene"
        cells = {}
        for key, group, kind in (("block", block, WALL), ("free", free, FREE)):
            try:
                group = [tuple(c) for c in np.asarray(group, dtype=object).reshape(-1, 2)] \
                    if len(group) else []
            except (TypeError, ValueError):
                raise LbbcError(f"{name}: {key}: expected [row, col] cells, got "
                                f"{str(group)[:60]}") from None
            for i, c in enumerate(group):
                cell = self._cell(c, f"{key}[{i}]")
                if self.kind[cell] == GOAL:
                    raise LbbcError(f"{name}: {key}[{i}]: {self.describe(cell)} is the goal; "
                                    "expected a cell that is not")
                if cells.get(cell, kind) != kind:
                    raise LbbcError(f"{name}: {key}[{i}]: {self.describe(cell)} is both blocked "
                                    "and freed; expected each cell once")
                cells[cell] = kind
        if not cells:
            raise LbbcError(f"{name}: edit: no cells; expected block=[...] or free=[...] cells")
        radius = self.meta.get("radius")
        base = self
        if radius is not None:                       # back to the walls the body came from
            walls = self.meta["walls"]
            kind = np.where((self.kind == WALL) & ~walls, FREE, self.kind)
            values = np.where((self.kind == WALL) & ~walls, 0.0, self.values)
            meta = {k: v for k, v in self.meta.items() if k not in ("radius", "walls")}
            base = replace(self, kind=kind, values=values, meta=meta, starts=())
        kind, values = base.kind.copy(), base.values.copy()
        for cell, k in cells.items():
            kind[cell] = k
            values[cell] = 1.0 if k == WALL else 0.0
        edited = replace(base, kind=kind, values=values, starts=())
        if radius is not None:
            edited = edited.with_radius(radius)
        return replace(edited, starts=tuple(s for s in self.starts if edited.kind[s] != WALL))

    def with_starts(self, cells):
        """A new scene with these start points (free or goal cells)."""
        return replace(self, starts=tuple(tuple(c) for c in cells))

    @property
    def resolution(self):
        """Metres a cell on a ROS map (a map with its YAML's resolution and origin), else
        ``None``: a cell map."""
        meta = self.meta
        return float(meta["resolution"]) if "resolution" in meta and "origin" in meta else None

    def _frame(self, key):
        """``(resolution, (x0, y0, yaw))`` of a map with a metric frame (a ROS map)."""
        meta = self.meta
        if "resolution" not in meta or "origin" not in meta:
            raise LbbcError(f"{self.name or 'scene'}: {key}: map coordinates need a ROS map "
                            "(its YAML's resolution and origin); expected cells as ROW COL")
        return float(meta["resolution"]), tuple(float(v) for v in meta["origin"])

    def cell_at(self, x, y):
        """The cell holding the point ``(x, y)`` in metres, in the map frame of a ROS map
        (the YAML's ``origin`` is the pose of the lower-left pixel's corner)."""
        res, (x0, y0, yaw) = self._frame("x, y")
        try:
            x, y = float(x), float(y)
        except (TypeError, ValueError):
            raise LbbcError(f"{self.name or 'scene'}: x, y: expected two numbers in metres, got "
                            f"({x!r}, {y!r})") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise LbbcError(f"{self.name or 'scene'}: x, y: expected finite metres, got "
                            f"({x:g}, {y:g})")
        dx, dy = x - x0, y - y0
        u = (math.cos(yaw) * dx + math.sin(yaw) * dy) / res      # along the image's columns
        v = (-math.sin(yaw) * dx + math.cos(yaw) * dy) / res     # up from its bottom row
        h, w = self.shape
        r, c = h - 1 - math.floor(v), math.floor(u)
        if not (0 <= r < h and 0 <= c < w):
            raise LbbcError(f"{self.name or 'scene'}: x, y: ({x:g}, {y:g}) m is outside the map "
                            f"({w * res:g} x {h * res:g} m from ({x0:g}, {y0:g}))")
        return (r, c)

    def _to_map(self, rows, cols, key):
        """Map-frame ``(x, y)`` in metres of (fractional) cell positions, unrounded."""
        res, (x0, y0, yaw) = self._frame(key)
        u, v = (np.asarray(cols) + 0.5) * res, (self.shape[0] - 1 - np.asarray(rows) + 0.5) * res
        return (x0 + math.cos(yaw) * u - math.sin(yaw) * v,
                y0 + math.sin(yaw) * u + math.cos(yaw) * v)

    def point_of(self, cell):
        """``(x, y)`` in metres of a cell's centre in the map frame of a ROS map, rounded to
        the digits the resolution has (:meth:`metres`): no float noise."""
        r, c = self._cell(cell, "cell")
        x, y = self._to_map(r, c, "x, y")
        return self.metres(x), self.metres(y)

    def poses_of(self, curve):
        """``[[x, y, yaw], ...]`` in the map frame of a ROS map for a curve of ``(row, col)``
        points (cell units): each point's heading toward the next (the last keeps the one
        before), positions rounded as :meth:`point_of`'s."""
        p = np.asarray(curve, dtype=np.float64).reshape(-1, 2)
        x, y = self._to_map(p[:, 0], p[:, 1], "curve")
        yaw = np.arctan2(np.diff(y), np.diff(x))
        yaw = np.concatenate([yaw, yaw[-1:] if len(yaw) else [self._frame("curve")[1][2]]])
        return [[self.metres(a), self.metres(b), round(float(t), 6)] for a, b, t in zip(x, y, yaw)]

    def metres(self, value):
        """``value`` (metres) rounded to what a ROS map resolves: the digits of half a cell,
        and one more (0.05 m cells: millimetres)."""
        res, _ = self._frame("metres")
        return round(float(value), max(0, math.ceil(-math.log10(res / 2))) + 1)

    def require_goal(self):
        """The goal cell; a clear error when the scene has none."""
        if self.goal is None and not (self.kind == GOAL).any():
            where = ("--goal-xy X Y in metres, or --goal ROW COL" if self.meta.get("resolution")
                     else "--goal ROW COL")
            raise LbbcError(f"{self.name or 'scene'}: goal: the scene has no goal; expected one "
                            f"(set it in the scene file or with {where})")
        return self.goal

    def summary(self):
        """One paragraph describing the scene."""
        h, w = self.shape
        n_free = int((self.kind == FREE).sum())
        n_wall = int((self.kind == WALL).sum())
        n_goal = int((self.kind == GOAL).sum())
        starts = ", ".join(str(list(s)) for s in self.starts) or "none"
        goal = list(self.goal) if self.goal is not None else "none"
        src = self.meta.get("source", "")
        return (f"Scene {self.name!r}{' from ' + src if src else ''}: {h} rows x {w} cols, "
                f"{n_free} free cells ({100 * n_free / (h * w):.1f} %), {n_wall} wall cells, "
                f"{n_goal} goal cell(s); goal {goal}; {len(self.starts)} start point(s): {starts}. "
                f"Wall temperatures {_temps(self)}, outside {self.outside:g}.")


def _index(v):
    """An integer index from an int or an integral float; ValueError for anything else."""
    if isinstance(v, bool):
        raise ValueError(v)
    f = float(v)
    if not f.is_integer():
        raise ValueError(v)
    return int(f)


def _temps(scene):
    vals = np.unique(scene.values[scene.kind == WALL])
    if vals.size == 0:
        return "none"
    return "/".join(f"{v:g}" for v in vals[:4]) + (" ..." if vals.size > 4 else "")


def map_record(scene, file=None, size=None, field=None):
    """What an output says of its map, for ``lbbc view`` to draw it again: the file (an
    absolute path), its shape, the scene file's size, the goal, the body's radius, metres
    (a ROS map's resolution and origin) and a saved field used."""
    file = file or scene.meta.get("source") or ""
    record = {"file": os.path.abspath(file) if file and os.path.exists(file) else str(file),
              "shape": list(scene.shape)}
    if size is not None:
        record["size"] = int(size)
    if scene.goal is not None:
        record["goal"] = [int(v) for v in scene.goal]
    if scene.meta.get("radius"):
        record["radius"] = float(scene.meta["radius"])
    if scene.resolution:
        record |= {"resolution": scene.resolution,
                   "origin": [float(v) for v in scene.meta["origin"]]}
    if field:
        record["field"] = os.path.abspath(field)
    return record


def checked_cells(scene, starts, key="starts"):
    """``starts`` as an ``(n, 2)`` int64 array of integer cells inside the grid and off the
    walls, or a one-line error naming the first bad one (as ``key[k]``)."""
    name = scene.name or "scene"
    try:
        a = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    except (TypeError, ValueError):
        raise LbbcError(f"{name}: {key}: expected (row, col) pairs of integers, got "
                        f"{str(starts)[:60]}") from None
    bad = np.flatnonzero(~np.all(np.isfinite(a) & (a == np.round(a)), axis=1))
    if bad.size:
        raise LbbcError(f"{name}: {key}[{bad[0]}]: expected integers, got {a[bad[0]].tolist()}")
    a = a.astype(np.int64)
    h, w = scene.shape
    out = np.flatnonzero((a[:, 0] < 0) | (a[:, 0] >= h) | (a[:, 1] < 0) | (a[:, 1] >= w))
    if out.size:
        raise LbbcError(f"{name}: {key}[{out[0]}]: {a[out[0]].tolist()} is outside the {h}x{w} "
                        f"grid; expected 0 <= row < {h}, 0 <= col < {w}")
    walls = np.flatnonzero(scene.kind[a[:, 0], a[:, 1]] == WALL)
    if walls.size:
        raise LbbcError(f"{name}: {key}[{walls[0]}]: {scene.describe(a[walls[0]])} "
                        f"{scene.why_blocked(a[walls[0]])}; "
                        "expected a free cell")
    return a
