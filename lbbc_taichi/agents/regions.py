"""Once per scene: connected regions under the move rule, and clearance to the walls.

Both run as serial Taichi kernels (one pass of union-find; two chamfer passes),
O(H W) with no per-cell Python.
"""

import numpy as np
import taichi as ti

from ..scene import WALL

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


@ti.func
def _find(parent: ti.template(), x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:          # path compression
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@ti.func
def _union(parent: ti.template(), a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        parent[ti.max(ra, rb)] = ti.min(ra, rb)


@ti.kernel
def _label(open_: nd2, parent: nd1):
    h, w = open_.shape[0], open_.shape[1]
    ti.loop_config(serialize=True)
    for k in range(h * w):
        parent[k] = k
    ti.loop_config(serialize=True)
    for k in range(h * w):
        r, c = k // w, k % w
        if open_[r, c] != 0:
            if c + 1 < w and open_[r, c + 1] != 0:
                _union(parent, k, k + 1)
            if r + 1 < h:
                down = open_[r + 1, c] != 0
                if down:
                    _union(parent, k, k + w)
                # diagonals only where both side cells are open (no corner cutting)
                if c + 1 < w and down and open_[r, c + 1] != 0 and open_[r + 1, c + 1] != 0:
                    _union(parent, k, k + w + 1)
                if c >= 1 and down and open_[r, c - 1] != 0 and open_[r + 1, c - 1] != 0:
                    _union(parent, k, k + w - 1)
    ti.loop_config(serialize=True)
    for k in range(h * w):
        parent[k] = _find(parent, k)


def label_regions(scene):
    """Region label of every cell (walls get -1); two cells share a label iff a path joins them."""
    h, w = scene.shape
    open_ = np.ascontiguousarray(scene.kind != WALL, dtype=np.uint8)
    o = ti.ndarray(ti.u8, shape=(h, w))
    o.from_numpy(open_)
    parent = ti.ndarray(ti.i32, shape=h * w)
    _label(o, parent)
    labels = parent.to_numpy().reshape(h, w)
    labels[~open_.astype(bool)] = -1
    return labels


@ti.kernel
def _chamfer(dist: nd2):
    h, w = dist.shape[0], dist.shape[1]
    ti.loop_config(serialize=True)
    for k in range(h * w):
        r, c = k // w, k % w
        d = dist[r, c]
        if r > 0:
            d = ti.min(d, dist[r - 1, c] + 1.0)
            if c > 0:
                d = ti.min(d, dist[r - 1, c - 1] + ti.sqrt(2.0))
            if c + 1 < w:
                d = ti.min(d, dist[r - 1, c + 1] + ti.sqrt(2.0))
        if c > 0:
            d = ti.min(d, dist[r, c - 1] + 1.0)
        dist[r, c] = d
    ti.loop_config(serialize=True)
    for q in range(h * w):
        k = h * w - 1 - q
        r, c = k // w, k % w
        d = dist[r, c]
        if r + 1 < h:
            d = ti.min(d, dist[r + 1, c] + 1.0)
            if c > 0:
                d = ti.min(d, dist[r + 1, c - 1] + ti.sqrt(2.0))
            if c + 1 < w:
                d = ti.min(d, dist[r + 1, c + 1] + ti.sqrt(2.0))
        if c + 1 < w:
            d = ti.min(d, dist[r, c + 1] + 1.0)
        dist[r, c] = d


def clearance(scene):
    """Octile (chamfer 1, sqrt 2) distance from each cell to the nearest wall or the grid's edge."""
    h, w = scene.shape
    r = np.arange(h)[:, None]
    c = np.arange(w)[None, :]
    edge = np.minimum(np.minimum(r + 1, h - r), np.minimum(c + 1, w - c)).astype(np.float64)
    start = np.where(scene.kind == WALL, 0.0, edge)
    d = ti.ndarray(ti.f64, shape=(h, w))
    d.from_numpy(np.ascontiguousarray(start))
    _chamfer(d)
    return d.to_numpy()
