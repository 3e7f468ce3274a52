"""Robots that see each other: every robot steps down its own goal's field, one synchronous
step at a time, and no two robots ever share a cell, swap cells or cross diagonals.

A step is PIBT (priority inheritance with backtracking, Okumura et al.) with the swap of
LaCAM3, in three kernels:

1. *Rank* (parallel, one thread per robot).  Each robot orders staying and its legal moves
   by its field's descent key, colder first (ties go to staying, then to direction order,
   so a lone robot walks exactly as :func:`.plan`'s descent).  A robot that faces another
   in a corridor where one must pass the other reverses its order: it backs away and pulls
   the other after it until there is room to pass.
2. *Resolve* (one thread, in priority order: most steps since the robot last stood on its
   goal first, ties by a random rank fixed by ``seed``).  A robot takes its best candidate
   that no robot holds next, that swaps with no robot, and whose diagonal crosses no other;
   a robot standing there inherits the priority and must move out of the way, recursively
   (an explicit stack); when it cannot, the next candidate is tried; a robot with nothing
   left stays.  The claims are marks on a cell-occupancy field, stamped with the step.
3. *Move* (parallel): every robot to its cell; arrivals, costs and progress.

PIBT is sequential by nature.  A parallel version (every robot claiming cells with
``atomic_max`` in rounds, pushes and rotations resolved between rounds) was built and
measured first: it decides a step in fewer threads' time but lets low-priority robots take
the cells that a push chain needs: it brought 66 % and 41 % of the warehouse robots home
at N = 200 and 400 (measured while building this), where this order brings 100 % and
98.5 % (``bench/results/team.md``).

``lbbc`` adds LBBC's find-slope wander where the team is deadlocked: once no robot has come
closer to its goal for half of ``patience`` steps, each robot that has not come closer for
``STALL`` steps ranks its moves in a random order, staying last, until one does.
"""

import time
import warnings
from dataclasses import dataclass, replace

import numpy as np
import taichi as ti

from .. import backend
from ..errors import LbbcError
from ..representation import descent_key, field_values, finite_cost
from ..scene import WALL
from ..scene.model import checked_cells, require_map, walls_digest
from ..scene.regions import label_regions
from ..solvers import solve_many
from ..validation import count
from ..validation import seed as check_seed
from ..validation import seconds as check_seconds
from ..validation import spread
from .behaviours import moves_of, seed_states
from . import lacam
from .conflicts import check_moves, count_conflicts, illegal_moves
from .refine import memory_bytes as refine_bytes
from .refine import plan_costs
from .refine import refine as improve
from .solo import PATH_MEMORY
from .team_rank import (ARRIVAL, BEST, COLUMNS, COST_AT, FLOAT_COLUMNS, GID, GOAL, IDLE, LENGTH,
                        LEVEL, NXT, POS, RNG, RUN_COST, STAY, WHO, _rank_all, _roomy, nd1, nd2)
from . import team_resolve
from .team_result import TeamResult

#: Seconds LaCAM's search may take by default, after PIBT alone stopped short.
TIME_LIMIT = 10.0
#: The random spread of the robots' fallback moves (:func:`.team_rank._rank`), in the
#: descent key's units (nepers of the log field: a quarter of a cell's step along a
#: corridor one cell wide, about a cell's in a room ten cells wide).
JITTER = 0.3
#: ``descent``: down the field, PIBT's pushes out of the way; ``lbbc``: and LBBC's
#: find-slope wander for the robots of a deadlocked team.
TEAM_CONTROLLERS = ("descent", "lbbc")


