"""Lifelong tasks: robots that get their next goal when they finish one, never colliding.

Windowed PIBT, the League of Robot Runners' winning scheme without its neighbourhood search:
the team (:func:`.agents.plan_together`, PIBT on the device) steps toward its current goals
for at most ``window`` steps; every robot that is on its goal at the end of a window and
has stayed there (``TeamResult.arrival``) has finished its task at its arrival step and
takes the next task of the queue; the next window starts where the last one ended, so the
whole run is one collision-free path per robot.  A window ends early when every robot is
home.  Fields of new goals come from one :class:`.Planner` of the map (its set-up once, its
fields kept within its byte bound).
"""

import collections
import time
from dataclasses import dataclass

import numpy as np

from .errors import LbbcError
from .scene.model import checked_cells
from .validation import count

#: A task that has waited this many times ``H + W`` steps sends the next window to LaCAM's
#: search (``complete``), which may take at most ``JAM_SECONDS``.
JAM = 2
JAM_SECONDS = 5.0
#: Steps of a window unless the caller says otherwise: short enough that a robot that
#: arrives early waits little for its next task, long enough that a window's set-up (the
#: team's fields, the kernels' launch) is paid rarely.
WINDOW = 8
#: Bytes a task takes while it is drawn, checked and queued: 160 at the peak, measured with
#: tracemalloc over 10^6 random tasks on random-32-32-20, rounded up.
BYTES_PER_TASK = 192


@dataclass(frozen=True, eq=False)
class LifelongResult:
    """Robots served from a queue of tasks (:func:`plan_lifelong`).

    Attributes
    ----------
    tasks_done : int
        Tasks finished within ``steps``.
    throughput : float
        Tasks per step.
    service : ndarray of int
        Each finished task's steps from its assignment to its robot's arrival, in the order
        they finished.
    finished : list of (step, robot, (row, col))
        When, by whom and where each task was finished.
    paths : ndarray (steps + 1, n, 2) int or None
        Every robot's cell at every step (``record_paths``).
    conflicts : int
        Vertex, swap and crossing conflicts in ``paths`` (:func:`.team_conflicts`): 0.
    seconds_per_step : float
        Wall seconds per step, the planning of every window included.
    windows : int
        Windows planned.
    waiting : ndarray of int
        Per robot, the steps since its current task was assigned, at the end (-1: no task
        left to it): with ``service``, how long any task has waited, finished or not.
    searches : int
        Windows that went on with LaCAM's search (``complete``).
    given : list of (step, robot, (row, col))
        When, to whom and where each task was given (:meth:`open_tasks`).
    """

    tasks_done: int
    throughput: float
    service: np.ndarray
    finished: list
    paths: object
    conflicts: int
    seconds_per_step: float
    windows: int
    waiting: np.ndarray = None
    searches: int = 0
    given: list = None

    def open_tasks(self, step):
        """``(n, 2)`` float: each robot's task at ``step``, given by then and not yet
        finished (NaN where it has none: between finishing one and being given the next, or
        when the queue ran dry)."""
        n = len(self.waiting)
        out = np.full((n, 2), np.nan)
        done = np.zeros(n, dtype=np.int64)
        for t, i, _ in self.finished:
            done[i] += t <= step
        count = np.zeros(n, dtype=np.int64)
        for t, i, cell in self.given:             # in the order given: a robot's k-th task
            if t <= step:
                count[i] += 1
                if count[i] > done[i]:
                    out[i] = cell
        return out

    @property
    def longest_wait(self):
        """The longest any task has waited: finished (its service) or not (its age)."""
        return int(max(self.service.max(initial=0), self.waiting.max(initial=0)))


def _parked(here, goals, waited):
    """Distinct goals for a search: where two robots head for one cell (or one for the
    cell another stays on), the one that has waited less stays where it is this time."""
    out = list(goals)
    while True:
        owner = {}
        clash = None
        for i in sorted(range(len(out)), key=lambda i: -waited[i]):
            if out[i] in owner:
                clash = i
                break
            owner[out[i]] = i
        if clash is None:
            return out
        out[clash] = here[clash]
        if here[clash] in owner and owner[here[clash]] != clash:   # its cell is another's
            out[owner[here[clash]]] = here[owner[here[clash]]]     # goal: that one waits


