"""A lower bound on the Jacobi spectral radius of a scene, from its largest empty rectangle.

The free cells contain every free rectangle, so (domain monotonicity of the
Dirichlet eigenvalue) the scene's point-Jacobi radius is at least that of its
best free rectangle ``a x b``: ``(cos(pi/(a+1)) + cos(pi/(b+1))) / 2``.  One
serial Taichi kernel finds it with the histogram-stack method, O(H W).
"""

import math

import numpy as np
import taichi as ti

from ..scene import WALL


@ti.kernel
def _best_rectangle(free: ti.types.ndarray(ndim=2), height: ti.types.ndarray(ndim=1),
                    st_start: ti.types.ndarray(ndim=1), st_h: ti.types.ndarray(ndim=1),
                    out: ti.types.ndarray(ndim=1)):
    rows, cols = free.shape[0], free.shape[1]
    best = -1.0
    ti.loop_config(serialize=True)
    for i in range(rows):
        for j in range(cols):
            height[j] = height[j] + 1 if free[i, j] != 0 else 0
        top = 0
        for j in range(cols + 1):
            cur = 0
            if j < cols:
                cur = height[j]
            start = j
            while top > 0 and st_h[top - 1] >= cur:
                top -= 1
                h = st_h[top]
                w = j - st_start[top]
                if h > 0:
                    mu = (ti.cos(math.pi / (h + 1.0)) + ti.cos(math.pi / (w + 1.0))) / 2.0
                    if mu > best:
                        best = mu
                        out[1] = h
                        out[2] = w
                start = st_start[top]
            st_start[top] = start
            st_h[top] = cur
            top += 1
    out[0] = best


def rectangle_radius(scene, precision="f64"):
    """``(mu, (rows, cols))``: point-Jacobi radius of the scene's best rectangle free of walls.

    Goal cells count as free here: a goal is a few cells whose effect on the
    radius is second order, and a rectangle that avoids it would badly
    underestimate an open room.
    """
    free = np.ascontiguousarray(scene.kind != WALL, dtype=np.uint8)
    if not free.any():
        return 0.0, (0, 0)
    h, w = free.shape
    f = ti.ndarray(ti.u8, shape=(h, w))
    f.from_numpy(free)
    height = ti.ndarray(ti.i32, shape=w)
    height.fill(0)
    st_start = ti.ndarray(ti.i32, shape=w + 1)
    st_h = ti.ndarray(ti.i32, shape=w + 1)
    out = ti.ndarray(ti.f64 if precision == "f64" else ti.f32, shape=3)
    _best_rectangle(f, height, st_start, st_h, out)
    mu, a, b = out.to_numpy()
    return float(mu), (int(a), int(b))