# arguments: launched every team step, three kernels a step; an argpack costs a CPU
# launch more than plain arguments (bench/results/argpack-cpu.md).
@ti.kernel
def _move(near: nd2, moves: nd2, occ: nd1, robot: nd2, robotf: nd2, paths: nd2, counts: nd1,
          walked: nd1, snapshot: ti.i32, step: ti.i32, cap: ti.i32, record: ti.template(),
          serial: ti.template()):
    """Every robot to its next cell, in parallel: leave, then enter; arrivals, costs and
    the progress counters (``counts``: robots on their goals, robots that came closer), on
    one thread where ``serial`` (the CPU: no contended atomics; a device's serial loop ends
    early past 65,535 passes on lavapipe).  ``snapshot``: first each robot's length walked
    into ``walked`` (where a robot came closer the step before).  ``near``: the keys around
    each robot, as the ranking read them (:func:`.team_rank._rank`)."""
    w = moves.shape[1]
    for i in range(robot.shape[0]):
        occ[robot[i, POS]] = -1
        if snapshot != 0:
            walked[i] = robotf[i, LENGTH]
    for i in range(robot.shape[0]):
        p, q = robot[i, POS], robot[i, NXT]
        occ[q] = i
        step_cost = 1.0
        if q != p:
            dr, dc = q // w - p // w, q % w - p % w
            step_cost = ti.select(dr != 0 and dc != 0, ti.sqrt(2.0), 1.0)
            robotf[i, LENGTH] += step_cost
            robot[i, POS] = q
        robotf[i, RUN_COST] += step_cost
        if ti.static(record):
            paths[step + 1, i] = q
        v = near[i, STAY]
        if q != p:
            v = near[i, team_resolve._direction(p, q, w)]
        if q == robot[i, GOAL]:
            if robot[i, ARRIVAL] < 0:
                robot[i, ARRIVAL] = step + 1
                robotf[i, COST_AT] = robotf[i, RUN_COST]
            robot[i, LEVEL] = 0
            robot[i, IDLE] = 0
            robotf[i, BEST] = v
        else:
            robot[i, ARRIVAL] = -1
            robot[i, LEVEL] = ti.min(robot[i, LEVEL] + 1, cap)
            if p == robot[i, GOAL]:
                robotf[i, BEST] = v                     # pushed off its goal: closer counts anew
            if v < robotf[i, BEST]:
                robotf[i, BEST] = v
                robot[i, IDLE] = 0
            else:
                robot[i, IDLE] += 1
    ti.loop_config(serialize=serial)
    for i in range(robot.shape[0]):
        if robot[i, ARRIVAL] >= 0:
            counts[0] += 1
        elif robot[i, IDLE] == 0:
            counts[1] += 1


def _checked_fields(scene, fields, goals, gid, distinct):
    """One field per distinct goal from ``fields`` (one per robot), each checked: of the
    scene's walls (where the field knows them), in its shape and lowest (as a descent key)
    on its robot's goal, every robot's field; otherwise a one-line error naming the
    robot."""
    fields = list(fields)
    if len(fields) != len(goals):
        raise LbbcError(f"fields: expected one per robot ({len(goals)}), got {len(fields)}")
    open_ = scene.kind != WALL
    seen, mine = {}, walls_digest(scene)                # the map's walls, hashed once
    for i, res in enumerate(fields):
        if id(res) not in seen:
            key = descent_key(*field_values(res))
            if key.shape != scene.shape:
                raise LbbcError(f"fields[{i}]: expected shape {scene.shape}, got {key.shape}")
            require_map(scene, getattr(res, "walls", ""), f"fields[{i}]", mine=mine)
            with np.errstate(invalid="ignore"):
                low = np.where(open_ & ~np.isnan(key), key, np.inf)
            seen[id(res)] = (low, np.unravel_index(int(np.argmin(low)), key.shape))
        low, at = seen[id(res)]
        r, c = (int(v) for v in goals[i])
        if not low[r, c] <= low[at]:
            raise LbbcError(f"fields[{i}]: its lowest value is at [{at[0]}, {at[1]}], not at robot "
                            f"{i}'s goal [{r}, {c}]; expected a field solved for that goal")
    return [fields[int(np.flatnonzero(gid == g)[0])] for g in range(distinct)]


