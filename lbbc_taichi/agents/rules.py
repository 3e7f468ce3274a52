"""A team's movement rules, in one place: what one synchronous step of many robots may do.

Each robot stays, or moves to a neighbour that its cell's move bits allow (the model's
moves, :func:`.behaviours.moves_of`: 8-connected without cutting a wall's corner, or the
MAPF field's 4).  Two robots never

1. end the step on one cell (a vertex conflict),
2. swap cells (a swap), or
3. move diagonally across one 2x2 block (a crossing).

PIBT (:mod:`.team_resolve`), LaCAM's search (:mod:`.lacam`) and the refinement
(:mod:`.refine`) apply these rules in the forms their data take -- cells claimed by marks,
configurations, a time-expanded occupancy -- all written here; the independent check of a
plan (:mod:`.conflicts`) states them apart, on purpose.
"""

import numpy as np
import taichi as ti

from .behaviours import d_col, d_row

#: The candidate "stay": directions are 0-7, clockwise from north.
STAY = 8
#: Each direction's row and column step (on the host, and static in kernels).
D_ROW = (-1, -1, 0, 1, 1, 1, 0, -1)
D_COL = (0, 1, 1, 1, 0, -1, -1, -1)


@ti.func
def target(pos, d, w):
    """The cell a move in direction ``d`` from cell ``pos`` enters (cells as codes)."""
    return pos + d_row(d) * w + d_col(d)


@ti.func
def block(pos, d, w):
    """The 2x2 block a diagonal move from ``pos`` crosses, by its top-left cell."""
    return pos + ti.min(d_row(d), 0) * w + ti.min(d_col(d), 0)


@ti.func
def free_to_enter(onext: ti.template(), bnext: ti.template(), pos, d, u, its_next, stamp, w):
    """PIBT's form: whether a robot on ``pos`` may take ``u`` (direction ``d``) this step,
    ``stamp``: no robot holds ``u`` next (``onext``), the robot standing on ``u``, if any,
    does not go to ``pos`` (``its_next``: where it goes, -1 for none), and a diagonal's
    block is crossed by no other (``bnext``)."""
    ok = onext[u] != stamp
    if its_next == pos:
        ok = False
    if d != STAY and d % 2 == 1:
        if bnext[block(pos, d, w)] == stamp:
            ok = False
    return ok


def legal_step(pos, nxt, w):
    """LaCAM's form: whether every robot going from ``pos`` to ``nxt`` (cells as codes, one
    each) at once is a legal team step: no two on one cell, no two swapping, no two
    diagonals across one 2x2 block."""
    if np.unique(nxt).size != nxt.size:
        return False
    moved = pos != nxt
    a, b = pos[moved], nxt[moved]
    a, b = a.astype(np.int64), b.astype(np.int64)
    if a.size and np.intersect1d(a * (1 << 31) + b, b * (1 << 31) + a).size:
        return False
    diag = (np.abs(b // w - a // w) == 1) & (np.abs(b % w - a % w) == 1)
    corner = np.minimum(a, b)[diag]                   # the top-left cell of the block ...
    top_right = (b // w - a // w) * (b % w - a % w) < 0
    corner = np.where(top_right[diag], corner - 1, corner)   # ... for an anti-diagonal too
    return np.unique(corner).size == corner.size


@ti.func
def clear_of_others(occ: ti.template(), t, u, d: ti.template(), w, leaving):
    """The refinement's form: whether a move from ``u`` at step ``t - 1`` in direction ``d``
    (static) swaps with none of the robots of ``occ`` (``occ[t, v]``: who stands on ``v`` at
    ``t``; ``leaving``: who stood on the cell it enters, -1 nobody) and crosses none's
    diagonal."""
    ok = True
    if leaving >= 0:
        if occ[t, u] == leaving:                                  # a swap
            ok = False
    if ti.static(D_ROW[d] != 0 and D_COL[d] != 0):
        a, b = u + D_COL[d], u + D_ROW[d] * w                      # the other diagonal
        ja, jb = occ[t - 1, a], occ[t - 1, b]
        if ja >= 0:
            if occ[t, b] == ja:                                   # a crossing
                ok = False
        if jb >= 0:
            if occ[t, a] == jb:
                ok = False
    return ok
