import os
from pathlib import Path

import numpy as np
import pytest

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
ROS_YAML = DATA / "ros" / "nav2_tb3_sandbox" / "tb3_sandbox.yaml"


@pytest.fixture(autouse=True, scope="session")
def taichi_cpu():
    import lbbc_taichi

    lbbc_taichi.init("cpu", "f64")
    yield


def direct_solve(scene):
    """Independent reference: the same 5-point system solved by SuperLU (scipy)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    h, w = scene.shape
    free = scene.kind == 0
    idx = -np.ones((h, w), dtype=np.int64)
    idx[free] = np.arange(int(free.sum()))
    fr, fc = np.nonzero(free)
    n = fr.size
    rows, cols, vals = [np.arange(n)], [np.arange(n)], [np.full(n, 4.0)]
    b = np.zeros(n)
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        r, c = fr + dr, fc + dc
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rr, cc = np.where(inside, r, 0), np.where(inside, c, 0)
        nb_free = inside & free[rr, cc]
        rows.append(np.arange(n)[nb_free])
        cols.append(idx[rr, cc][nb_free])
        vals.append(-np.ones(int(nb_free.sum())))
        b += np.where(nb_free, 0.0, np.where(inside, scene.values[rr, cc], scene.outside))
    a = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    u = scene.values.copy()
    u[free] = spl.spsolve(a, b)
    return u