@dataclass(frozen=True)
class TeamOptions:
    """How a team is planned: :func:`plan_together`'s keywords (``None``: from the scene),
    :meth:`resolved` to the values a :class:`Team` runs with, each checked."""

    controller: str = "descent"
    max_steps: int = None
    seed: int = 0
    patience: int = None
    record_paths: bool = True
    memory: int = None
    progress: object = None
    complete: bool = True
    time_limit: float = None
    priorities: object = None
    refine: bool = False
    moves: int = 8
    jitter: float = None

    def resolved(self, shape):
        """These options with the scene's defaults filled in, each checked (a one-line
        :class:`LbbcError` naming the first bad one)."""
        if self.controller not in TEAM_CONTROLLERS:
            raise LbbcError(f"controller: unknown controller {self.controller!r}; expected one "
                            f"of {', '.join(TEAM_CONTROLLERS)}")
        h, w = shape
        check_seed(self.seed)
        return replace(
            self, moves=check_moves(self.moves),
            jitter=JITTER if self.jitter is None else spread(self.jitter, "jitter"),
            time_limit=(TIME_LIMIT if self.time_limit is None
                        else check_seconds(self.time_limit, "time_limit")),
            max_steps=8 * (h + w) if self.max_steps is None else count(self.max_steps,
                                                                       "max_steps", 1),
            patience=h + w if self.patience is None else count(self.patience, "patience", 1),
            memory=PATH_MEMORY if self.memory is None else count(self.memory, "memory", 1))


def plan_together(scene, starts, goals, *, controller="descent", fields=None, max_steps=None,
                  seed=0, patience=None, record_paths=True, memory=None, progress=None,
                  complete=True, time_limit=None, priorities=None, refine=False, moves=8,
                  jitter=None, **solve_options):
    """Step every robot toward its own goal, one cell per step, never two on one cell.

    Parameters
    ----------
    scene : Scene
        Its walls (its own goal, if any, is not used).
    starts, goals : array-like (n, 2) of integer (row, col)
        Robot ``i`` starts on ``starts[i]`` (distinct free cells) and heads for
        ``goals[i]`` (free cells; robots that share a goal share its field, but only one
        can stand on it).
    controller : {"descent", "lbbc"}
        See :data:`TEAM_CONTROLLERS`.
    fields : sequence of SolveResult, optional
        One per robot, each solved for that robot's goal (default: :func:`.solve_many` over
        the distinct goals, with ``**solve_options``).
    max_steps : int >= 1, optional
        Synchronous steps of PIBT at most (default ``8 * (H + W)``): then
        ``status="timeout"`` with ``complete=False``, LaCAM's search from there otherwise.
    seed : int in [0, 2^63)
        The tie-breaking ranks and ``lbbc``'s wander.
    patience : int >= 1, optional
        Steps in which no robot comes closer to its goal before the team is ``stuck``
        (default ``H + W``).
    record_paths : bool
        Keep every step: ``4 * n * (max_steps + 1)`` bytes, counted in ``memory``.
    memory : int, optional
        Bytes the paths and the fields' descent keys may take together (default 1 GiB).
    progress : callable, optional
        ``progress(step, robots_home)`` after every step.
    complete : bool
        Where PIBT alone stops short of bringing every robot that can reach its goal home
        (``stuck``, ``livelock`` or ``max_steps``), go on from there with LaCAM's search
        (:mod:`.lacam`): it finds a plan whenever one exists (every robot ``reached``),
        proves there is none (``unsolvable``), or runs out of ``time_limit``
        (``timeout``).  ``False``: PIBT alone.  Robots that share a goal cannot all stand
        on it: the search is then skipped.
    time_limit : float > 0, optional
        Seconds the search (and the refinement) may take (default ``TIME_LIMIT``).
    refine : bool
        When every robot got home, spend what remains of ``time_limit`` lowering the plan's
        sum of costs by large-neighbourhood search (:mod:`.refine`): the cost never rises,
        and ``TeamResult.refinement`` holds it over time.  Needs recorded paths and distinct
        goals (else nothing is refined); its arrays count in ``memory`` (where they do not
        fit: a ``RuntimeWarning``, and the plan unrefined).  On the CPU backend only (off it:
        a ``RuntimeWarning``, and the plan unrefined: on lavapipe its serial kernel was cut
        short, and a warehouse plan of 200 robots came back unrefined without a word).
    moves : {8, 4}
        The model: 8 (a step to any of the 8 neighbours, a diagonal cutting no wall's
        corner, crossing no other; it costs sqrt 2) or 4, the MAPF field's own (up, down,
        left, right or wait, each costing 1; vertex and swap conflicts).  The fields are
        the same (the 5-point stencil is 4-connected); the descent, PIBT, the swap, LaCAM's
        search and the refinement take only the model's moves.
    jitter : float >= 0, optional
        The random spread of each robot's fallback moves, in the descent key's units
        (default :data:`JITTER`): its coldest move comes first, as a lone robot's descent,
        and the others, taken where that one is held or the robot is pushed, by their keys
        plus a random ``[0, jitter)`` drawn each step (by ``seed``), so that robots cannot
        push each other back and forth along one line for ever.  0: the fallbacks by their
        keys alone, as before (a livelock that LaCAM's search must then break).
    priorities : array-like (n,) of int >= 0, optional
        Each robot's PIBT priority level to start from (default 0: none has waited): a
        caller that plans in windows (:func:`.plan_lifelong`) carries how long each robot
        has waited, so that no robot is left behind for ever.

    Returns
    -------
    TeamResult

    Notes
    -----
    A step is PIBT, priority inheritance with backtracking (Okumura, Machida, Défago and
    Tamura, "Priority inheritance with backtracking for iterative multi-agent path
    finding", AI Journal 2022), with the swap of LaCAM3 (Okumura, "Engineering LaCAM*",
    AAMAS 2024) for two robots head-on in a corridor.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(16).outer_wall().build()
    >>> team = lt.plan_together(scene, starts=[(2, 2), (13, 13)], goals=[(13, 13), (2, 2)])
    >>> team.success, team.total_conflicts
    (True, 0)
    """
    options = TeamOptions(controller=controller, max_steps=max_steps, seed=seed,
                          patience=patience, record_paths=record_paths, memory=memory,
                          progress=progress, complete=complete, time_limit=time_limit,
                          priorities=priorities, refine=refine, moves=moves, jitter=jitter)
    team = Team(scene, starts, goals, options, fields=fields, **solve_options)
    team.walk()
    team.search()
    team.refine()
    return team.result()


