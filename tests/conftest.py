from collections import deque
from pathlib import Path

import numpy as np
import pytest
from lbbc_taichi import WALL

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
SCENES = ROOT / "scenes"
MOVINGAI = DATA / "movingai"
MAPS = {
    "random": (MOVINGAI / "random-32-32-20.map", MOVINGAI / "random-32-32-20-random-1.scen"),
    "maze": (MOVINGAI / "maze-128-128-10.map", MOVINGAI / "maze-128-128-10-even-2.scen"),
    "warehouse": (MOVINGAI / "warehouse-10-20-10-2-1.map", MOVINGAI / "warehouse-10-20-10-2-1-even-3.scen"),
    "rmtst01": (MOVINGAI / "rmtst01.map", MOVINGAI / "rmtst01.map.scen"),
}
#: The 512^2 maps: real maps at the size of the paper's largest grid.
LARGE_MAPS = {
    "maze512": (MOVINGAI / "maze512-1-1.map", MOVINGAI / "maze512-1-1.map.scen"),
    "random512": (MOVINGAI / "random512-20-0.map", MOVINGAI / "random512-20-0.map.scen"),
}
ROS_YAML = DATA / "ros" / "nav2_tb3_sandbox" / "tb3_sandbox.yaml"


@pytest.fixture(autouse=True, scope="session")
def taichi_cpu():
    import lbbc_taichi

    lbbc_taichi.init("cpu", "f64")
    yield


def _laplacian(scene):
    """The 5-point matrix of the free cells (4 on the diagonal) and the free cells' indices."""
    import scipy.sparse as sp

    h, w = scene.shape
    free = scene.kind == 0
    idx = -np.ones((h, w), dtype=np.int64)
    idx[free] = np.arange(int(free.sum()))
    fr, fc = np.nonzero(free)
    n = fr.size
    rows, cols, vals = [np.arange(n)], [np.arange(n)], [np.full(n, 4.0)]
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        r, c = fr + dr, fc + dc
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rr, cc = np.where(inside, r, 0), np.where(inside, c, 0)
        nb = inside & free[rr, cc]
        rows.append(np.arange(n)[nb])
        cols.append(idx[rr, cc][nb])
        vals.append(-np.ones(int(nb.sum())))
    a = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n))
    return a, fr, fc


def block_jacobi_radius(scene, bh, bw):
    """Independent reference for the (block) Jacobi radius: ``1 - theta``, ``theta`` the
    smallest eigenvalue of ``A x = theta D x`` (``D`` the ``bh x bw`` tiles' blocks of ``A``,
    tiles from the top-left cell), by ARPACK shift-invert (scipy)."""
    import scipy.sparse.linalg as spl

    a, fr, fc = _laplacian(scene)
    coo = a.tocoo()
    same = ((fr[coo.row] // bh == fr[coo.col] // bh) & (fc[coo.row] // bw == fc[coo.col] // bw))
    d = type(a)((coo.data[same], (coo.row[same], coo.col[same])), shape=a.shape)
    theta = spl.eigsh(a.tocsc(), k=1, M=d.tocsc(), sigma=0, which="LM",
                      return_eigenvectors=False)[0]
    return 1.0 - theta


def direct_solve(scene):
    """Independent reference: the same 5-point system solved by SuperLU (scipy)."""
    import scipy.sparse.linalg as spl

    a, fr, fc = _laplacian(scene)
    fixed = np.pad(np.where(scene.kind == 0, 0.0, scene.values), 1, constant_values=scene.outside)
    b = sum(fixed[fr + 1 + dr, fc + 1 + dc] for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)))
    u = scene.values.copy()
    u[fr, fc] = spl.spsolve(a.tocsc(), b)
    return u


def tree_log_field(scene):
    """Exact ``log w`` where the free cells form a tree (a perfect maze) and one goal cell:
    leaf to root, a cell's ratio to its parent is ``1 / (4 - sum of its children's
    ratios)`` (its equation ``4 w = w_parent + sum w_child``); root to leaf, ``log w`` adds
    the logs of the ratios.  No solver, no iteration, nothing below float64's range."""
    free = scene.kind == 0
    h, w = scene.shape
    goal = tuple(np.argwhere(scene.kind == 2)[0])
    parent, order = {goal: None}, []
    queue = deque([goal])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nb = (r + dr, c + dc)
            if 0 <= nb[0] < h and 0 <= nb[1] < w and free[nb] and nb not in parent:
                parent[nb] = (r, c)
                order.append(nb)
                queue.append(nb)
    children_sum = {cell: 0.0 for cell in parent}
    ratio = {}
    for cell in reversed(order):
        ratio[cell] = 1.0 / (4.0 - children_sum[cell])
        children_sum[parent[cell]] += ratio[cell]
    logw = np.full(scene.shape, -np.inf)
    logw[goal] = 0.0
    for cell in order:
        logw[cell] = np.log(ratio[cell]) + logw[parent[cell]]
    return logw


def bfs_steps(scene, start, goal):
    """Plain breadth-first search over up, down, left and right."""
    free = scene.kind != WALL
    seen, frontier = {tuple(start): 0}, [tuple(start)]
    while frontier:
        nxt = []
        for r, c in frontier:
            if (r, c) == tuple(goal):
                return seen[(r, c)]
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                p = (r + dr, c + dc)
                if 0 <= p[0] < free.shape[0] and 0 <= p[1] < free.shape[1] and free[p] \
                        and p not in seen:
                    seen[p] = seen[(r, c)] + 1
                    nxt.append(p)
        frontier = nxt
    return float("inf")
