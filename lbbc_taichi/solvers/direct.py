"""The direct method: one sparse factorization, then exact triangular solves in scaled storage.

The complement ``w = 1 - u`` solves ``A w = b`` on the free cells, ``A`` the 5-point
matrix (4 on the diagonal, -1 between free neighbours), a symmetric M-matrix.  QDLDL
factors it as ``P A P^T = (I + L) D (I + L)^T`` after a fill-reducing order, and every
entry of ``L`` is at most zero: the fill of an M-matrix is a sum of non-positive
products, and the pivots ``D`` stay at or above 2.  Where an entry of QDLDL's float64
factor falls so low that terms below float64's range were lost (a large cluttered map),
the numbers are made again in scaled arithmetic, every sum of one sign as well, and kept
as mantissas and exponents.  Both triangular solves are then sums of non-negative terms
only.  Run in scaled arithmetic (:mod:`.scaled`, one Taichi kernel), they give every value
to its last bits of relative precision however small it is -- 1e-4000 in a 512^2 maze --
where float64 underflows below 1e-308 and an iteration needs thousands of sweeps to
carry the goal's value out to the far cells.

Many goals on one map share one factorization: with the walls at ``w = 0`` and a
one-cell goal ``g``, the field is the Green's function ``G = A^-1 e_g`` of the map
(every non-wall cell free), divided by ``G[g]`` -- one pair of triangular solves per
goal, the goals of a batch side by side, one per thread (:func:`solve_goals`).
Any other scene (hot or warm walls, a goal of several cells) is factored itself
(:func:`solve_scene`).
"""

import collections
import copy
import hashlib
import time

import numpy as np
import taichi as ti

from .. import backend
from ..backend import THREAD_STRIDE
from ..scene import GOAL, WALL
from . import scaled
from .registry import Method, register
from .result import SolveResult
from .sparse import couplings, laplacian

#: A level of a scheduled triangular solve with fewer rows than this joins its neighbours
#: in one serial launch (a launch costs more than a few rows done one after the other)...
WIDE_LEVEL = 64
#: ... of at most this many rows and entries: lavapipe ends a shader invocation's loops
#: after 65,535 passes in all (measured: a serial solve was cut short from 48^2 cells on).
SERIAL_WORK = 16384
#: QDLDL's float64 factor holds each entry to its last bits while every entry is at least
#: this: a product that underflowed (below 2^-1022) was then under 2^-120 of every sum it
#: fell out of.  A factor with a smaller entry (a large cluttered map: 5,536 entries of a
#: random 1024^2 map's are exactly 0) is made again in scaled arithmetic (:func:`_refactor`).
EXACT_FLOOR = 2.0 ** -900

nd1 = ti.types.ndarray(ndim=1)
nd2 = ti.types.ndarray(ndim=2)