def plan_lifelong(scene, starts, tasks, *, steps, window=WINDOW, controller="descent", seed=0,
                  planner=None, record_paths=True, complete=True, moves=8):
    """Serve ``tasks`` with robots from ``starts`` for ``steps`` steps.

    Parameters
    ----------
    scene : Scene
        The map (its goal, if any, is not used).
    starts : array-like (n, 2)
        Distinct free cells.
    tasks : array-like (k, 2), or a list of n such lists
        A queue of goal cells, each given to the next robot that finishes its task (the
        first ``n`` to the robots, in order); or one queue per robot.
    steps : int >= 1
    window : int >= 1
        Steps planned together before the robots that arrived take their next task.
    controller, seed
        As for :func:`.agents.plan_together`.
    planner : Planner, optional
        The map's set-up (default: a new one of ``scene``); one of another map's walls is
        refused in one line.
    moves : {8, 4}
        The team's model (:func:`.agents.plan_together`): 4 is the MAPF field's up, down,
        left, right or wait.
    complete : bool
        Once a task has waited ``JAM`` times ``H + W`` steps (robots jammed in an aisle,
        which PIBT alone may never untangle), the window goes on with LaCAM's search
        (:func:`.agents.plan_together`, ``complete=True``, at most ``JAM_SECONDS``) until
        every robot stands on its current goal.  ``False``: PIBT windows only.

    Returns
    -------
    LifelongResult
    """
    from .agents import team_conflicts
    from .agents.conflicts import check_moves

    name = scene.name or "scene"
    steps = count(steps, "steps", 1)
    window = count(window, "window", 1)
    moves = check_moves(moves)
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    n = len(starts)
    if n == 0:
        raise LbbcError(f"{name}: starts: none given; expected at least one robot")
    queue = _Tasks(scene, tasks, n)
    planner = _checked_planner(scene, planner)
    here = [tuple(int(v) for v in s) for s in starts]
    queue.start(here)
    recorded = [np.asarray(here)[None]] if record_paths else None
    t, windows, searches = 0, 0, 0
    t0 = time.perf_counter()
    jam = JAM * sum(scene.shape)
    while t < steps:
        span = min(window, steps - t)
        waited = [0 if a is None else t - a for a in queue.assigned]    # PIBT's priorities
        search = complete and max(waited) >= jam
        searches += search
        team = planner.team(here, _parked(here, queue.goals, waited) if search else queue.goals,
                            controller=controller, seed=seed + windows, max_steps=span,
                            record_paths=True, complete=search, time_limit=JAM_SECONDS,
                            priorities=waited, moves=moves)
        windows += 1
        ran = max(int(team.steps), 1)
        if search:                 # the search's plan up to the jammed robots' arrivals
            jammed = [i for i in range(n) if waited[i] >= jam and team.arrival[i] >= 0]
            if jammed:
                ran = max(1, min(ran, max(int(team.arrival[i]) for i in jammed)))
        path = team.paths
        if len(path) < ran + 1:                               # nobody moved: one wait
            path = np.concatenate([path, path[-1:]])
        if record_paths:
            recorded.append(path[1:ran + 1])
        here = [tuple(int(v) for v in c) for c in path[ran]]
        queue.arrivals(team.arrival, here, t, ran, steps)
        t += ran
    seconds = time.perf_counter() - t0
    paths = np.concatenate(recorded)[:steps + 1] if record_paths else None
    conflicts = (sum(len(v) for v in team_conflicts(paths).values())
                 if paths is not None else 0)
    queue.finished.sort()
    return LifelongResult(tasks_done=len(queue.finished), throughput=len(queue.finished) / steps,
                          service=np.asarray(queue.service, dtype=np.int64),
                          finished=queue.finished, paths=paths, conflicts=conflicts,
                          seconds_per_step=seconds / steps, windows=windows,
                          waiting=np.array([-1 if a is None else max(0, min(t, steps) - a)
                                            for a in queue.assigned], dtype=np.int64),
                          searches=searches, given=queue.given)


def _checked_planner(scene, planner):
    """``planner``, a :class:`.Planner` of ``scene``'s map (default: a new one)."""
    from .planner import Planner

    if planner is None:
        return Planner(scene)
    if not isinstance(planner, Planner):
        raise LbbcError(f"{scene.name or 'scene'}: planner: expected a Planner of the map, got "
                        f"{type(planner).__name__}")
    planner.require_map(scene)
    return planner


class _Tasks:
    """The tasks' queue (one shared, or one a robot) and what each robot does: its goal
    (its task's cell, or where it stands when it has none), the step it got it
    (``assigned``; ``None``: none), and the record of tasks given and finished."""

    def __init__(self, scene, tasks, n):
        per_robot = isinstance(tasks, (list, tuple)) and len(tasks) == n and len(tasks) > 0 \
            and all(np.asarray(t).ndim == 2 for t in tasks)

        def cells(queue, key):             # in the grid and free, or one line naming the cell
            return collections.deque(map(tuple, checked_cells(scene, queue, key=key).tolist()))

        self.queues = ([cells(t, f"tasks[{i}]") for i, t in enumerate(tasks)] if per_robot
                       else None)
        self.shared = None if per_robot else cells(tasks, "tasks")
        self.goals, self.assigned, self.given = [], [], []
        self.finished, self.service = [], []

    def _next(self, i):
        queue = self.queues[i] if self.queues is not None else self.shared
        return queue.popleft() if queue else None

    def start(self, here):
        """Each robot's first task, at step 0."""
        for i, cell in enumerate(here):
            task = self._next(i)
            self.goals.append(task if task is not None else cell)
            self.assigned.append(0 if task is not None else None)
            if task is not None:
                self.given.append((0, i, task))

    def arrivals(self, arrival, here, t, ran, steps):
        """After a window from step ``t`` of ``ran`` steps: each robot with a task that stands
        on its goal (arrived at ``t + arrival``, within the run's ``steps``) has finished it
        and takes its next."""
        for i in range(len(here)):
            if self.assigned[i] is None or not 0 <= arrival[i] <= ran or here[i] != self.goals[i]:
                continue
            done_at = t + int(arrival[i])
            if done_at > steps:                     # after the run (a search went on)
                continue
            self.finished.append((done_at, i, self.goals[i]))
            self.service.append(done_at - self.assigned[i])
            task = self._next(i)
            self.goals[i] = task if task is not None else here[i]
            self.assigned[i] = t + ran if task is not None else None
            if task is not None:
                self.given.append((t + ran, i, task))
