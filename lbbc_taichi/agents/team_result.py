"""What a team's plan returns (:func:`.team.plan_together`)."""

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class TeamResult:
    """The synchronous paths of a team and how each robot fared.

    Attributes
    ----------
    paths : ndarray (T+1, n, 2) int, ``[row, col]`` of every robot at every step (an empty
        ``(0, n, 2)`` array when paths were not recorded)
    status : list of str (``reached``: on its goal at the end; when no robot came closer for
        ``patience`` steps, ``livelock`` for a robot that kept moving in them and ``stuck``
        for one that stood still; ``timeout``: ``max_steps`` ran out; ``unreachable``: no
        path joins its start to its goal)
    arrival : ndarray of int (the step from which the robot stays on its goal; -1 if not)
    length : ndarray of float (octile length of each robot's moves)
    cost : ndarray of float (per robot, each step up to its arrival: 1 for a wait or an
        orthogonal move, sqrt 2 for a diagonal; a robot not on its goal at the end counts
        every step)
    steps : int (synchronous steps run: the makespan when ``success``)
    conflicts : dict of {"vertex", "swap", "cross"} -> int, from :mod:`.conflicts`'
        independent check of ``paths`` (``None`` when paths were not recorded)
    starts, goals : ndarray (n, 2)
    seconds : float (stepping, the search and the refinement; the fields and set-up apart in
        ``setup_seconds``)
    refinement : tuple of (seconds, sum of costs): the plan's cost before refinement, then
        after each improvement, seconds counted from its start (empty: not refined)
    contended : float (the share of the synchronous steps' robot moves that the serial
        resolution decided, where :data:`.team_resolve.UNCONTENDED_FIRST` moved the rest in
        a parallel pass; NaN where it is off)
    moves : int (the model the plan is on: 8, or 4 for the MAPF field's up, down, left,
        right and wait)
    scene : Scene (the map it was planned on, for :attr:`lower_bound`)
    first_plan_seconds : float (from the call to the plan before any refinement: the
        fields, set-up, steps and search)
    """

    paths: np.ndarray
    status: list
    arrival: np.ndarray
    length: np.ndarray
    cost: np.ndarray
    steps: int
    conflicts: dict
    starts: np.ndarray
    goals: np.ndarray
    seconds: float
    setup_seconds: float
    controller: str
    seed: int
    refinement: tuple = ()
    contended: float = float("nan")
    moves: int = 8
    scene: object = field(default=None, repr=False)
    first_plan_seconds: float = float("nan")

    @property
    def success(self):
        """Every robot on its goal at the end."""
        return all(s == "reached" for s in self.status)

    @property
    def reached(self):
        """Boolean array: which robots are on their goals at the end."""
        return np.array([s == "reached" for s in self.status])

    @property
    def makespan(self):
        """Steps until the last robot arrived (``steps`` when some robot never did)."""
        return int(self.arrival.max()) if self.success and len(self.arrival) else self.steps

    @property
    def sum_of_costs(self):
        """The sum of :attr:`cost`."""
        return float(self.cost.sum())

    @property
    def lower_bound(self):
        """The sum over the robots of each one's shortest path alone on the map, in the
        model's costs (:func:`.conflicts.shortest_costs`: a breadth-first search for
        ``moves`` 4, octile with no corner cut for 8); NaN where one has none."""
        from .conflicts import shortest_costs

        if self.scene is None:
            return float("nan")
        return float(shortest_costs(self.scene, self.starts, self.goals, self.moves).sum())

    @property
    def total_conflicts(self):
        """Conflicts of every kind together (``None`` when paths were not recorded)."""
        return None if self.conflicts is None else sum(self.conflicts.values())

    @property
    def robot_steps_per_second(self):
        """Robots times steps, per second of stepping."""
        return len(self.status) * self.steps / self.seconds if self.seconds > 0 else float("nan")

    def summary(self):
        """A dict of the team's figures (for ``--json`` and the bench)."""
        return {"robots": len(self.status), "success": self.success,
                "reached": int(self.reached.sum()), "makespan": self.makespan,
                "steps": self.steps, "sum_of_costs": self.sum_of_costs, "moves": self.moves,
                "conflicts": self.conflicts, "seconds": self.seconds,
                "setup_seconds": self.setup_seconds, "controller": self.controller,
                "seed": self.seed, "refinement": [list(p) for p in self.refinement],
                "contended": None if np.isnan(self.contended) else self.contended,
                "status": {s: self.status.count(s) for s in sorted(set(self.status))}}
