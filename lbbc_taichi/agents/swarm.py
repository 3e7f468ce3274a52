"""Every agent stepped together: one kernel launch advances all of them by ``CHUNK`` steps.

Python only loops over launches and stops when no agent is moving; paths go to
bounded per-agent buffers and come back with one copy.
"""

import time
from dataclasses import dataclass

import numpy as np
import taichi as ti

from .. import backend
from ..errors import LbbcError
from ..scene import WALL
from ..representation import descent_key, field_values
from .conflicts import check_moves
from .behaviours import (BEST, CLEAR, COL, HEAD, LENGTH, MOVING, N_FLOAT, N_INT, REACHED, RNG, ROW,
                         STATUS, STATUS_NAMES, STEPS, TIMEOUT, TURNS, UNREACHABLE, LAST, coldest,
                         descent_step, lbbc_step, load_agent, moves_of, store_agent)
from ..scene.model import require_map
from ..scene.regions import clearance, goal_connected, label_regions
from ..validation import count
from ..validation import seed as check_seed

#: ``lbbc`` steps down a descending slope first and uses the behaviours where the field has
#: none; ``lbbc-paper`` is the paper's arbitration (:func:`.behaviours.lbbc_step`);
#: ``descent`` is plain steepest descent.
CONTROLLERS = ("lbbc", "lbbc-paper", "descent")
#: Steps per agent per launch.
CHUNK = 64

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


#: Bytes the recorded paths of a plan may take unless the caller says otherwise.
PATH_MEMORY = 1 << 30