class Team:
    """One team's plan, in the order of its life: set up (the robots and options checked,
    the fields solved, the device arrays made), :meth:`walk` (PIBT's synchronous steps),
    :meth:`search` (LaCAM's, where PIBT stopped short), :meth:`refine`, :meth:`result`.
    Its robots are stepped grouped by goal and by cell (each field's memory stays hot):
    ``order`` takes the caller's robots to that order, ``inv`` back; the ranks and random
    states follow the robot, so the order changes no result."""

    def __init__(self, scene, starts, goals, options, *, fields=None, **solve_options):
        self.options = o = options.resolved(scene.shape)
        self.scene, (h, w) = scene, scene.shape
        self.starts, self.goals = _checked_robots(scene, starts, goals)
        n = self.n = len(self.starts)
        self.fdt, self.npdt = backend.float_types()
        codes = self.starts[:, 0] * w + self.starts[:, 1]
        self.gcodes = self.goals[:, 0] * w + self.goals[:, 1]
        self.distinct, self.gid = np.unique(self.gcodes, return_inverse=True)
        self.need = (4 * n * (o.max_steps + 1) * o.record_paths
                     + len(self.distinct) * h * w * self.npdt().itemsize)
        if self.need > o.memory:
            raise LbbcError(f"memory: {len(self.distinct)} goal fields and {n} paths of up to "
                            f"{o.max_steps + 1} steps take {self.need / 2**20:.0f} MiB, more "
                            f"than memory={o.memory / 2**20:.0f} MiB; expected fewer goals, "
                            "robots or steps, record_paths=False, or a larger memory")
        self.t_start = time.perf_counter()
        self.cost = self._costs(fields, solve_options)
        labels = label_regions(scene)
        self.reachable = (labels[self.starts[:, 0], self.starts[:, 1]]
                          == labels[self.goals[:, 0], self.goals[:, 1]])
        self.order = np.lexsort((codes, self.gid))
        self.inv = np.argsort(self.order)
        levels = np.zeros(n, dtype=np.int64)
        if o.priorities is not None:
            levels = np.asarray(o.priorities, dtype=np.int64).reshape(-1)
            if levels.shape != (n,) or (levels < 0).any():
                raise LbbcError(f"priorities: expected {n} integers >= 0, one per robot")
        self.cap = o.max_steps + int(levels.max(initial=0))
        order = self.order
        self.state = _State(scene, self.cost, codes[order], self.gcodes[order], self.gid[order],
                            np.random.default_rng(o.seed).permutation(n)[order],
                            seed_states(n, int(o.seed))[order], self.cap, o.record_paths,
                            self.npdt, self.fdt, levels[order], o.max_steps, o.moves, o.jitter)
        self.home = self.reachable[order]
        self.already_home = bool(np.all((codes == self.gcodes)[self.reachable]))
        ti.sync()
        self.setup = time.perf_counter() - self.t_start
        self.searched, self.refinement, self.flat = None, (), None

    def _costs(self, fields, solve_options):
        """Each distinct goal's descent key, ``(goals, H, W)``: of ``fields`` (checked), or
        of :func:`.solve_many`'s fields with ``solve_options``."""
        scene, (h, w) = self.scene, self.scene.shape
        if fields is None:
            solved = solve_many(scene, [(int(c // w), int(c % w)) for c in self.distinct],
                                **solve_options)
        else:
            if solve_options:
                raise LbbcError(f"{sorted(solve_options)[0]}: a solve option beside fields=; "
                                "expected one or the other")
            solved = _checked_fields(scene, fields, self.goals, self.gid, len(self.distinct))
        cost = np.empty((len(self.distinct), h, w), dtype=self.npdt)
        for g, res in enumerate(solved):
            cost[g] = finite_cost(descent_key(*field_values(res)), self.npdt)
        return cost

    def walk(self):
        """PIBT's synchronous steps until every robot that can is home (``done``), none came
        closer for ``patience`` steps (``stuck``) or ``max_steps`` (``timeout``)."""
        o, state, n = self.options, self.state, self.n
        self.t0 = time.perf_counter()
        patience_left, step, how = o.patience, 0, "timeout"
        uncontended = 0                       # robot-steps the parallel pass moved
        want = int(self.reachable.sum())
        if self.already_home:                 # home already: no step to take
            how = "done"
        improved = False          # state.walked: each robot's length when one last came closer
        while how != "done" and step < o.max_steps:
            state.step(step, self.cap, o.controller == "lbbc" and 2 * patience_left <= o.patience,
                       o.record_paths, improved)
            step += 1
            at_goal, improved, alone = (int(v) for v in backend.host(state.counts))
            uncontended += int(alone)
            if o.progress is not None:
                o.progress(step, int(at_goal))
            if at_goal == n or (at_goal >= want and _reachable_home(state, self.home)):
                how = "done"
                break
            patience_left = o.patience if improved else patience_left - 1
            if patience_left == 0:
                how = "stuck"
                break
        self.how, self.step, self.stepped, self.uncontended = how, step, step, uncontended
        self.length = state.column("length").astype(np.float64)
        walked = self.length if improved else backend.host(state.walked)
        self.moving = (self.length > walked)[self.inv]             # moved since: a livelock
        self.arrival = state.column("arrival").astype(np.int64)
        self.cost_at = state.column("cost_at").astype(np.float64)
        self.run_cost = state.column("run_cost").astype(np.float64)
        if o.record_paths:
            self.flat = state.paths.to_numpy()[:step + 1].astype(np.int64)

    def search(self):
        """Where PIBT stopped short of bringing home every robot that can get there, LaCAM's
        search on from there (``complete``; robots that share a goal: none); then the robots'
        arrivals, costs and lengths back in the caller's order, and the first plan's time."""
        o = self.options
        if self.how != "done" and o.complete and self.reachable.any() \
                and len(self.distinct) == self.n:
            self._search()
        self.arrival, self.cost_at, self.run_cost, self.length = (
            a[self.inv] for a in (self.arrival, self.cost_at, self.run_cost, self.length))
        self.first_plan = time.perf_counter() - self.t_start   # the fields and set-up included

    def _search(self):
        o, order, w = self.options, self.order, self.scene.shape[1]
        self.searched, configs, _ = lacam.search(
            self.state, self.gcodes[order], self.home, self.state.moves.to_numpy(), self.cost,
            self.gid[order], w, stamp=self.step + 1, time_limit=o.time_limit, cap=self.cap,
            node_budget=max(1, (o.memory - self.need) // (8 * self.n + lacam.NODE_OVERHEAD)))
        more = configs[1:]
        if len(more):
            self.arrival, self.cost_at, self.run_cost, self.length = _walk_on(
                configs, self.step, w, self.gcodes[order], self.arrival, self.cost_at,
                self.run_cost, self.length)
            self.step += len(more)
            if o.record_paths:
                self.flat = np.concatenate([self.flat, more])

    def refine(self):
        """With ``refine``, where every robot got home: the plan's sum of costs lowered in
        what remains of ``time_limit`` (:func:`.refine.refine`), else a warning why not."""
        o, order, inv = self.options, self.order, self.inv
        if not (o.refine and o.record_paths and len(self.distinct) == self.n
                and (self.arrival >= 0).all()):
            return
        h, w = self.scene.shape
        more = refine_bytes(self.flat, self.gcodes[order], w, h * w)
        if not self.state.serial:
            warnings.warn(f"refine: the refinement runs on the cpu backend only (its cheapest-"
                          f"path kernel is one serial launch a robot, which the "
                          f"{backend.current()[0]} backend may end early); the plan is "
                          "returned unrefined", RuntimeWarning, stacklevel=3)
        elif more > o.memory - self.need:
            warnings.warn(f"refine: the plan's refinement would take {more / 2**20:.0f} MiB, "
                          f"more than the {max(o.memory - self.need, 0) / 2**20:.0f} MiB "
                          "memory= leaves; the plan is returned unrefined", RuntimeWarning,
                          stacklevel=3)
        else:
            flat, self.refinement = improve(
                self.flat[:, inv], self.gcodes, self.state.moves.to_numpy().ravel(), w,
                seconds=o.time_limit - (time.perf_counter() - self.t0), seed=o.seed)
            self.flat, self.step = flat[:, order], len(flat) - 1
            self.arrival, cost_run, self.length = plan_costs(flat, self.gcodes, w)
            self.cost_at = self.run_cost = cost_run

    def result(self):
        """The :class:`.TeamResult`, its paths checked by :mod:`.conflicts` (the independent
        check): a plan with a conflict or an illegal move is an error, not a result."""
        o, n, w = self.options, self.n, self.scene.shape[1]
        seconds = time.perf_counter() - self.t0
        status = ["reached" if a >= 0 else "unreachable" if not ok   # (after "solved": none)
                  else self.searched if self.searched else "timeout" if self.how == "timeout"
                  else "livelock" if m else "stuck"
                  for a, ok, m in zip(self.arrival, self.reachable, self.moving)]
        paths = np.empty((0, n, 2), dtype=np.int64)
        conflicts = None
        if o.record_paths:
            flat = self.flat[:, self.inv]
            paths = np.stack([flat // w, flat % w], axis=-1)
            conflicts = count_conflicts(paths)            # the independent check, and a guard
            wrong = sum(conflicts.values()) + len(illegal_moves(self.scene, paths, o.moves))
            if wrong:
                raise LbbcError(f"team: the plan on the {backend.current()[0]} backend has "
                                f"{wrong} conflicts or illegal moves; it is not returned")
        contended = (1.0 - self.uncontended / (n * self.stepped)
                     if self.stepped and team_resolve.UNCONTENDED_FIRST else float("nan"))
        return TeamResult(paths=paths, status=status, arrival=self.arrival, length=self.length,
                          cost=np.where(self.arrival >= 0, self.cost_at, self.run_cost),
                          steps=self.step, conflicts=conflicts, starts=self.starts,
                          goals=self.goals, seconds=seconds, setup_seconds=self.setup,
                          controller=o.controller, seed=int(o.seed),
                          refinement=tuple(self.refinement), moves=o.moves, scene=self.scene,
                          first_plan_seconds=self.first_plan, contended=contended)


def _checked_robots(scene, starts, goals):
    """``starts`` and ``goals`` as ``(n, 2)`` int64 arrays: free cells, one goal per start,
    the starts distinct, at least one robot and no more than the free cells."""
    name = scene.name or "scene"
    starts = checked_cells(scene, starts)
    goals = checked_cells(scene, goals, key="goals")
    n, free = len(starts), int(np.count_nonzero(scene.kind != WALL))
    if n == 0:
        raise LbbcError(f"{name}: starts: none given; expected at least one robot")
    if n > free:
        raise LbbcError(f"{name}: starts: {n} robots on {free} free cells; expected at most {free}")
    if len(goals) != n:
        raise LbbcError(f"{name}: goals: expected one per start ({n}), got {len(goals)}")
    codes = starts[:, 0] * scene.shape[1] + starts[:, 1]
    uniq, first, counts_ = np.unique(codes, return_index=True, return_counts=True)
    if (counts_ > 1).any():
        dup = int(np.flatnonzero(codes == uniq[counts_ > 1][0])[1])
        orig = int(first[counts_ > 1][0])
        raise LbbcError(f"{name}: starts[{dup}]: {starts[dup].tolist()} repeats starts[{orig}]; "
                        "expected distinct cells, one robot each")
    return starts, goals


def _walk_on(configs, step, w, goals, arrival, cost_at, run_cost, length):
    """Each robot's ``arrival``, ``cost_at``, ``run_cost`` and ``length`` after it walks on
    through ``configs`` (cells as codes, the first where it stood at ``step``), by the
    rules of the team's own moves: a step costs 1, a diagonal one sqrt 2; the arrival is
    the step from which it stays on its goal."""
    src, dst = configs[:-1], configs[1:]
    diag = (np.abs(dst // w - src // w) == 1) & (np.abs(dst % w - src % w) == 1)
    step_cost = np.where(diag, np.sqrt(2.0), 1.0)
    moved = src != dst
    length = length + (step_cost * moved).sum(axis=0)
    run = run_cost + np.cumsum(step_cost, axis=0)              # after each further step
    away = configs != goals                                    # (T' + 1, n)
    last_away = np.where(away.any(axis=0),
                         len(configs) - 1 - np.argmax(away[::-1], axis=0), -1)
    home = ~away[-1]
    stayed = home & (last_away < 0)                            # home all along the search
    new_arrival = np.where(stayed, arrival, np.where(home, step + last_away + 1, -1))
    at = np.clip(last_away, 0, len(run) - 1)
    new_cost_at = np.where(stayed, cost_at, run[at, np.arange(configs.shape[1])])
    return new_arrival, new_cost_at, run[-1], length


def _reachable_home(state, reachable):
    """Whether every robot that can reach its goal stands on it."""
    return bool(np.all(state.column("arrival")[reachable] >= 0))


class _State:
    """The device arrays of one team."""

    def __init__(self, scene, cost, codes, gcodes, gid, rank, rng, cap, record, npdt, fdt,
                 levels, max_steps, model=8, jitter=0.0):
        h, w = scene.shape
        n = len(codes)

        def dev(a, dt):
            return backend.to_device(np.ascontiguousarray(a), dt)

        def zeros(shape, dt, value=0):
            a = ti.ndarray(dt, shape=shape)
            a.fill(value)
            return a

        kind = dev(scene.kind, ti.u8)
        moves = moves_of(kind, model)
        occ = np.full(h * w, -1, dtype=np.int32)
        occ[codes] = np.arange(n, dtype=np.int32)
        who = np.empty(n, dtype=np.int32)
        who[rank] = np.arange(n, dtype=np.int32)
        at_goal = codes == gcodes
        best = cost.reshape(len(cost), -1)[gid, codes]
        self.paths = zeros((max_steps + 1 if record else 1, n), ti.i32)
        if record:
            self.paths.from_numpy(np.concatenate([codes[None].astype(np.int32),
                                                  np.zeros((max_steps, n), np.int32)]))
        robot = np.zeros((n, len(COLUMNS)), dtype=np.int32)     # the columns of team_rank
        robot[:, POS], robot[:, GID], robot[:, GOAL] = codes, gid, gcodes
        robot[:, ARRIVAL] = np.where(at_goal, 0, -1)
        robot[:, LEVEL] = np.where(at_goal, 0, levels)
        robot[:, WHO] = who                          # robot by rank: PIBT's tie-break order
        robot[:, RNG] = rng
        robotf = np.zeros((n, len(FLOAT_COLUMNS)), dtype=npdt)
        robotf[:, BEST] = best
        self.robot, self.robotf = dev(robot, ti.i32), dev(robotf, fdt)
        # robots on goals, came closer, moved uncontended; lengths at the last snapshot
        self.counts = backend.kernel_array(np.zeros(3), np.int32)
        self.walked = backend.kernel_array(np.zeros(n), npdt)
        self.serial = backend.current()[0] == "cpu"     # else resolved in launches, checked
        scratch = not self.serial or team_resolve.UNCONTENDED_FIRST     # the claims' owners
        self.claims = zeros((4, h * w if scratch else 1), ti.i32, -1)
        self.settled = zeros(n, ti.i32)
        self.progress, self.checked = zeros(1, ti.i32), zeros(1, ti.i32)  # PIBT's next root, a check
        self.cost, self.moves = backend.kernel_array(cost, npdt), moves
        self.roomy = ti.ndarray(ti.u8, shape=scene.shape)
        _roomy(moves, self.roomy)
        self.occ = dev(occ, ti.i32)
        self.onext, self.bnext = zeros(h * w, ti.i32), zeros(h * w, ti.i32)
        self.cand, self.near = zeros((n, 9), ti.i32), zeros((n, 9), fdt)
        self.hist = zeros(cap + 2, ti.i32)          # one bucket per priority level
        self.fixed = zeros(n, ti.i32, -1)           # no robot's next cell fixed beforehand
        self.jitter = float(jitter)                 # the fallbacks' random order (_rank)

    def column(self, name):
        """One column of the robots' state on the host: ``"arrival"``, ``"length"``, ..."""
        key = name.upper()
        if key in COLUMNS:
            return self.robot.to_numpy()[:, COLUMNS.index(key)]
        return self.robotf.to_numpy()[:, FLOAT_COLUMNS.index(key)]

    def resolve(self, stamp):
        """Every robot's next cell (column ``NXT``): :func:`.team_resolve.resolve`."""
        team_resolve.resolve(self, stamp)

    def step(self, step, cap, wander, record, snapshot=False):
        """One synchronous step: rank (parallel), PIBT (serial), move (parallel);
        ``snapshot``: each robot's length walked into ``walked`` first."""
        self.counts.fill(0)                         # (a numpy array on the CPU: no copies)
        _rank_all(self.cost, self.moves, self.roomy, self.occ, self.cand, self.near, self.robot,
                  int(wander), self.jitter)
        self.resolve(step + 1)
        _move(self.near, self.moves, self.occ, self.robot, self.robotf, self.paths, self.counts,
              self.walked, int(snapshot), step, cap, record, self.serial)
