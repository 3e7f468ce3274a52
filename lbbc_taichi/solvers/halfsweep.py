"""Half-sweep methods: ``hs-sor``, ``hs-egsor`` and ``hs-4egsor`` (Abdullah's half-sweep, as in
Muthuvalu & Sulaiman and Akhir et al.).

The cells of one colour of the checkerboard -- the *half-sweep cells*, ``row + col`` even --
form a square grid of their own, turned by 45 degrees, of spacing ``sqrt 2`` cells: each
one's four diagonal neighbours are its neighbours there.  A half-sweep iterates on them only,
with the rotated five-point stencil

    u[r, c] = (u[r-1, c-1] + u[r-1, c+1] + u[r+1, c-1] + u[r+1, c+1]) / 4,

then computes every free cell of the other colour once, from its four neighbours (which are
half-sweep cells or fixed ones):

    u[r, c] = (u[r-1, c] + u[r+1, c] + u[r, c-1] + u[r, c+1]) / 4.

The iteration runs on the turned grid itself: cell ``(r, c)`` is cell ``(p, q) = ((r + c) / 2,
(r - c + k) / 2)`` of a scene of its own (``k`` the even offset that keeps ``q >= 0``), the
diamond the map becomes, padded with walls at the outside's temperature; there it is an
ordinary five-point problem, solved by the ordinary methods -- ``sor``, ``egsor``, ``4egsor``
with their red-black sweeps, block solves and auto omega (the turned scene's own spectral
radius).  One stencil and one set of sweeps serve both.

What it converges to.  Not the full grid's field: its own system, the rotated stencil at the
free half-sweep cells and the five-point one at the other free cells
(:func:`.check.half_sweep_residual`), a discretization of the same Laplace problem with spacing ``sqrt 2``
cells.  Walls are the map's cells, but the rotated stencil couples two diagonal neighbours
across a pinch of two walls.  The half-sweep cells are those of the colour the goal is on
(:func:`.check.half_sweep_parity`: ``row + col`` even, unless every goal cell's is odd), or
the system would not see a one-cell goal.

Temperature only: the complement's relative stopping rule and the log field's scaled storage
are the full-sweep methods'.
"""

import time
from dataclasses import replace

import numpy as np

from ..scene.model import FREE, WALL, Scene
from .registry import METHODS, Method, register
from .check import half_sweep_cells, half_sweep_parity
from .relax import relax

#: Each half-sweep method and the full-sweep method it runs on the turned grid.
BASE = {"hs-sor": "sor", "hs-egsor": "egsor", "hs-4egsor": "4egsor"}


def turned(scene, parity=0):
    """``(turned_scene, rows, cols)``: the half-sweep cells of ``scene`` (``row + col`` of
    ``parity``) as a scene of their own on the turned grid, and for each of its cells the
    ``(row, col)`` of ``scene`` it is (-1 where it is padding outside the map)."""
    h, w = scene.shape
    k = w if (w + parity) % 2 == 0 else w + 1           # q = (row - col + k) / 2 is whole
    p_size, q_size = (h + w + 1) // 2 + 1, (h + k) // 2 + 1
    p, q = np.meshgrid(np.arange(p_size), np.arange(q_size), indexing="ij")
    # row + col = 2 p + parity, row - col = 2 q - k
    rows, cols = p + q + (parity - k) // 2, p - q + (parity + k) // 2
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    rows, cols = np.where(inside, rows, -1), np.where(inside, cols, -1)
    kind = np.full(p.shape, WALL, dtype=np.uint8)
    values = np.full(p.shape, scene.outside, dtype=np.float64)
    kind[inside] = scene.kind[rows[inside], cols[inside]]
    values[inside] = scene.values[rows[inside], cols[inside]]
    name = f"{scene.name or 'scene'} (half-sweep cells)"
    return Scene(kind, values, name=name, outside=scene.outside), rows, cols


def second_pass(scene, u):
    """``u`` with every free cell that is not a half-sweep cell
    (:func:`.check.half_sweep_cells`) set, once, to the mean of its four neighbours (the
    outside at its temperature)."""
    out = np.array(u, dtype=np.float64)
    pad = np.pad(np.where(scene.kind == FREE, out, scene.values), 1,
                 constant_values=scene.outside)
    mean = (pad[:-2, 1:-1] + pad[2:, 1:-1] + pad[1:-1, :-2] + pad[1:-1, 2:]) / 4.0
    other = (scene.kind == FREE) & ~half_sweep_cells(scene.kind)
    out[other] = mean[other]
    return out


def solve_family(scenes, opts):
    """One :class:`SolveResult` per scene: the base method on the turned grid, then the
    second pass; ``seconds`` counts the turn, the solve and the pass."""
    out = []
    base = METHODS[BASE[opts.method.name]]
    for scene in scenes:
        t0 = time.perf_counter()
        small, rows, cols = turned(scene, half_sweep_parity(scene.kind))
        r = relax(small, replace(opts, method=base))
        u = np.array(scene.values, dtype=np.float64)
        inside = rows >= 0
        u[rows[inside], cols[inside]] = r.u[inside]
        u = second_pass(scene, u)
        out.append(replace(r, u=u, method=opts.method.name,
                           seconds=time.perf_counter() - t0 - r.compile_seconds,
                           free_cells=int(np.count_nonzero(small.free))))
    return out


for _name, _base in BASE.items():
    register(Method(_name, METHODS[_base].unit, solver=solve_family,
                    representations=("temperature",), tols={"temperature": 1e-10},
                    criteria={"temperature": "max change"}, system="half-sweep",
                    description=f"half-sweep {_base}: {_base} on one colour of the checkerboard "
                                "(the rotated stencil), the other once from it"))
