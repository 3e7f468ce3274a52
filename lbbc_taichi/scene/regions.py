"""Once per map: connected regions under the move rule, clearance to the walls, random starts.

Host-side array work (scipy.ndimage), done once per map and shared by every goal.
Without corner cutting, a diagonal step needs both side cells open, so two cells are
joined by an 8-connected path exactly when they are joined by a 4-connected one:
the regions are 4-connected components of the open cells.
"""

import numpy as np

from ..errors import LbbcError
from ..validation import integer
from ..validation import seed as check_seed
from .model import FREE, GOAL, WALL, check_agents_fit


def label_regions(scene):
    """Region label of every cell (walls get -1); two cells share a label iff a path joins them.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> room = lt.SceneBuilder(8).segment((0, 4), (7, 4)).build()   # a wall splits it
    >>> len(set(lt.label_regions(room).ravel()) - {-1})
    2
    """
    from scipy import ndimage

    labels, _ = ndimage.label(scene.kind != WALL)        # 4-connected, labels from 1
    return labels.astype(np.int64) - 1


def goal_connected(scene, labels=None):
    """Mask of the free cells that a path joins to a goal cell."""
    labels = label_regions(scene) if labels is None else labels
    goal_labels = np.unique(labels[scene.kind == GOAL])
    return np.isin(labels, goal_labels[goal_labels >= 0]) & (scene.kind == FREE)


def clearance(scene):
    """The Euclidean distance (in cells) from each cell's centre to the walls: the union of
    the wall squares and the grid's outside, exactly, and always the real walls (those a
    body's scene was made from, ``meta["walls"]``), 0 on a wall.

    The point of a square nearest a cell's centre is one of its corners or the middle of
    one of its sides, so one distance transform over the grid of half cells, whose points
    are the centres, corners and side middles of every cell, gives it exactly."""
    from scipy import ndimage

    walls = np.pad(np.asarray(scene.meta.get("walls", scene.kind == WALL), dtype=bool), 1,
                   constant_values=True)
    h, w = walls.shape
    marked = np.zeros((2 * h + 1, 2 * w + 1), dtype=bool)   # point (a, b): (a / 2, b / 2)
    for da in range(3):                                      # of a padded cell's corner
        for db in range(3):
            marked[da:da + 2 * h:2, db:db + 2 * w:2] |= walls
    half = ndimage.distance_transform_edt(~marked)
    return half[3:2 * h - 2:2, 3:2 * w - 2:2] / 2.0


#: The most random cells one call draws (each agent of a plan costs about 100 bytes).
MAX_CELLS = 100_000_000


def largest_region(scene, labels=None):
    """The cells ``(k, 2)`` of the largest region of free cells (:func:`label_regions`), in
    row-major order; an error when the map has no free cell."""
    labels = label_regions(scene) if labels is None else labels
    if not (labels >= 0).any():
        raise LbbcError(f"{scene.name or 'scene'}: the map has no free cell; expected one")
    return np.argwhere(labels == np.bincount(labels[labels >= 0]).argmax())


def random_free_cells(scene, count, seed=0, labels=None):
    """``count`` free cells drawn with ``seed`` (an integer >= 0) among those joined to the
    goal (or, on a scene without a goal, among all free cells), sorted, ``(count, 2)``
    int: distinct while there are enough; beyond, every cell once and the rest drawn again
    (a swarm larger than the map).  An error when there is none.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(16).outer_wall().goal((8, 8)).build()
    >>> lt.random_free_cells(scene, 3, seed=1).shape
    (3, 2)
    """
    integer(count, "count", 0, MAX_CELLS + 1, f"a number of cells in [0, {MAX_CELLS:,}]")
    check_seed(seed)
    check_agents_fit(count, scene.name)
    ok = goal_connected(scene, labels) if (scene.kind == GOAL).any() else scene.kind == FREE
    cells = np.argwhere(ok)
    if not len(cells) and count:
        raise LbbcError(f"{scene.name or 'scene'}: starts: no free cell is joined to the goal")
    rng = np.random.default_rng(int(seed))
    if count <= len(cells):
        pick = rng.choice(len(cells), size=int(count), replace=False)
    else:
        pick = np.concatenate([np.arange(len(cells)), rng.integers(len(cells), size=int(count) - len(cells))])
    return cells[np.sort(pick)]