@dataclass(frozen=True)
class Params:
    """LBBC's parameters (defaults scale with the grid: ``None`` means "from the scene").

    Attributes
    ----------
    max_steps : int
        Steps before an agent times out (default ``8 * (H + W)``).
    follow_steps : int
        Steps of follow-wall after avoid-obstacle (default ``max(H, W)``).
    turn_prob : float
        Chance per wandering step (find-slope on a flat) to turn 45 degrees.
    """

    max_steps: int = None
    follow_steps: int = None
    turn_prob: float = 0.2

    def resolved(self, shape):
        """These parameters with the scene's defaults filled in, checked."""
        h, w = shape
        if isinstance(self.turn_prob, bool) or not isinstance(self.turn_prob, (int, float)) \
                or not 0.0 <= self.turn_prob <= 1.0:
            raise LbbcError(f"turn_prob: expected a probability in [0, 1], got {self.turn_prob!r}")
        steps = 8 * (h + w) if self.max_steps is None else count(self.max_steps, "max_steps", 1)
        follow = max(h, w) if self.follow_steps is None else count(self.follow_steps, "follow_steps", 1)
        return Params(max_steps=steps, follow_steps=follow, turn_prob=float(self.turn_prob))


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Paths and outcome of every agent.

    Attributes
    ----------
    paths : list of ndarray (k, 2) int, ``[row, col]`` cells, start first (empty list when
        paths were not recorded)
    status : list of str (``reached``, ``stuck``, ``timeout``, ``unreachable``)
    lengths : ndarray of float (octile length of each walk)
    steps : ndarray of int
    turns : ndarray of int (steps in another direction than the step before)
    clearance : ndarray of float (the smallest distance from a cell centre of each walk to
        the real walls' squares, :func:`.scene.regions.clearance`)
    starts : ndarray (n, 2)
    seconds : float (stepping only; compile and set-up apart in ``setup_seconds``)
    controller : str
    params : Params
    seed : int
    launches : int (kernel launches of ``CHUNK`` steps)
    curves : list of ndarray (k, 2) float64, optional (``smooth=True``: each agent's
        streamline in (row, col) cell units, from its start's centre to the goal cell's,
        :mod:`.streamline`)
    curve_status : list of str, optional (``reached``, ``stuck``, ``timeout``)
    fallbacks : ndarray of int, optional (grid steps a curve took where the field's
        gradient vanished or a corner left no room)
    """

    paths: list
    status: list
    lengths: np.ndarray
    steps: np.ndarray
    turns: np.ndarray
    clearance: np.ndarray
    starts: np.ndarray
    seconds: float
    setup_seconds: float
    controller: str
    params: Params
    seed: int
    launches: int = 0
    curves: list = None
    curve_status: list = None
    fallbacks: np.ndarray = None
    _scene: object = None
    _metrics: object = None

    @property
    def reached(self):
        """Boolean array: which agents reached the goal."""
        return np.array([s == "reached" for s in self.status])

    @property
    def agent_steps_per_second(self):
        """Agent-steps per second of stepping."""
        return float(self.steps.sum()) / self.seconds if self.seconds > 0 else float("nan")

    def curve_metrics(self):
        """Per curve: length, exact clearance, total turning and largest curvature
        (:func:`.curves.metrics`); ``None`` without curves."""
        if self.curves is None:
            return None
        if self._metrics is None:
            from .curves import metrics

            object.__setattr__(self, "_metrics", metrics(self._scene, self.curves))
        return self._metrics

    def rows(self, paths=False, point=None, resolution=None):
        """One dict per agent: ``start, status, length, steps, turns, clearance`` (and
        ``path`` with ``paths``; with ``point``, a cell -> (x, y) function, ``start_xy``
        and ``path_xy`` in metres too; with ``resolution`` (metres a cell),
        ``length_m`` and ``clearance_m``, and ``smooth_length_m`` and
        ``smooth_clearance_m`` for curves).  On a ROS map (its YAML's resolution and origin)
        ``point`` and ``resolution`` default to the map's: every row carries metres."""
        out = []
        if self._scene is not None and self._scene.resolution:
            point = self._scene.point_of if point is None else point
            resolution = self._scene.resolution if resolution is None else resolution
        smooth = self.curve_metrics() if self.curves is not None else None
        for k, s in enumerate(self.starts):
            row = {"start": [int(s[0]), int(s[1])], "status": self.status[k],
                   "length": float(self.lengths[k]), "steps": int(self.steps[k]),
                   "turns": int(self.turns[k]), "clearance": float(self.clearance[k])}
            if resolution is not None:
                row["length_m"] = round(row["length"] * resolution, 4)
                row["clearance_m"] = round(row["clearance"] * resolution, 4)
            if point is not None:
                row["start_xy"] = list(point(tuple(s)))
            if paths and self.paths:
                row["path"] = self.paths[k].tolist()
                if point is not None:
                    row["path_xy"] = [list(point(tuple(c))) for c in self.paths[k]]
            if self.curves is not None:
                m = smooth[k]
                row |= {"smooth_status": self.curve_status[k], "fallbacks": int(self.fallbacks[k]),
                        "smooth_length": m["length"], "smooth_clearance": m["clearance"],
                        "smooth_turning": m["turning"], "smooth_curvature": m["curvature"]}
                if resolution is not None:
                    row["smooth_length_m"] = round(m["length"] * resolution, 4)
                    row["smooth_clearance_m"] = round(m["clearance"] * resolution, 4)
                if paths:
                    row["curve"] = np.round(self.curves[k], 6).tolist()
            out.append(row)
        return out


@ti.kernel
def _advance(kind: nd2, moves: nd2, cost: nd2, clear: nd2, st: nd2, fs: nd2, paths: nd2, moving: nd1,
             budget: ti.i32, max_steps: ti.i32, follow_steps: ti.i32, turn_prob: ti.f32,
             controller: ti.template(), f64: ti.template()):
    for i in range(st.shape[0]):
        a = load_agent(st, fs, i, f64)
        for _ in range(budget):
            if a.status != MOVING:
                break
            if a.steps >= max_steps:
                a.status = TIMEOUT
            elif ti.static(controller == "descent"):
                descent_step(kind, moves, cost, a, clear, paths, i)
            else:
                lbbc_step(kind, moves, cost, a, clear, paths, i, follow_steps, turn_prob,
                          controller == "lbbc-paper")
        store_agent(st, fs, i, a)
        if a.status == MOVING:
            moving[0] += 1


@ti.kernel
def _start(moves: nd2, cost: nd2, st: nd2, paths: nd2):
    for i in range(st.shape[0]):
        r, c = st[i, ROW], st[i, COL]
        d, _v = coldest(moves, cost, r, c)
        st[i, HEAD] = ti.max(d, 0)                      # face the coldest neighbour
        paths[i, 0] = r * moves.shape[1] + c


def _seed_states(n, seed):
    """Per-agent xorshift states from ``(seed, index)`` (SplitMix-style), never zero."""
    with np.errstate(over="ignore"):
        return _splitmix(n, seed)


def _splitmix(n, seed):
    x = (np.arange(n, dtype=np.uint64) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
         + np.uint64(0x632BE59BD9B4E019))
    x ^= x >> np.uint64(30)
    x *= np.uint64(0xBF58476D1CE4E5B9)
    x ^= x >> np.uint64(27)
    x *= np.uint64(0x94D049BB133111EB)
    x ^= x >> np.uint64(31)
    s = (x & np.uint64(0xFFFFFFFF)).astype(np.uint32)
    s[s == 0] = 1
    return s.view(np.int32)


def plan(scene, u, *, starts=None, controller="lbbc", seed=0, max_steps=None, params=None,
         record_paths=True, regions=None, representation=None, memory=None, smooth=False,
         shorten=False, moves=8):
    """Move every start down the field ``u`` toward the goal.

    Parameters
    ----------
    scene : Scene
    u : SolveResult, or ndarray (H, W) in ``representation``
        "Down" is toward the goal in every representation: lower ``u``, higher ``w``
        or ``log w``.
    starts : array-like (n, 2) of integer (row, col), optional (default: the scene's)
    controller : {"lbbc", "lbbc-paper", "descent"}
        See ``CONTROLLERS``.
    seed : int in [0, 2^63)
        Agent ``k``'s randomness depends only on ``(seed, k)``.
    max_steps : int >= 1, optional
    params : Params, optional
    record_paths : bool
        Keep every path: ``4 * n * (max_steps + 1)`` bytes, refused above ``memory``.
    regions : ndarray, optional
        Labels from :func:`label_regions`, to reuse across calls on one scene.
    representation : str, optional
        What a plain array ``u`` holds (required for one; a SolveResult carries its own,
        and a different one given here is an error).
    memory : int, optional
        Bytes the recorded paths may take (default ``PATH_MEMORY``, 1 GiB).
    smooth : bool
        Also follow the field's gradient continuously from every start
        (:mod:`.streamline`): ``PlanResult.curves``, ``curve_status``, ``fallbacks``.
    shorten : bool
        With ``smooth``: the shortest curve it can certify (:func:`.taut.shortest_certified`):
        each curve pulled taut by exact line of sight against the wall squares and turned
        at the convex corners it passes (:func:`.taut.taut_curves`, Taichi kernels), and the
        cheapest path between its ends on the corner graph (:mod:`.classes`) made taut too,
        the shorter kept where its every segment is clear; ``curves`` are then the taut
        ones.
    moves : {8, 4}
        The walk's model: 8 (any neighbour, a diagonal cutting no wall's corner) or 4 (up,
        down, left, right: the MAPF field's); every behaviour takes only the model's moves.
        Curves are continuous on both.

    Returns
    -------
    PlanResult

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(32).outer_wall().goal((16, 16)).starts([(3, 3)]).build()
    >>> walk = lt.plan(scene, lt.solve(scene))
    >>> walk.status, walk.paths[0][-1].tolist()
    (['reached'], [16, 16])
    """
    if controller not in CONTROLLERS:
        raise LbbcError(f"controller: unknown controller {controller!r}; expected one of {', '.join(CONTROLLERS)}")
    fdt, npdt = backend.float_types()
    cost = finite_cost(descent_key(*field_values(u, representation)), npdt)
    if cost.shape != scene.shape:
        raise LbbcError(f"field: expected shape {scene.shape}, got {cost.shape}")
    require_map(scene, getattr(u, "walls", ""), "field")
    scene.require_goal()
    starts = _checked_starts(scene, scene.starts if starts is None else starts)
    check_seed(seed)
    for key, flag in (("smooth", smooth), ("shorten", shorten)):
        if not isinstance(flag, bool):
            raise LbbcError(f"{key}: expected True or False, got {flag!r}")
    if shorten and not smooth:
        raise LbbcError("shorten: pulls a continuous curve taut; expected smooth=True with it")
    moves = check_moves(moves)
    p = (params or Params()).resolved(scene.shape)
    if max_steps is not None:
        p = Params(max_steps=max_steps, follow_steps=p.follow_steps,
                   turn_prob=p.turn_prob).resolved(scene.shape)
    n = len(starts)
    h, w = scene.shape
    memory = PATH_MEMORY if memory is None else count(memory, "memory", 1)
    buf_len = p.max_steps + 1 if record_paths else 1
    if record_paths and 4 * n * buf_len > memory:
        raise LbbcError(f"record_paths: {n} paths of up to {buf_len} cells take "
                        f"{4 * n * buf_len / 2**20:.0f} MiB, more than memory={memory / 2**20:.0f} MiB; "
                        "expected record_paths=False, fewer agents or steps, or a larger memory")
    t0 = time.perf_counter()
    labels = label_regions(scene) if regions is None else regions
    joined = goal_connected(scene, labels) | (scene.kind == 2)
    reachable = joined[starts[:, 0], starts[:, 1]]
    st = np.zeros((max(n, 1), N_INT), dtype=np.int32)
    st[:n, ROW], st[:n, COL] = starts[:, 0], starts[:, 1]
    st[:n, RNG] = _seed_states(n, int(seed))
    st[:, LAST] = -1
    st[:n, STATUS] = np.where(reachable, MOVING, UNREACHABLE)
    st[n:, STATUS] = UNREACHABLE
    st[:n, STATUS][scene.kind[starts[:, 0], starts[:, 1]] == 2] = REACHED
    fs = np.zeros((max(n, 1), N_FLOAT))
    clear_map = clearance(scene)
    fs[:n, CLEAR] = clear_map[starts[:, 0], starts[:, 1]]
    fs[:n, BEST] = cost[starts[:, 0], starts[:, 1]]
    k_nd = backend.to_device(np.ascontiguousarray(scene.kind), ti.u8)
    m_nd = moves_of(k_nd, moves)
    c_nd, cl_nd = backend.to_device(cost.astype(npdt), fdt), backend.to_device(clear_map.astype(npdt), fdt)
    st_nd, fs_nd = backend.to_device(st, ti.i32), backend.to_device(fs.astype(npdt), fdt)
    paths = ti.ndarray(ti.i32, shape=(max(n, 1), buf_len))
    moving = ti.ndarray(ti.i32, shape=1)
    _start(m_nd, c_nd, st_nd, paths)
    ti.sync()
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    launches = 0
    while launches * CHUNK < p.max_steps + 1:
        moving.fill(0)
        _advance(k_nd, m_nd, c_nd, cl_nd, st_nd, fs_nd, paths, moving, CHUNK, p.max_steps,
                 p.follow_steps, p.turn_prob, controller, npdt == np.float64)
        launches += 1
        if moving.to_numpy()[0] == 0:
            break
    st = st_nd.to_numpy()[:n]
    fs = fs_nd.to_numpy()[:n].astype(np.float64)
    seconds = time.perf_counter() - t0
    out_paths = []
    if record_paths:
        flat = paths.to_numpy()[:n]
        for i in range(n):
            cells = flat[i, :min(int(st[i, STEPS]) + 1, buf_len)]
            out_paths.append(np.stack([cells // w, cells % w], axis=1))
    curves = status = falls = None
    if smooth:
        room = ROOM_PER_STEP * st[:n, STEPS].astype(np.int64) + ROOM_EXTRA
        curves, status, falls = _streamlines(scene, u, representation, starts, reachable,
                                             CURVE_POINTS_PER_STEP * (p.max_steps + 1), memory,
                                             room=room)
        if shorten:
            from .taut import shortest_certified

            curves = shortest_certified(scene, curves, status)
    return PlanResult(paths=out_paths, status=[STATUS_NAMES[s] for s in st[:, STATUS]],
                      lengths=fs[:, LENGTH].copy(), steps=st[:, STEPS].astype(np.int64),
                      turns=st[:, TURNS].astype(np.int64), clearance=fs[:, CLEAR].copy(),
                      starts=starts, seconds=seconds, setup_seconds=setup,
                      controller=controller, params=p, seed=int(seed), launches=launches,
                      curves=curves, curve_status=status, fallbacks=falls, _scene=scene)


#: Points a curve may hold per step a grid walk may take (``plan``'s ``max_steps``): its
#: steps are at most ``MAX_STEP`` and, near corners, shorter.
CURVE_POINTS_PER_STEP = 16
#: The room a curve gets for its points, per step of its grid walk and beyond them, in the
#: one launch that records them all (:func:`.streamline.trace`; maze512's curves, whose
#: 1-wide corridors turn every few cells, take about 3 a step); a curve that needs more is
#: traced again, not cut.
ROOM_PER_STEP, ROOM_EXTRA = 4, 64


def _streamlines(scene, u, representation, starts, reachable, max_points, memory,
                 record=True, room=None):
    """The curves of :func:`plan`'s ``smooth=True`` (unreachable starts: one point,
    ``unreachable``); without ``record`` only their statuses and fall-backs (``curves``
    ``None``)."""
    from .streamline import trace

    values, rep = field_values(u, representation)
    if rep == "log":
        value, outside = values, (np.log(1.0 - scene.outside) if scene.outside < 1 else -np.inf)
    elif rep == "complement":
        value, outside = values, 1.0 - scene.outside
    else:
        value, outside = -values, -scene.outside
    key = descent_key(values, rep)
    idx = np.flatnonzero(reachable)
    curves, status, falls = trace(scene, key, value, outside, rep == "log", starts[idx],
                                  max_points, memory, record,
                                  None if room is None else np.asarray(room)[idx])
    if not record:
        out_s = np.full(len(starts), "unreachable", dtype=object)
        out_s[idx] = status
        out_f = np.zeros(len(starts), dtype=np.int64)
        out_f[idx] = falls
        return None, out_s.tolist(), out_f
    out_c = [np.asarray([s], dtype=np.float64) for s in starts]
    out_s, out_f = ["unreachable"] * len(starts), np.zeros(len(starts), dtype=np.int64)
    for k, i in enumerate(idx):
        out_c[i], out_s[i], out_f[i] = curves[k], status[k], falls[k]
    return out_c, out_s, out_f


def curve_statuses(scene, u, starts, representation=None):
    """The status of the streamline (:func:`plan`'s ``smooth=True``) from each of
    ``starts``, without keeping its points: a list of names (``reached``, ``stuck``,
    ``timeout``), and the fall-back counts."""
    scene.require_goal()
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    steps = Params().resolved(scene.shape).max_steps
    _, status, falls = _streamlines(scene, u, representation, starts,
                                    np.ones(len(starts), dtype=bool),
                                    CURVE_POINTS_PER_STEP * (steps + 1), 0, record=False)
    return status, falls


def finite_cost(key, npdt):
    """A descent key with its infinities (walls of the log field, unreached cells) at the
    largest finite values of the device's float type: Taichi compiles with fast math."""
    big = float(np.finfo(npdt).max) / 4
    return np.ascontiguousarray(np.nan_to_num(np.asarray(key, dtype=np.float64), nan=big,
                                              posinf=big, neginf=-big))


def _checked_starts(scene, starts, key="starts"):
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
