"""Robots planned each alone (:func:`plan`): every one down the goal's field, stepped
together -- one kernel launch advances all of them by ``CHUNK`` steps -- and, with
``smooth``, its continuous curve (:mod:`.streamline`, made taut by :mod:`.certified`).

Python only loops over launches and stops when no agent is moving; paths go to
bounded per-agent buffers and come back with one copy.  Robots that see each other are
:mod:`.team`'s.
"""

import time
from dataclasses import dataclass

import numpy as np
import taichi as ti

from .. import backend
from ..errors import LbbcError
from ..representation import descent_key, field_values, finite_cost
from ..scene.model import checked_cells, require_map
from ..scene.regions import clearance, goal_connected, label_regions
from ..validation import count
from ..validation import seed as check_seed
from .behaviours import (BEST, CLEAR, COL, HEAD, LAST, LENGTH, MOVING, N_FLOAT, N_INT, REACHED,
                         RNG, ROW, STATUS, STATUS_NAMES, STEPS, TIMEOUT, TURNS, UNREACHABLE,
                         Params, coldest, descent_step, lbbc_step, load_agent, moves_of,
                         seed_states, store_agent)
from .certified import shortest_certified
from .conflicts import check_moves
from .streamline import CURVE_POINTS_PER_STEP, ROOM_EXTRA, ROOM_PER_STEP, curves_from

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


#: One walk's device arrays and parameters (:class:`_Walk`): the map's kinds and legal moves,
#: the field's key, the clearance, every agent's int and float state, the recorded paths,
#: the count of agents still moving, and LBBC's parameters.
WalkArrays = ti.types.argpack(kind=nd2, moves=nd2, cost=nd2, clear=nd2, st=nd2, fs=nd2,
                              paths=nd2, moving=nd1, max_steps=ti.i32, follow_steps=ti.i32,
                              turn_prob=ti.f32)


@ti.kernel
def _advance(k: WalkArrays, budget: ti.i32, controller: ti.template(), f64: ti.template()):
    for i in range(k.st.shape[0]):
        a = load_agent(k.st, k.fs, i, f64)
        for _ in range(budget):
            if a.status != MOVING:
                break
            if a.steps >= k.max_steps:
                a.status = TIMEOUT
            elif ti.static(controller == "descent"):
                descent_step(k.kind, k.moves, k.cost, a, k.clear, k.paths, i)
            else:
                lbbc_step(k.kind, k.moves, k.cost, a, k.clear, k.paths, i, k.follow_steps,
                          k.turn_prob, controller == "lbbc-paper")
        store_agent(k.st, k.fs, i, a)
        if a.status == MOVING:
            k.moving[0] += 1


@ti.kernel
def _start(moves: nd2, cost: nd2, st: nd2, paths: nd2):
    for i in range(st.shape[0]):
        r, c = st[i, ROW], st[i, COL]
        d, _v = coldest(moves, cost, r, c)
        st[i, HEAD] = ti.max(d, 0)                      # face the coldest neighbour
        paths[i, 0] = r * moves.shape[1] + c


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
        With ``smooth``: the shortest curve it can certify (:func:`.certified.shortest_certified`):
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
    cost, starts, p, moves, memory = _checked(scene, u, starts, controller, seed, max_steps,
                                              params, record_paths, representation, memory,
                                              smooth, shorten, moves)
    t0 = time.perf_counter()
    labels = label_regions(scene) if regions is None else regions
    joined = goal_connected(scene, labels) | (scene.kind == 2)
    reachable = joined[starts[:, 0], starts[:, 1]]
    walk = _Walk(scene, cost, starts, reachable, seed, p, moves, record_paths)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    st, fs, launches = walk.run(controller)
    seconds = time.perf_counter() - t0
    curves = status = falls = None
    if smooth:
        room = ROOM_PER_STEP * st[:, STEPS].astype(np.int64) + ROOM_EXTRA
        curves, status, falls = curves_from(scene, u, representation, starts, reachable,
                                             CURVE_POINTS_PER_STEP * (p.max_steps + 1), memory,
                                             room=room)
        if shorten:
            curves = shortest_certified(scene, curves, status)
    return PlanResult(paths=walk.paths(st) if record_paths else [],
                      status=[STATUS_NAMES[s] for s in st[:, STATUS]],
                      lengths=fs[:, LENGTH].copy(), steps=st[:, STEPS].astype(np.int64),
                      turns=st[:, TURNS].astype(np.int64), clearance=fs[:, CLEAR].copy(),
                      starts=starts, seconds=seconds, setup_seconds=setup,
                      controller=controller, params=p, seed=int(seed), launches=launches,
                      curves=curves, curve_status=status, fallbacks=falls, _scene=scene)