class Factor:
    """``P A P^T = (I + L) D (I + L)^T`` of the 5-point matrix of the cells ``free`` (a
    mask), on the device.

    QDLDL factors it (an LDL^T factorization after an approximate-minimum-degree order);
    for an M-matrix every entry of ``L`` is at most zero and ``D`` stays at or above 2.
    Where its float64 numbers are not exact (an entry below :data:`EXACT_FLOOR`), the CPU
    makes them again in scaled arithmetic (:func:`_refactor`).
    ``index[r, c]`` is a free cell's row of ``A`` (-1 elsewhere); row ``i`` of the
    factor is row ``order[i]`` of ``A``.

    On the CPU each right-hand side's two triangular solves run serially on one thread
    (the goals of a batch on their own threads).  Elsewhere they are level-scheduled
    (:func:`levels`): the rows of one level depend only on earlier levels, so each level is
    one parallel loop over its rows and the batch's goals -- a GPU runs thousands of
    threads, and Vulkan's lavapipe ends a shader invocation's loops after 65,535 passes,
    which cut a serial solve short from 48^2 cells on.
    """

    #: The factor's arrays on the device (on the CPU the numpy arrays themselves, which the
    #: kernels read in place), in order: ``L`` by columns (indptr, indices, minus
    #: the entries) and ``1 / D``.  ``L`` by rows, which only a right-hand side that is not a
    #: unit vector needs (and the level schedules off the CPU), is made when first needed.
    #: A *scaled* factor (:attr:`scaled`; one with an entry below the running precision's
    #: range, or below :data:`EXACT_FLOOR`) holds its entries as mantissas in ``col_coef``
    #: and powers of two in ``col_exponents`` (:attr:`exponents`), as :mod:`.scaled` does.
    ARRAYS = ("col_indptr", "col_indices", "col_coef", "inverse_pivots")

    def __init__(self, free, saved=None):
        """Factor the 5-point matrix of ``free``, or take the arrays of a saved factor of it
        (``saved``: :meth:`export`'s dict, as :func:`check_saved` passed it), in steps:
        factor (:meth:`_factorize`), convert to the running precision (:func:`_converted`),
        place on the device (:meth:`_place`) and, off the CPU, schedule (:meth:`_schedule`).

        A factor edited in place of a cold one (:meth:`edited`) keeps the rows of the cells
        it was made for, its *structure* (``self.free``): a cell blocked since is a row of
        its own (coupled to none), ``self.open`` the map's open cells."""
        self.generation = backend.generation()       # the Taichi start its arrays belong to
        self.open = free
        if saved is not None and "structure" in saved:
            free = np.asarray(saved["structure"], dtype=bool)
        self.free = free
        self.shape = free.shape
        self.index = np.full(free.shape, -1, dtype=np.int64)
        self.n = int(np.count_nonzero(free))
        self.index[free] = np.arange(self.n)
        self._upper = None
        fresh = saved is None
        _, npdt = backend.float_types()
        self.f64 = npdt == np.float64
        saved = self._factorize(free) if fresh else _converted(saved, self.f64)
        self.order = np.asarray(saved["order"], dtype=np.int64)
        self.position = np.empty(self.n, dtype=np.int64)
        self.position[self.order] = np.arange(self.n)      # a cell's row in the factor
        self.nnz = int(saved["col_indices"].size)
        self.serial = backend.require()[0] == "cpu"
        lower = None if self.serial else self._lower(saved)
        self._place(saved, fresh)
        self._position = None
        self._by_rows = None
        if not self.serial:
            self._schedule(lower)

    def _place(self, saved, fresh):
        """The factor's arrays on the device (:attr:`ARRAYS`, the exponents, the elimination
        tree), one at a time, a fresh factor's host copy let go."""
        _, npdt = backend.float_types()
        self.parent = backend.kernel_array(tree_parents(saved["col_indptr"],
                                                        saved["col_indices"]), np.int32)
        self.arrays = []
        for k in self.ARRAYS:
            host = saved.pop(k) if fresh else saved[k]
            self.arrays.append(backend.kernel_array(
                host, npdt if k.endswith(("coef", "pivots")) else np.int32))
            del host
        self.scaled = "col_exponents" in saved
        self.exponents = backend.kernel_array(saved.get("col_exponents", np.zeros(1)), np.int32)

    def _schedule(self, lower):
        """Off the CPU: the level schedules of the forward and backward solves (:func:`levels`)
        and their launches."""
        by_rows = self.rows(lower)
        forward, backward = levels(lower)
        self.schedule = [
            (backend.to_device(rows.astype(np.int32), ti.i32), launches(bounds, work[rows]))
            for (rows, bounds), work in ((forward, np.diff(backend.host(by_rows[0]))),
                                         (backward, np.diff(lower.indptr)))]
        self.depth = len(forward[1]) - 1

    @property
    def nbytes(self):
        """Bytes of every array the factor holds, on the host or the device, each counted
        once: ``L`` both ways, the pivots and exponents, the order and its inverse, the
        elimination tree, the cell index and maps, the upper structure and the schedules
        (what the factor cache's bound counts, :class:`FactorCache`)."""
        return _held_bytes(vars(self), set())

    def _lower(self, saved=None):
        """``L``'s structure by columns on the host (CSC), each entry's value its place in
        ``col_coef`` plus one."""
        import scipy.sparse as sp

        saved = self.export() if saved is None else saved
        return sp.csc_matrix((np.arange(1.0, self.nnz + 1.0), saved["col_indices"],
                              saved["col_indptr"]), shape=(self.n, self.n))

    def rows(self, lower=None):
        """``L`` by rows on the device (indptr, indices, minus the entries and their
        exponents, as by columns), made once (from ``lower``, :meth:`_lower`'s, where the
        caller has it)."""
        if self._by_rows is None:
            _, npdt = backend.float_types()
            by_rows = (self._lower() if lower is None else lower).tocsr()
            place = by_rows.data.astype(np.int64) - 1
            self._by_rows = (backend.kernel_array(by_rows.indptr, np.int32),
                             backend.kernel_array(by_rows.indices, np.int32),
                             backend.kernel_array(backend.host(self.arrays[2])[place], npdt),
                             backend.kernel_array(backend.host(self.exponents)[place]
                                                  if self.scaled else np.zeros(1), np.int32))
        return self._by_rows

    def _factorize(self, free):
        """QDLDL's order, structure and float64 factor; where an entry of it fell below
        :data:`EXACT_FLOOR`, the numbers again in scaled arithmetic (:func:`_refactor`, on
        the CPU: one serial kernel, which a device would run on one thread); where one falls
        below the running precision's range, the entries as mantissas and exponents."""
        import qdldl

        lower, diag, order = qdldl.Solver(laplacian(free, self.index)).factors()  # CSC, strict
        if lower.data.max(initial=0.0) > 0.0 or diag.min(initial=1.0) <= 0.0:
            raise RuntimeError("direct: the factor of an M-matrix has a positive entry off its "
                               "diagonal or a pivot <= 0; the exact solves need neither")
        np.negative(lower.data, out=lower.data)
        out = {"col_indptr": lower.indptr.astype(np.int32), "order": order,
               "col_indices": lower.indices.astype(np.int32)}
        smallest = lower.data.min(initial=1.0)
        _, npdt = backend.float_types()
        if smallest < EXACT_FLOOR and backend.require()[0] == "cpu":
            del lower
            return out | self._scaled_numbers(free, out)
        out["inverse_pivots"] = 1.0 / diag
        if smallest < np.finfo(npdt).tiny:
            out["col_coef"], out["col_exponents"] = scaled.from_float(lower.data)
        else:
            out["col_coef"] = lower.data
        return out

    def _scaled_numbers(self, free, structure):
        """``col_coef``, ``col_exponents`` and ``inverse_pivots`` of the factor whose order
        and structure are ``structure``'s, every row by :func:`_refactor` (scaled); the
        upper triangle it reads is kept for :meth:`edited`."""
        _, npdt = backend.float_types()
        position = np.empty(self.n, dtype=np.int64)
        position[structure["order"]] = np.arange(self.n)
        self._upper = indptr, rows, _, other = _upper_structure(free, self.index, position)
        lp, li = structure["col_indptr"], structure["col_indices"]
        coef, exps = np.zeros(li.size, dtype=npdt), np.zeros(li.size, dtype=np.int32)
        dinv, lost = np.empty(self.n, dtype=npdt), np.zeros(1, dtype=np.int32)
        _refactor(_refactor_arrays(indptr, rows, np.where(other >= 0, -1.0, 4.0).astype(npdt),
                                   tree_parents(lp, li).astype(np.int32), lp, li, coef, exps,
                                   dinv, npdt),
                  np.arange(self.n, dtype=np.int32), lost, True, npdt == np.float64)
        return {"col_coef": coef, "col_exponents": exps, "inverse_pivots": dinv}

    def export(self):
        """The factor's arrays (:attr:`ARRAYS` and ``order``; ``structure``, the cells it
        has rows for, where edits blocked some), as host numpy arrays: what
        :class:`Factor` takes back as ``saved``."""
        out = ({k: backend.host(a) for k, a in zip(self.ARRAYS, self.arrays)}
               | {"order": self.order})
        out |= {"col_exponents": backend.host(self.exponents)} if self.scaled else {}
        return out | ({"structure": self.free} if np.any(self.free != self.open) else {})

    def edited(self, open_cells):
        """The factor of the map whose open cells are ``open_cells``, made from this one by
        re-factoring only the rows the edit changes: the rows of ``L`` that are ancestors,
        in the elimination tree, of a coupling that opened or closed (a blocked cell stays
        a row, coupled to none).  Exact as a cold factorization in this order is: for an
        M-matrix every sum is of terms of one sign, so an entry that the edit makes zero is
        computed as exactly zero.  None where it cannot be done so: a cell outside the
        structure opened, or off the CPU (one device thread would run every row)."""
        if not self.serial or np.any(open_cells & ~self.free):
            return None
        if self._upper is None:
            self._upper = _upper_structure(self.free, self.index, self.position)
        indptr, rows, ca, cb = self._upper
        open_rows = np.zeros(self.n, dtype=bool)
        open_rows[self.index[open_cells]] = True
        coupled = np.zeros(self.n, dtype=bool)
        coupled[self.index[self.open]] = True
        pair, other = cb >= 0, np.maximum(cb, 0)
        now = np.where(pair, np.where(open_rows[ca] & open_rows[other], -1.0, 0.0), 4.0)
        before = np.where(pair, np.where(coupled[ca] & coupled[other], -1.0, 0.0), 4.0)
        columns = np.repeat(np.arange(self.n, dtype=np.int32), np.diff(indptr))
        starts = np.unique(columns[now != before]).astype(np.int32)
        out = copy.copy(self)
        out.open = open_cells
        out._by_rows = None
        _, npdt = backend.float_types()
        out.arrays = list(self.arrays[:2]) + [np.array(a) for a in self.arrays[2:]]
        out.exponents = np.array(self.exponents)
        affected = np.zeros(self.n, dtype=np.int32)
        if starts.size:
            _mark_ancestors(self.parent, starts, affected)
        todo = np.flatnonzero(affected).astype(np.int32)
        if todo.size:
            lp, li, lc, dinv = out.arrays
            lost = np.zeros(1, dtype=np.int32)
            _refactor(_refactor_arrays(indptr, rows, now.astype(npdt), self.parent, lp, li, lc,
                                       out.exponents, dinv, npdt),
                      todo, lost, self.scaled, self.f64)
            if lost[0] or lc.min(initial=0.0) < 0.0 or dinv.min(initial=1.0) <= 0.0:
                return None              # an entry below the plain factor's range: a cold one
        out.refactored_rows = int(todo.size)
        return out

    def solve(self, rhs=None, units=None):
        """``A^-1 b`` for each row ``b`` of ``rhs`` (B x n, non-negative), or for each unit
        vector ``e_k`` of the cells ``units`` (rows of ``A``), as ``log`` values (B x n,
        ``-inf`` for zeros).  A unit vector's forward solve touches only the rows on its
        path to the root of the elimination tree (the only ones it makes non-zero)."""
        fdt, npdt = backend.float_types()
        if units is not None:
            rows = self.position[np.asarray(units, dtype=np.int64)].astype(np.int32)
            batch = len(rows)
            m, e = backend.empty((batch, self.n), npdt), backend.empty((batch, self.n), np.int32)
            start = backend.to_device(rows, ti.i32)
            _set_units(m, e, start)                  # on the device: no host arrays
        else:
            mant, exps = scaled.from_float(rhs[:, self.order])
            batch = mant.shape[0]
            m = backend.to_device(mant.astype(npdt, copy=False), fdt)
            e = backend.to_device(exps, ti.i32)
            start = backend.to_device(np.full(batch, -1, dtype=np.int32), ti.i32)
        t0 = time.perf_counter()
        self._substitute(m, e, start, units is not None, compile_only=True)  # compiles only
        ti.sync()
        self.compile_seconds = time.perf_counter() - t0
        self._substitute(m, e, start, units is not None)
        if self._position is None:
            self._position = backend.kernel_array(self.position, np.int32)
        om, oe = backend.empty((batch, self.n), npdt), backend.empty((batch, self.n), np.int32)
        _gather(m, e, self._position, om, oe)        # back to the cells' order
        del m, e
        logx = backend.host(om).astype(np.float64, copy=False)
        with np.errstate(divide="ignore"):
            np.log(logx, out=logx)                   # a zero: -inf, plus a finite number
        logx += backend.host(oe) * np.log(2.0)
        return logx

    def _substitute(self, m, e, start, units, compile_only=False):
        up, ui, uc, dinv = self.arrays
        ux = self.exponents
        lp, li, lc, lx = (up, ui, uc, ux) if units and self.serial else self.rows()  # (unread)
        if self.serial:
            arrays = FactorArrays(lp=lp, li=li, lc=lc, lx=lx, up=up, ui=ui, uc=uc, ux=ux,
                                  dinv=dinv, parent=self.parent)
            _substitute(arrays, start, m, e, 0 if compile_only else m.shape[0], self.scaled,
                        self.f64)
            return
        for (rows, spans), coef, backward in zip(self.schedule,
                                                 ((lp, li, lc, lx), (up, ui, uc, ux)),
                                                 (False, True)):
            for lo, hi, serial in ([(0, 0, False), (0, 0, True)] if compile_only else spans):
                _level_rows(*coef, dinv, rows, lo, hi - lo, m, e, backward, serial,
                            self.scaled, self.f64)


