"""The systems' equations as sparse matrices, on the host (scipy), in two builders kept
apart on purpose: :func:`laplacian` (from :func:`couplings`), the 5-point matrix the direct
method factors, and :func:`system_matrix` (from :func:`stencil`'s weights), every system's
``A`` and ``b`` for the references that solve them another way -- the bench's SuperLU field
and the peers' -- so that a fault in the direct method's matrix cannot hide in its own
yardstick.

A free cell ``(r, c)``'s equation is ``centre * u[r, c] - sum weight * u[neighbour] = 0``;
a fixed neighbour (a wall, the goal) or the outside moves to the right-hand side.  The
5-point system is the one every method but the nine-point family and the half-sweep grid
relax (:attr:`.Method.system`)."""

import numpy as np

from ..scene import FREE

#: A cell's four neighbours and its four diagonal ones: the systems' stencils are made of them.
CROSS = ((1, 0), (-1, 0), (0, 1), (0, -1))
DIAGONAL = ((1, 1), (1, -1), (-1, 1), (-1, -1))


def couplings(free, index):
    """``(rows, cols)`` of the -1 entries of the 5-point matrix of the cells ``free``: each
    ordered pair of free 4-neighbours (``index`` numbers the free cells, -1 elsewhere)."""
    down = free[1:, :] & free[:-1, :]
    right = free[:, 1:] & free[:, :-1]
    i = np.concatenate([index[1:, :][down], index[:, 1:][right]])
    j = np.concatenate([index[:-1, :][down], index[:, :-1][right]])
    return np.concatenate([i, j]), np.concatenate([j, i])


def laplacian(free, index):
    """The 5-point matrix of the cells ``free`` (CSC): 4 on the diagonal, -1 between free
    4-neighbours; ``index`` numbers the free cells (-1 elsewhere)."""
    import scipy.sparse as sp

    n = int(np.count_nonzero(free))
    rows, cols = couplings(free, index)
    return sp.csc_matrix((np.concatenate([np.full(n, 4.0), -np.ones(rows.size)]),
                          (np.concatenate([np.arange(n), rows]),
                           np.concatenate([np.arange(n), cols]))), shape=(n, n))


def stencil(system, r, c, kind):
    """``(centre, [(dr, dc, weight), ...])`` of ``system``'s equation at the free cells
    ``(r, c)``: each neighbour's offsets (arrays where they differ cell by cell) and weight."""
    if system == "nine-point":                   # 20 on the diagonal, -4 and -1 around it
        return 20.0, [(dr, dc, 4.0) for dr, dc in CROSS] + [(dr, dc, 1.0) for dr, dc in DIAGONAL]
    rotated = np.zeros(len(r), dtype=bool)
    if system == "half-sweep":
        from .check import half_sweep_cells

        rotated = half_sweep_cells(kind)[r, c]
    return 4.0, [(np.where(rotated, er, dr), np.where(rotated, ec, dc), 1.0)
                 for (dr, dc), (er, ec) in zip(CROSS, DIAGONAL)]


def system_matrix(kind, values, outside, system="five-point"):
    """``(A, b, index)`` of ``system``'s equations on the free cells of ``kind``: ``A`` (CSR)
    and ``b`` in the order of ``index`` (the free cells numbered row by row, -1 elsewhere),
    the fixed cells at ``values`` and the outside at ``outside``; built from the stencil's
    weights alone, not from :func:`laplacian` (the references' matrix stays independent of
    the direct method's)."""
    import scipy.sparse as sp

    free = kind == FREE
    index = np.full(kind.shape, -1, dtype=np.int64)
    n = int(np.count_nonzero(free))
    index[free] = np.arange(n)
    pad_i = np.pad(index, 1, constant_values=-1)
    pad_v = np.pad(np.where(free, 0.0, values), 1, constant_values=outside)
    r, c = np.nonzero(free)
    centre, around = stencil(system, r, c, kind)
    rows, cols, vals, rhs = [np.arange(n)], [np.arange(n)], [np.full(n, centre)], np.zeros(n)
    for dr, dc, weight in around:
        j = pad_i[r + 1 + dr, c + 1 + dc]
        inside = j >= 0
        rows.append(index[r, c][inside])
        cols.append(j[inside])
        vals.append(np.full(int(inside.sum()), -weight))
        rhs += weight * np.where(inside, 0.0, pad_v[r + 1 + dr, c + 1 + dc])
    a = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n))
    return a, rhs, index