def _checked(scene, u, starts, controller, seed, max_steps, params, record_paths,
             representation, memory, smooth, shorten, moves):
    """:func:`plan`'s arguments checked: ``(cost, starts, params, moves, memory)``, the
    field's descent key (its infinities finite) and the rest resolved."""
    if controller not in CONTROLLERS:
        raise LbbcError(f"controller: unknown controller {controller!r}; expected one of {', '.join(CONTROLLERS)}")
    _, npdt = backend.float_types()
    cost = finite_cost(descent_key(*field_values(u, representation)), npdt)
    if cost.shape != scene.shape:
        raise LbbcError(f"field: expected shape {scene.shape}, got {cost.shape}")
    require_map(scene, getattr(u, "walls", ""), "field")
    scene.require_goal()
    starts = checked_cells(scene, scene.starts if starts is None else starts)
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
    memory = PATH_MEMORY if memory is None else count(memory, "memory", 1)
    buf_len = p.max_steps + 1
    if record_paths and 4 * n * buf_len > memory:
        raise LbbcError(f"record_paths: {n} paths of up to {buf_len} cells take "
                        f"{4 * n * buf_len / 2**20:.0f} MiB, more than memory={memory / 2**20:.0f} MiB; "
                        "expected record_paths=False, fewer agents or steps, or a larger memory")
    return cost, starts, p, moves, memory


class _Walk:
    """The device arrays of one :func:`plan`'s walk: every agent's state (the columns of
    :mod:`.behaviours`), the map, the field's key and the clearance, the recorded paths."""

    def __init__(self, scene, cost, starts, reachable, seed, p, moves, record):
        fdt, npdt = backend.float_types()
        n = self.n = len(starts)
        self.p, self.width, self.f64 = p, scene.shape[1], npdt == np.float64
        self.buf_len = p.max_steps + 1 if record else 1
        st = np.zeros((max(n, 1), N_INT), dtype=np.int32)
        st[:n, ROW], st[:n, COL] = starts[:, 0], starts[:, 1]
        st[:n, RNG] = seed_states(n, int(seed))
        st[:, LAST] = -1
        st[:n, STATUS] = np.where(reachable, MOVING, UNREACHABLE)
        st[n:, STATUS] = UNREACHABLE
        st[:n, STATUS][scene.kind[starts[:, 0], starts[:, 1]] == 2] = REACHED
        fs = np.zeros((max(n, 1), N_FLOAT))
        clear_map = clearance(scene)
        fs[:n, CLEAR] = clear_map[starts[:, 0], starts[:, 1]]
        fs[:n, BEST] = cost[starts[:, 0], starts[:, 1]]
        self.kind = backend.to_device(np.ascontiguousarray(scene.kind), ti.u8)
        self.moves = moves_of(self.kind, moves)
        self.cost = backend.to_device(cost.astype(npdt), fdt)
        self.clear = backend.to_device(clear_map.astype(npdt), fdt)
        self.st, self.fs = backend.to_device(st, ti.i32), backend.to_device(fs.astype(npdt), fdt)
        self.path_cells = ti.ndarray(ti.i32, shape=(max(n, 1), self.buf_len))
        self.moving = ti.ndarray(ti.i32, shape=1)
        _start(self.moves, self.cost, self.st, self.path_cells)
        ti.sync()

    def run(self, controller):
        """Launches of ``CHUNK`` steps until no agent moves or ``max_steps``: the agents'
        int and float state on the host, ``(n, ...)`` each, and the launches."""
        p, launches = self.p, 0
        arrays = WalkArrays(kind=self.kind, moves=self.moves, cost=self.cost, clear=self.clear,
                            st=self.st, fs=self.fs, paths=self.path_cells, moving=self.moving,
                            max_steps=p.max_steps, follow_steps=p.follow_steps,
                            turn_prob=p.turn_prob)
        while launches * CHUNK < p.max_steps + 1:
            self.moving.fill(0)
            _advance(arrays, CHUNK, controller, self.f64)
            launches += 1
            if self.moving.to_numpy()[0] == 0:
                break
        return (self.st.to_numpy()[:self.n], self.fs.to_numpy()[:self.n].astype(np.float64),
                launches)

    def paths(self, st):
        """Each agent's recorded cells, ``(k, 2)`` ``[row, col]``, start first."""
        flat, w = self.path_cells.to_numpy()[:self.n], self.width
        return [np.stack([c // w, c % w], axis=1)
                for c in (flat[i, :min(int(st[i, STEPS]) + 1, self.buf_len)]
                          for i in range(self.n))]