#: Bytes an element of a device array takes, by its Taichi type's name.
_ELEMENT_BYTES = {"i32": 4, "u32": 4, "f32": 4, "i64": 8, "u64": 8, "f64": 8, "u8": 1, "i8": 1,
                  "u16": 2, "i16": 2}


def _held_bytes(value, seen):
    """Bytes of the numpy arrays and Taichi ndarrays in ``value`` (nested in dicts, lists and
    tuples), each counted once (``seen``: the ids counted already)."""
    if id(value) in seen:
        return 0
    if isinstance(value, np.ndarray):
        seen.add(id(value))
        return int(value.nbytes) if value.base is None or id(value.base) not in seen else 0
    if isinstance(value, dict):
        return sum(_held_bytes(v, seen) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(_held_bytes(v, seen) for v in value)
    if isinstance(value, ti.Ndarray):
        seen.add(id(value))
        dtype = str(getattr(value, "dtype", "f64")).rsplit(".", 1)[-1]
        return int(np.prod(value.shape)) * _ELEMENT_BYTES.get(dtype, 8) * \
            int(np.prod(getattr(value, "element_shape", ()) or (1,)))
    return 0


def levels(lower):
    """The level schedules of the forward and the backward solve with ``L`` (CSC, strictly
    lower, a Cholesky factor's structure): ``(rows, bounds)`` each, level ``k`` the rows
    ``rows[bounds[k]:bounds[k + 1]]``.

    Row ``i`` of ``L`` holds only descendants of ``i`` in the elimination tree (whose parent
    of ``j`` is the first row of column ``j``), so a row's depth in that tree orders both
    solves: the backward one takes the rows root first (a row needs its ancestors), the
    forward one deepest first.  Depths by pointer jumping; the order is checked against
    every entry of ``L``.
    """
    n = lower.shape[0]
    counts = np.diff(lower.indptr)
    parent = tree_parents(lower.indptr, lower.indices)
    roots = parent < 0
    parent[roots] = np.flatnonzero(roots)                 # a root is its own parent here
    depth = (counts > 0).astype(np.int64)
    up = parent.copy()
    while True:                                   # depth[i] += depth[up[i]], up = up[up]
        nxt = up[up]
        if np.array_equal(nxt, up):
            break
        depth = depth + np.where(up != nxt, depth[up], 0)
        up = nxt
    columns = np.repeat(np.arange(n), counts)
    if np.any(depth[lower.indices] >= depth[columns]):
        raise RuntimeError("direct: the factor's entries do not follow its elimination tree")
    top = int(depth.max(initial=0))
    out = []
    for key in (top - depth, depth):                          # forward, backward
        rows = np.argsort(key, kind="stable")
        out.append((rows, np.searchsorted(key[rows], np.arange(top + 2))))
    return out


def launches(bounds, entries):
    """``(lo, hi, serial)`` per launch of a level schedule (:func:`levels`; ``entries[k]``
    the entries of the ``k``-th row in it): each wide level one parallel launch; runs of
    narrow ones (under ``WIDE_LEVEL`` rows) one serial launch of at most ``SERIAL_WORK``
    rows and entries, their levels in order."""
    work = np.concatenate([[0], np.cumsum(entries + 1)])
    out = []
    for lo, hi in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
        if hi - lo >= WIDE_LEVEL:
            out.append((lo, hi, False))
        elif out and out[-1][2] and work[hi] - work[out[-1][0]] <= SERIAL_WORK:
            out[-1] = (out[-1][0], hi, True)
        elif hi > lo:
            out.append((lo, hi, bool(work[hi] - work[lo] <= SERIAL_WORK)))
    return out


def _converted(saved, f64):
    """A saved factor's arrays for the running precision: a float64 file's entries that a
    float32 device cannot hold (below its smallest normal number) as mantissas and
    exponents (:func:`.scaled.from_float`; an edit's zeros are exact)."""
    if f64 or "col_exponents" in saved:
        return saved
    coef = np.asarray(saved["col_coef"])
    if coef.min(initial=1.0, where=coef > 0.0) < np.finfo(np.float32).tiny:
        return saved | dict(zip(("col_coef", "col_exponents"), scaled.from_float(coef)))
    return saved


def check_saved(saved, free):
    """Raise ``ValueError`` naming the first way the arrays ``saved`` (:meth:`Factor.export`'s,
    from a file) are not a factor of the 5-point matrix of the open cells ``free``, in one
    pass over them (O(nnz)): each array's type and shape; ``order`` a permutation; ``L`` by
    columns strictly lower, in range, rows ascending in each column, ``col_indptr`` from 0
    to its entries and never falling; the signs of an M-matrix's factor (``col_coef`` holds
    minus ``L``'s entries: each at least 0) and pivots (``1 / D`` at least 1/4, since no
    pivot exceeds the diagonal's 4), every number finite.  What it cannot see (a coefficient
    changed within its sign) the planner file's checksums do."""
    def fail(name, expected):
        raise ValueError(f"{name}: expected {expected}")

    def array(name, kinds, ndim=1):
        if name not in saved:
            fail(name, "the array (it is missing)")
        a = saved[name]
        if not isinstance(a, np.ndarray) or a.dtype.kind not in kinds or a.ndim != ndim:
            fail(name, f"a {ndim}-d array of {'integers' if kinds == 'i' else 'numbers'}, "
                       f"got {getattr(a, 'dtype', type(a).__name__)} of {np.ndim(a)} d")
        return a

    structure = free
    if "structure" in saved:
        structure = saved["structure"]
        if (not isinstance(structure, np.ndarray) or structure.dtype != bool
                or structure.shape != free.shape):
            fail("structure", f"a boolean mask of the map's shape {free.shape}")
        if np.any(free & ~structure):
            fail("structure", "cells holding every open cell of the map")
    n = int(np.count_nonzero(structure))
    for name, kinds in (("col_indptr", "i"), ("col_indices", "i"), ("order", "i"),
                        ("col_coef", "f"), ("inverse_pivots", "f")):
        array(name, kinds)
    indptr, indices, order = saved["col_indptr"], saved["col_indices"], saved["order"]
    coef, dinv = saved["col_coef"], saved["inverse_pivots"]
    if order.shape != (n,) or dinv.shape != (n,) or indptr.shape != (n + 1,):
        fail("order, inverse_pivots, col_indptr", f"{n}, {n} and {n + 1} entries for the "
             f"map's {n} cells, got {order.size}, {dinv.size} and {indptr.size}")
    nnz = indices.size
    if coef.shape != (nnz,):
        fail("col_coef", f"one number per entry of col_indices ({nnz}), got {coef.size}")
    if "col_exponents" in saved and array("col_exponents", "i").shape != (nnz,):
        fail("col_exponents", f"one per entry of col_indices ({nnz})")
    if n and (order.min() < 0 or order.max() >= n
              or np.count_nonzero(np.bincount(order, minlength=n)) != n):
        fail("order", f"a permutation of 0..{n - 1}")
    if indptr[0] != 0 or indptr[-1] != nnz or np.any(np.diff(indptr) < 0):
        fail("col_indptr", f"a non-decreasing run from 0 to the {nnz} entries")
    if nnz:
        if indices.min() < 1 or indices.max() >= n:
            fail("col_indices", f"rows in 1..{n - 1}")
        step = np.diff(indices) > 0
        step[indptr[1:-1][(indptr[1:-1] > 0) & (indptr[1:-1] < nnz)] - 1] = True
        if not step.all():
            fail("col_indices", "rows ascending within each column")
        has = np.flatnonzero(indptr[1:] > indptr[:-1])
        if np.any(indices[indptr[has]] <= has):
            fail("col_indices", "rows below the diagonal (a strictly lower factor)")
    # a NaN makes min and max NaN, and every comparison with it false
    if not (coef.min(initial=0.0) >= 0.0 and coef.max(initial=0.0) < np.inf):
        fail("col_coef", "finite numbers at least 0 (an M-matrix's factor has no positive "
                         "entry off its diagonal)")
    if not (dinv.min(initial=0.25) >= 0.25 * (1 - 1e-6) and dinv.max(initial=0.25) < np.inf):
        fail("inverse_pivots", "finite numbers at least 1/4 (no pivot of the 5-point matrix "
                               "is above 4 or at most 0)")


def tree_parents(indptr, indices):
    """The elimination tree of a factor's structure, ``L`` by columns (``indptr``,
    ``indices``, strictly lower, rows ascending in a column: QDLDL's, and so every edit's
    and saved file's): each column's parent is its first row below the diagonal, ``-1`` for
    a root (an empty column)."""
    indptr = np.asarray(indptr)
    parent = np.full(len(indptr) - 1, -1, dtype=np.int64)
    has = np.flatnonzero(indptr[1:] > indptr[:-1])
    parent[has] = np.asarray(indices)[indptr[has]]
    return parent


def _upper_structure(free, index, position):
    """The upper triangle of the 5-point matrix of ``free`` in the factor's order
    (``position``: a cell's row), by columns: ``(indptr, rows, a, b)``, each entry's two
    cells (``index`` numbers), ``b = -1`` on the diagonal."""
    import scipy.sparse as sp

    n = int(np.count_nonzero(free))
    ci, cj = couplings(free, index)
    keep = position[ci] < position[cj]
    ci, cj = ci[keep], cj[keep]
    a = np.concatenate([np.arange(n), ci])
    b = np.concatenate([np.full(n, -1), cj])
    row, col = position[a], position[np.where(b >= 0, b, a)]
    entry = sp.csc_matrix((np.arange(1, a.size + 1, dtype=np.float64), (row, col)), shape=(n, n))
    entry.sort_indices()
    which = entry.data.astype(np.int64) - 1
    return (entry.indptr.astype(np.int32), entry.indices.astype(np.int32),
            a[which].astype(np.int64), b[which].astype(np.int64))


@ti.kernel
def _mark_ancestors(parent: nd1, starts: nd1, mark: nd1):
    """``mark[k] = 1`` for every row on a path up the elimination tree from ``starts``."""
    ti.loop_config(serialize=True)
    for s in range(starts.shape[0]):
        k = starts[s]
        while k >= 0:
            if mark[k] == 1:
                break
            mark[k] = 1
            k = parent[k]


@ti.func
def _entry(coef: ti.template(), exps: ti.template(), k, scaled_factor: ti.template()):
    """Entry ``k`` of a factor (minus ``l``): its mantissa and exponent, or (a plain
    factor) its value and 0."""
    e = 0
    if ti.static(scaled_factor):
        e = exps[k]
    return coef[k], e


#: :func:`_refactor`'s arrays: the upper triangle of the matrix in the factor's order
#: (``up, ui, ux``), the elimination tree, ``L`` by columns (``lp, li, lc, lx``) and ``D``'s
#: inverse, and the work arrays (:func:`_refactor_scratch`).
RefactorArrays = ti.types.argpack(up=nd1, ui=nd1, ux=nd1, parent=nd1, lp=nd1, li=nd1, lc=nd1,
                                  lx=nd1, dinv=nd1, zm=nd1, ze=nd1, flag=nd1, pattern=nd1,
                                  stack=nd1)


@ti.kernel
def _refactor(arr: RefactorArrays, rows: nd1, lost: nd1, scaled_factor: ti.template(),
              f64: ti.template()):
    """Rows ``rows`` (ascending) of ``L`` and ``D`` again, in place, from the upper
    triangle ``up, ui, ux`` of the matrix in the factor's order (its structure the
    factor's): the up-looking ``LDL^T`` of each row -- a sparse triangular solve over the
    row's pattern, the reach of its column in the elimination tree, descendants first --
    with every other row as it is.  In scaled arithmetic: ``z = -y`` is a sum of
    non-negative terms (an M-matrix's), so no entry is lost below a float's range; stored
    as mantissas ``lc`` and exponents ``lx`` (``scaled_factor``), or as plain numbers, where
    ``lost[0]`` counts the entries that fell below their range.  A plain float64 factor's
    rows are made in plain arithmetic (twice as fast: a 1-cell edit of the ROS warehouse
    4.6 against 8.9 s), exact as QDLDL's numbers are above :data:`EXACT_FLOOR`, and
    ``lost[0]`` counts the entries below it.  ``d`` is a difference, but at least 2.  Plain
    loads and stores (Taichi makes ``+=`` on an array atomic, which cost 5x here)."""
    ti.loop_config(serialize=True)
    floor = ti.static(-1022 if f64 else -126)
    plain = ti.static(f64 and not scaled_factor)
    for q in range(rows.shape[0]):
        k = rows[q]
        d = 0.0
        top = 0
        arr.flag[k] = k
        for p in range(arr.up[k], arr.up[k + 1]):
            i = arr.ui[p]
            if i == k:
                d = arr.ux[p]
            else:
                if ti.static(plain):
                    arr.zm[i] = -arr.ux[p]
                else:
                    arr.zm[i], arr.ze[i] = scaled.normalised(-arr.ux[p], 0, f64)
                depth = 0
                while arr.flag[i] != k:                   # up the tree to a marked row
                    arr.flag[i] = k
                    arr.stack[depth] = i
                    depth = depth + 1
                    i = arr.parent[i]
                while depth > 0:                      # ancestors first, in order
                    depth = depth - 1
                    arr.pattern[top] = arr.stack[depth]
                    top = top + 1
        for r in range(top):
            j = arr.pattern[top - 1 - r]                  # descendants before ancestors
            s = arr.lp[j]
            if ti.static(plain):
                zj = arr.zm[j]
                while arr.li[s] < k:                      # the rows above k: z_i += (-l_ij) z_j
                    i = arr.li[s]
                    arr.zm[i] = arr.zm[i] + arr.lc[s] * zj
                    s = s + 1
                kj = zj * arr.dinv[j]                     # -l_kj
                d = d - zj * kj
                arr.lc[s] = kj                            # (arr.li[s] == k: the entry's place)
                if kj > 0.0 and kj < ti.static(EXACT_FLOOR):
                    lost[0] = lost[0] + 1
                arr.zm[j] = 0.0
            else:
                jm, je = arr.zm[j], arr.ze[j]
                while arr.li[s] < k:                      # the rows above k: z_i += (-l_ij) z_j
                    i = arr.li[s]
                    cm, ce = _entry(arr.lc, arr.lx, s, scaled_factor)
                    am, ae = scaled.add(arr.zm[i], arr.ze[i], cm * jm, ce + je, f64)
                    arr.zm[i], arr.ze[i] = scaled.normalised(am, ae, f64)
                    s = s + 1
                km, ke = scaled.normalised(jm * arr.dinv[j], je, f64)      # -l_kj
                d = d - jm * km * scaled.power_of_two(je + ke, f64)
                if ti.static(scaled_factor):
                    arr.lc[s], arr.lx[s] = km, ke             # (arr.li[s] == k: the entry's place)
                else:
                    arr.lc[s] = km * scaled.power_of_two(ke, f64)
                    if km > 0.0 and ke < floor:
                        lost[0] = lost[0] + 1
                arr.zm[j], arr.ze[j] = 0.0, ti.static(scaled.ZERO_EXPONENT)
        arr.dinv[k] = 1.0 / d


def _refactor_arrays(up, ui, ux, parent, lp, li, lc, lx, dinv, npdt):
    """:class:`RefactorArrays` of these and fresh work arrays for ``len(dinv)`` rows."""
    zm, ze, flag, pattern, stack = _refactor_scratch(len(dinv), npdt)
    return RefactorArrays(up=up, ui=ui, ux=ux, parent=parent, lp=lp, li=li, lc=lc, lx=lx,
                          dinv=dinv, zm=zm, ze=ze, flag=flag, pattern=pattern, stack=stack)


def _refactor_scratch(n, npdt):
    """:func:`_refactor`'s work arrays for a factor of ``n`` rows: ``z`` (zero) and the
    pattern's flags, list and stack."""
    return (np.zeros(n, dtype=npdt), np.full(n, scaled.ZERO_EXPONENT, dtype=np.int32),
            np.full(n, -1, dtype=np.int32), np.empty(n, dtype=np.int32),
            np.empty(n, dtype=np.int32))


@ti.func
def _term(coef: ti.template(), exps: ti.template(), k, m: ti.template(), e: ti.template(), b, j,
          scaled_factor: ti.template()):
    """``coef_k x_j`` for right-hand side ``b``: a mantissa and an exponent."""
    cm, ce = _entry(coef, exps, k, scaled_factor)
    return cm * m[b, j], ce + e[b, j]


@ti.func
def _row(indptr: ti.template(), indices: ti.template(), coef: ti.template(),
         exps: ti.template(), m: ti.template(), e: ti.template(), b, i, am, ae,
         scaled_factor: ti.template(), f64: ti.template()):
    """``a + sum_j coef_ij x_j`` over row ``i`` of a factor but its diagonal, in scaled
    arithmetic (``a`` is ``(am, ae)``)."""
    sm, se = am, ae
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        if j != i:
            tm, te = _term(coef, exps, k, m, e, b, j, scaled_factor)
            sm, se = scaled.add(sm, se, tm, te, f64)
    return sm, se


#: A factor's arrays as :func:`_substitute` reads them: ``L`` by rows (``lp, li, lc, lx``)
#: and by columns (``up, ui, uc, ux``: ``L^T`` by rows), ``D``'s inverse and the elimination
#: tree.
FactorArrays = ti.types.argpack(lp=nd1, li=nd1, lc=nd1, lx=nd1, up=nd1, ui=nd1, uc=nd1, ux=nd1,
                                dinv=nd1, parent=nd1)


@ti.kernel
def _substitute(fa: FactorArrays, start: nd1, m: nd2, e: nd2, batch: ti.i32,
                scaled_factor: ti.template(), f64: ti.template()):
    """Overwrite each right-hand side ``b`` (a row of ``m``, ``e``) with
    ``(I + L)^-T D^-1 (I + L)^-1 b``: the forward solve row by row
    (``y_i = b_i + sum_j (-l_ij) y_j``) -- or, for a unit vector (``start[b]``, its row,
    ``>= 0``), column by column along its path up the elimination tree (``parent``), the
    only rows it makes non-zero -- then the backward one
    (``x_i = y_i / d_i + sum_j (-l_ji) x_j``); every term is non-negative (``lc``, ``uc``
    hold minus the entries of ``L`` and ``L^T``; ``lx``, ``ux`` their exponents where the
    factor is scaled)."""
    n = fa.dinv.shape[0]
    for q in range(batch * THREAD_STRIDE):
        if q % THREAD_STRIDE == 0:
            b = q // THREAD_STRIDE
            if start[b] >= 0:
                j = start[b]
                while j >= 0:                        # y_j is final: scatter it up its column
                    for k in range(fa.up[j], fa.up[j + 1]):
                        i = fa.ui[k]
                        tm, te = _term(fa.uc, fa.ux, k, m, e, b, j, scaled_factor)
                        sm, se = scaled.add(m[b, i], e[b, i], tm, te, f64)
                        xm, xe = scaled.normalised(sm, se, f64)
                        m[b, i] = xm
                        e[b, i] = xe
                    j = fa.parent[j]
            else:
                for i in range(n):
                    am, ae = _row(fa.lp, fa.li, fa.lc, fa.lx, m, e, b, i, m[b, i], e[b, i],
                                  scaled_factor, f64)
                    xm, xe = scaled.normalised(am, ae, f64)
                    m[b, i] = xm
                    e[b, i] = xe
            for r in range(n):
                i = n - 1 - r
                am, ae = _row(fa.up, fa.ui, fa.uc, fa.ux, m, e, b, i, m[b, i] * fa.dinv[i], e[b, i],
                              scaled_factor, f64)
                xm, xe = scaled.normalised(am, ae, f64)
                m[b, i] = xm
                e[b, i] = xe


@ti.kernel
def _set_units(m: nd2, e: nd2, rows: nd1):
    """Each right-hand side ``b`` the unit vector of row ``rows[b]``, in scaled storage."""
    for b, i in m:
        m[b, i] = 0.0
        e[b, i] = scaled.ZERO_EXPONENT
    for b in rows:
        m[b, rows[b]] = 1.0
        e[b, rows[b]] = 0


@ti.kernel
def _gather(m: nd2, e: nd2, position: nd1, om: nd2, oe: nd2):
    """``om[b, k] = m[b, position[k]]`` (and ``oe``): from the factor's order to the cells'."""
    for b, k in om:
        om[b, k] = m[b, position[k]]
        oe[b, k] = e[b, position[k]]


@ti.func
def _solve_row(indptr: ti.template(), indices: ti.template(), coef: ti.template(),
               exps: ti.template(), dinv: ti.template(), m: ti.template(), e: ti.template(),
               b, i, backward: ti.template(), scaled_factor: ti.template(), f64: ti.template()):
    """Row ``i`` of the forward solve (``y_i = b_i + sum_j (-l_ij) y_j``) or of the backward
    one (``x_i = y_i / d_i + sum_j (-l_ji) x_j``) for right-hand side ``b``."""
    am = m[b, i]
    if ti.static(backward):
        am *= dinv[i]
    sm, se = _row(indptr, indices, coef, exps, m, e, b, i, am, e[b, i], scaled_factor, f64)
    xm, xe = scaled.normalised(sm, se, f64)
    m[b, i] = xm
    e[b, i] = xe


# arguments: launched per level of a triangular solve off the CPU (thousands a solve);
# each launch is mostly its arguments' cost (bench/results/argpack-cpu.md).
@ti.kernel
def _level_rows(indptr: nd1, indices: nd1, coef: nd1, exps: nd1, dinv: nd1, rows: nd1,
                lo: ti.i32, count: ti.i32, m: nd2, e: nd2, backward: ti.template(),
                serial: ti.template(), scaled_factor: ti.template(), f64: ti.template()):
    """Rows ``rows[lo:lo + count]`` of a triangular solve for every right-hand side: all in
    parallel (one level), or one after the other (a run of narrow levels)."""
    if ti.static(serial):
        for b in range(m.shape[0]):
            for k in range(count):
                _solve_row(indptr, indices, coef, exps, dinv, m, e, b, rows[lo + k], backward,
                           scaled_factor, f64)
    else:
        for b, k in ti.ndrange(m.shape[0], count):
            _solve_row(indptr, indices, coef, exps, dinv, m, e, b, rows[lo + k], backward,
                       scaled_factor, f64)


def green_applies(scene):
    """Whether ``scene``'s field is a normalised Green's function of its map: one goal
    cell, and every wall and the outside at temperature 1 (``w = 0``)."""
    return (scene.outside == 1.0 and np.count_nonzero(scene.kind == GOAL) == 1
            and not np.any((scene.values != 1.0) & (scene.kind == WALL)))


#: Entries of a factor per ``n log2 n`` (``n`` free cells) that :func:`estimate_bytes`
#: assumes: the most measured, on open square grids (1.85 at 256^2, 2.07 at 512^2, 2.23 at
#: 1024^2; the shared maps 0.05-1.5), rounded up.
FILL_PER_N_LOG_N = 2.5
#: Bytes a factor entry costs at the peak of a set-up: the factorization's own copy, the
#: copy handed back to Python and the device's (an index and a float64 each).
PEAK_BYTES_PER_ENTRY = 3 * 12


def estimate_bytes(cells):
    """The memory a factorization of ``cells`` free cells may take at its peak (an upper
    estimate: ``FILL_PER_N_LOG_N`` entries per ``n log2 n``, ``PEAK_BYTES_PER_ENTRY`` each)."""
    n = max(int(cells), 2)
    return int(FILL_PER_N_LOG_N * n * np.log2(n) * PEAK_BYTES_PER_ENTRY + 64 * n)


#: A cold set-up and first goal measured on this project's 2-core VM: city-1024's 656,602
#: free cells in 1.7-1.9 s; :func:`estimate_seconds` scales it as a nested dissection's
#: work does, ``n^1.5``.
SETUP_MEASURED = (656_602, 1.9)


def estimate_seconds(cells):
    """About how long a factorization of ``cells`` free cells and its first goal take (an
    order of magnitude, to tell a user what the faster way would cost)."""
    n, seconds = SETUP_MEASURED
    return seconds * (max(int(cells), 1) / n) ** 1.5


#: Bytes of factorizations :data:`FACTORS` keeps by default (on the device).
FACTOR_CACHE_BYTES = 4 << 30


def _key(base):
    return (base.shape, hashlib.sha1(np.packbits(base).tobytes()).hexdigest(), backend.generation())


class FactorCache:
    """The factorizations of one process, by map content (the open cells) and Taichi start,
    bounded in bytes: the newest always kept, the oldest dropped first once they hold more
    than ``limit``.  Every solve of a map in one process (a planner's, a suite task's, the
    scenarios') shares one factorization; a factor is the map's whichever way it was made
    (a cold set-up, an edit's, a planner file's), so no field depends on which it holds.
    ``lt.factor_cache`` is this process's; :meth:`info` says what it holds, :meth:`clear`
    empties it (the next solve of each map factors it cold)."""

    def __init__(self, limit=FACTOR_CACHE_BYTES):
        self.limit = limit
        self._factors = collections.OrderedDict()
        self._offered = {}     # saved factors' arrays for maps not yet factored, by content

    def factor(self, base):
        """The :class:`Factor` of the open cells ``base`` (a mask): the one held, or one
        made from the arrays :meth:`offer` put here, or a fresh one; kept as the newest."""
        key = _key(base)
        if key not in self._factors:
            return self.keep(base, Factor(base, saved=self._offered.pop(key[:2], None)), key)
        self._factors.move_to_end(key)
        return self._factors[key]

    def keep(self, base, factor, key=None):
        """Hold ``factor`` (of the open cells ``base``; ``key`` its key where the caller has
        it) as the newest, the oldest out while they hold more than ``limit`` bytes, and the
        factors of an earlier Taichi start (whose device arrays went with it); returns
        ``factor``."""
        key = _key(base) if key is None else key
        for stale in [k for k in self._factors if k[2] != key[2]]:
            del self._factors[stale]
        self._factors[key] = factor
        self._factors.move_to_end(key)
        while len(self._factors) > 1 and self.nbytes > self.limit:
            self._factors.popitem(last=False)
        return factor

    def offer(self, base, saved):
        """Have the next :meth:`factor` of the open cells ``base`` take the arrays ``saved``
        (:meth:`Factor.export`'s; a planner file named on the command line) instead of
        factoring."""
        self._offered[_key(base)[:2]] = saved

    @property
    def nbytes(self):
        return sum(f.nbytes for f in self._factors.values())

    def info(self):
        """What the cache holds: ``{"factors": [(cells, bytes), ...] oldest first, "bytes",
        "limit", "offered"}`` (saved factors waiting for their map)."""
        return {"factors": [(f.n, f.nbytes) for f in self._factors.values()],
                "bytes": self.nbytes, "limit": self.limit, "offered": len(self._offered)}

    def clear(self):
        """Drop every factorization and offer (a cold set-up next time: the benches time one)."""
        self._factors.clear()
        self._offered.clear()

    def __repr__(self):
        i = self.info()
        return (f"FactorCache({len(i['factors'])} factors, {i['bytes'] / 2**20:.1f} MiB of "
                f"{i['limit'] / 2**20:.0f} MiB)")


#: This process's factorizations (``lt.factor_cache``).
FACTORS = FactorCache()


#: Goals a unit solve takes at a time: its work arrays (24 bytes a cell a goal) are then
#: the same memory each time, not fresh pages (a fresh 2 MiB costs about 0.9 ms here in page
#: faults): a fresh planner's batch of 64 maze512 goals, 10.5-11.0 against 7.4 ms a goal.
SOLVE_CHUNK = 8


def green_fields(scenes, memory):
    """Log fields of one-goal scenes on one map (each ``green_applies``) from one
    factorization of the map: ``log w = log G_g - log G_g[g] + log(1 - u_goal)``, the
    goals' solves ``SOLVE_CHUNK`` at a time (fewer where ``memory`` bytes allow fewer).
    Returns the fields and the seconds spent compiling."""
    base = scenes[0].kind != WALL
    factor = FACTORS.factor(base)
    size = max(1, min(SOLVE_CHUNK, memory // (32 * factor.n + 16 * base.size)))
    rows_at = np.flatnonzero(factor.free)            # the factor's rows' cells, flat
    blocked = np.flatnonzero(factor.free & ~base)    # cells an edit blocked (rows of their own)
    out = []
    for k in range(0, len(scenes), size):
        batch = scenes[k:k + size]
        at = [int(np.flatnonzero(s.kind.ravel() == GOAL)[0]) for s in batch]
        goals = factor.index.ravel()[at]
        for s, a, g, row in zip(batch, at, goals, factor.solve(units=goals)):
            field = np.full(s.kind.size, -np.inf)
            field[rows_at] = row - row[g] + np.log(1.0 - s.values.flat[a])
            field[blocked] = -np.inf
            out.append(field.reshape(s.shape))
    return out, factor.compile_seconds


def scene_field(scene):
    """The log field of any scene whose fixed temperatures are at most 1: its free cells
    factored, the fixed cells' ``w = 1 - u`` on the right-hand side.  Returns the field and
    the seconds spent compiling."""
    free = scene.kind == 0
    factor = Factor(free)
    w = np.pad(1.0 - scene.values, 1, constant_values=1.0 - scene.outside)
    w[1:-1, 1:-1][free] = 0.0
    rhs = np.zeros(factor.n)
    rows, cols = np.nonzero(free)
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        rhs += w[rows + 1 + dr, cols + 1 + dc]
    field = np.empty(scene.shape)
    with np.errstate(divide="ignore"):
        field[~free] = np.log(1.0 - scene.values[~free])
    field[free] = factor.solve(rhs[None, :])[0]
    return field, factor.compile_seconds


def convert(logw, scene, representation):
    """A log field as ``representation``: ``log w``, ``w`` (zero below float64's range) or
    ``u = 1 - w`` (fixed cells exactly the scene's temperatures)."""
    if representation == "log":
        return logw
    w = np.exp(logw)
    if representation == "complement":
        return w
    return np.where(scene.kind == 0, 1.0 - w, scene.values)


def solve_family(scenes, opts):
    """The direct method's results for ``scenes`` (one map): the map's factorization (from
    the per-process cache, :data:`FACTORS`) when each is a one-goal scene with cold
    walls, else one factorization per scene."""
    t0 = time.perf_counter()
    if all(green_applies(s) for s in scenes):
        fields, compile_seconds = green_fields(scenes, opts.memory)
    else:
        done = [scene_field(s) for s in scenes]
        fields, compile_seconds = [f for f, _ in done], sum(c for _, c in done)
    seconds = (time.perf_counter() - t0 - compile_seconds) / len(scenes)
    return [SolveResult(
        u=convert(f, s, opts.representation), iterations=0, converged=True,
        max_change=float("nan"), omega=float("nan"), method="direct", arch=opts.arch,
        precision=opts.precision, seconds=seconds, compile_seconds=compile_seconds,
        history=np.zeros(0), tol=float("nan"), free_cells=int(np.count_nonzero(s.free)),
        representation=opts.representation) for s, f in zip(scenes, fields)]


register(Method("direct", relaxed=False, solver=solve_family, tols={},
                representations=("log", "complement", "temperature"),
                criteria=dict.fromkeys(("log", "complement", "temperature"), "exact"),
                description="sparse LDL^T factorization (QDLDL) and exact triangular solves in "
                            "scaled storage"))
