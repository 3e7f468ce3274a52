"""The share of cells from which plain descent reaches the goal, for every cell at once.

Each cell's descent successor is the plain-descent step (``behaviours.coldest``,
strictly colder, no corner cutting) or the cell itself where descent stops.
Pointer doubling then follows every walk at once: after ``k`` rounds each cell
points ``2^k`` steps ahead, so ``log2(cells)`` rounds reach every walk's end.
"""

import numpy as np
import taichi as ti

from .. import backend
from ..representation import descent_key, field_values, finite_cost
from ..scene import FREE, GOAL
from .behaviours import coldest, d_col, d_row, legal_moves
from .streamline import curve_statuses
from ..scene.regions import goal_connected

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


@ti.kernel
def _successors(kind: nd2, moves: nd2, cost: nd2, succ: nd1):
    w = kind.shape[1]
    for r, c in kind:
        nxt = r * w + c
        if kind[r, c] == FREE:
            d, v = coldest(moves, cost, r, c)
            if d >= 0 and v < cost[r, c]:
                nxt = (r + d_row(d)) * w + c + d_col(d)
        succ[r * w + c] = nxt


@ti.kernel
def _double(succ: nd1, out: nd1):
    for i in succ:
        out[i] = succ[succ[i]]


def descent_ends(scene, field, representation=None):
    """The cell (flat index) where plain descent from each cell stops."""
    backend.require()
    fdt, npdt = backend.float_types()
    cost = finite_cost(descent_key(*field_values(field, representation)), npdt)
    kind = backend.to_device(np.ascontiguousarray(scene.kind), ti.u8)
    moves = ti.ndarray(ti.u8, shape=scene.shape)
    legal_moves(kind, moves)
    c = backend.to_device(cost.astype(npdt), fdt)
    a = ti.ndarray(ti.i32, shape=scene.kind.size)
    b = ti.ndarray(ti.i32, shape=scene.kind.size)
    _successors(kind, moves, c, a)
    for _ in range(max(1, int(np.ceil(np.log2(scene.kind.size))))):
        _double(a, b)
        a, b = b, a
    return a.to_numpy().reshape(scene.shape)


def percent_valid(scene, field, representation=None, regions=None, smooth=False):
    """Percent of the free cells connected to the goal whose descent walk reaches it (with
    ``smooth``, whose streamline does, :func:`.swarm.curve_statuses`: one curve from every
    such cell, in one launch that keeps no points).

    Parameters
    ----------
    scene : Scene
    field : SolveResult, or ndarray in ``representation``
    regions : ndarray, optional
        Labels from :func:`label_regions`.

    Returns
    -------
    float
        NaN when no free cell is connected to the goal (there is nothing to guide: a
        percentage of none, which a mean over goals skips, :func:`mean_valid`).

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> scene = lt.load_scene("scenes/fig3b.toml", size=64)
    >>> lt.percent_valid(scene, lt.solve(scene))                    # the log field
    100.0
    """
    scene.require_goal()
    connected = goal_connected(scene, regions)
    if not connected.any():
        return float("nan")
    if smooth:
        status, _ = curve_statuses(scene, field, np.argwhere(connected), representation)
        return float(100.0 * status.count("reached") / len(status))
    ends = descent_ends(scene, field, representation).ravel()
    reached = scene.kind.ravel()[ends] == GOAL
    return float(100.0 * np.count_nonzero(reached & connected.ravel()) / np.count_nonzero(connected))


def mean_valid(values):
    """The mean of :func:`percent_valid` values over the goals that have a connected free
    cell (NaN when none has)."""
    kept = [v for v in values if v == v]
    return sum(kept) / len(kept) if kept else float("nan")
