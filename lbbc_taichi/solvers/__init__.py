"""Harmonic-field solvers: Jacobi, GS, SOR, EGSOR and 4EGSOR as red-black Taichi kernels,
the log field's ordered sweeps (:mod:`.ordered`) and the direct method (:mod:`.direct`)."""

import os
import warnings
from dataclasses import replace

import numpy as np

from ..errors import DirectInexactWarning, DirectTooLargeWarning, LbbcError, NotConvergedWarning
from ..representation import DEFAULT, REPRESENTATIONS, check_representation
from ..scene import WALL
from ..scene.model import walls_digest
from ..validation import positive
from . import point, block, direct, multigrid, halfsweep, ninepoint  # noqa: F401,I001  (registers the methods, in order)
from . import check, ordered  # noqa: F401  (ordered registers the log field's sweeps)
from .direct import FACTORS as factor_cache
from .omega import check_omega, optimal_omega
from .registry import F32_TOL_FLOOR, METHODS, Method, SolveOptions, available_methods
from .relax import relax
from .result import SolveResult
from .spectrum import jacobi_radius

#: The method ``method=None`` picks: exact and fastest for the log field; the paper's for
#: the temperature and its complement.
DEFAULT_METHOD = {"log": "direct", "temperature": "4egsor", "complement": "4egsor"}
#: The memory a factorization may take (``direct.estimate_bytes``), as a share of the
#: memory free when it starts: above it the log field's default is the ordered sweeps of
#: 4EGSOR's unit (``LARGE_LOG_METHOD``), with a :class:`DirectTooLargeWarning`.
DIRECT_MEMORY_SHARE = 0.5
#: The log field's default for a map whose factorization would not fit.
LARGE_LOG_METHOD = "ordered-4eg"
#: The memory a batch of fields (``solve_many``) may take unless the caller says otherwise.
BATCH_MEMORY = 1 << 29
#: Sweeps the log field's ordered sweeps may take by default, per cell of ``H + W``: the
#: most measured is 22,812 sweeps on a 512^2 city map (22 per cell of H + W); the shared
#: maps take 666-674 at 512^2.
ORDERED_SWEEPS_PER_SIDE = 40


def direct_budget():
    """Bytes a factorization may take now: ``DIRECT_MEMORY_SHARE`` of the free memory."""
    from ..scene.model import available_memory

    return int(DIRECT_MEMORY_SHARE * available_memory())


def get_method(name):
    """The registered :class:`Method` called ``name``."""
    if name not in METHODS:
        raise LbbcError(f"method: unknown method {name!r}; expected one of {', '.join(METHODS)}")
    return METHODS[name]


def default_max_iter(scene, representation="temperature"):
    """The default bound on iterations: enough for Gauss-Seidel on this grid to reach 1e-10
    (about 3 N^2 for N^2) for the temperature and the complement;
    ``ORDERED_SWEEPS_PER_SIDE (H + W)`` ordered sweeps for the log field."""
    h, w = scene.shape
    if representation == "log":
        return max(10_000, ORDERED_SWEEPS_PER_SIDE * (h + w))
    return max(10_000, 4 * max(h, w) ** 2)


#: The stencils a solve may name (``stencil=``): the five-point Laplacian, or the nine-point
#: one (:mod:`.ninepoint`), built for these methods' units.
STENCILS = ("5", "9")


def on_stencil(method, stencil, representation):
    """The method that runs ``method`` (or the representation's default) on ``stencil``:
    on ``"9"`` the five-point relaxation's nine-point kin (``sor`` -> ``sor9``, see
    :data:`.ninepoint.KIN`); ``None`` leaves ``method`` as it is.  A combination that is not
    built is refused in one line."""
    if stencil is None:
        return method
    stencil = str(stencil)
    if stencil not in STENCILS:
        raise LbbcError(f"stencil: {stencil!r} is not a stencil; expected one of "
                        f"{', '.join(STENCILS)}")
    name = method or DEFAULT_METHOD[representation]
    five = {nine: plain for plain, nine in ninepoint.KIN.items()}
    if stencil == "5":
        if name in five:
            raise LbbcError(f"stencil: {name} is a nine-point method; expected stencil 9, or "
                            f"{five[name]} on the five-point one")
        return method
    if name in five:
        return name
    if name not in ninepoint.KIN:
        built = ", ".join(ninepoint.KIN)
        raise LbbcError(f"stencil: {name} is not built on the nine-point stencil; expected one "
                        f"of {built} (the temperature only)")
    return ninepoint.KIN[name]


def _options(scene, method, omega, tol, max_iter, initial, progress, representation,
             memory=None, stencil=None):
    """Check a solve's arguments against ``scene``: the method checks its own options
    (:meth:`.registry.Method.check`); returns the :class:`SolveOptions`, or a one-line
    :class:`LbbcError` naming the argument."""
    from .. import backend

    check_representation(representation)
    method = on_stencil(method, stencil, representation)
    note, chosen = "", method is not None
    if (method or DEFAULT_METHOD[representation]) == "direct":
        cells = int(np.count_nonzero(scene.kind != WALL))
        need, budget = direct.estimate_bytes(cells), direct_budget()
        if need > budget:
            what = (f"{scene.name or 'scene'}: direct: a factorization of {cells:,} cells may "
                    f"take {need / 2**30:.1f} GiB, more than the {budget / 2**30:.1f} GiB "
                    "it may use")
            if method == "direct":
                raise LbbcError(f"{what}; expected a smaller map, or another method "
                                f"({LARGE_LOG_METHOD} for the log field)")
            note = f"{what}: the {LARGE_LOG_METHOD} sweeps solve it instead"
            warnings.warn(DirectTooLargeWarning(note), stacklevel=4)
            method = LARGE_LOG_METHOD
    if method is None:
        method = DEFAULT_METHOD[representation]
    m = get_method(method)
    arch, precision = backend.require()
    omega, tol, max_iter = m.check(scene, representation, omega, tol, max_iter, initial,
                                   precision, default_max_iter(scene, representation))
    if representation == "log" or not m.iterative:
        fixed = scene.values[scene.kind != 0]
        if (fixed > 1.0).any() or scene.outside > 1.0:
            raise LbbcError(f"{scene.name or 'scene'}: representation: the {m.name} method on the "
                            f"{representation} field works with w = 1 - u >= 0, which needs every "
                            "fixed temperature <= 1; expected a relaxation method on the "
                            "temperature or the complement for hotter walls")
        if not (fixed < 1.0).any():
            raise LbbcError(f"{scene.name or 'scene'}: goal: w = 1 - u is zero everywhere on a "
                            "scene without a cell colder than 1; expected a goal")
    memory = BATCH_MEMORY if memory is None else positive(memory, "memory", "number of bytes")
    return SolveOptions(method=m, representation=representation, omega=omega, tol=tol,
                        max_iter=max_iter, initial=initial, progress=progress, arch=arch,
                        precision=precision, memory=int(memory), note=note, chosen=chosen)


def solve(scene, method=None, *, omega=None, tol=None, max_iter=None, initial=None,
          progress=None, representation=DEFAULT, stencil=None):
    """Solve Laplace's equation on ``scene``: walls and goal fixed, free cells harmonic.

    Parameters
    ----------
    scene : Scene
    method : str, optional
        One of :func:`available_methods` that solves ``representation``: the paper's
        relaxations ``jacobi``, ``gs``, ``sor``, ``egsor``, ``4egsor`` and the multigrid
        ``mg``, ``mgcg`` for the temperature and the complement; the ordered sweeps
        ``ordered-gs``, ``ordered-eg``, ``ordered-4eg`` for the log field (:mod:`.ordered`);
        ``direct`` (one sparse factorization and exact triangular solves, :mod:`.direct`)
        for all three.  Default: ``direct`` for the log field (``ordered-4eg``, with a
        :class:`DirectTooLargeWarning`, where a factorization may take more memory than
        ``direct_budget()``; a direct field that fails its check -- off the CPU, the float64
        factor of a large cluttered map can lose couplings below float64's range -- is
        finished by ``ordered-4eg``'s sweeps from it, with a :class:`DirectInexactWarning`;
        a named ``direct`` raises instead), ``4egsor`` for the temperature and the
        complement (``DEFAULT_METHOD``).  A method that does not solve the representation
        is refused in one line naming those that do.
    omega : float in (0, 2), "auto" or None
        Relaxation factor of ``sor``, ``egsor`` and ``4egsor`` (default ``"auto"``: Young's
        ``2 / (1 + sqrt(1 - mu^2))``, raised by 2 % of its distance to 2
        (:func:`.omega.auto_omega`), with ``mu`` the scene's (block) Jacobi spectral radius,
        estimated by Lanczos first (:mod:`.spectrum`; its time is part of ``seconds``,
        reported in ``omega_seconds``).  Every other method relaxes nothing and refuses a
        number (``None`` or ``"auto"`` only).
    tol : float, optional
        Stop after the first iteration whose measure falls below ``tol``
        (``SolveResult.criterion`` says which: the largest change for the temperature's
        relaxations, the largest relative change for the complement's, the relative error
        that change and the rate it falls at leave for the log field's sweeps
        (:func:`.result.estimated_error`), the residual over 4 for multigrid).  Default:
        the method's (:func:`.registry.tol_help`; 1e-10, 1e-5 for the log field's sweeps,
        1e-12 for multigrid), at least 1e-5 by default in float32, where a given one must
        be at least 1e-6.  Not for ``direct``.
    max_iter : int, optional
        Bound on iterations; reaching it returns ``converged=False`` (default
        :func:`default_max_iter`).  Not for ``direct``.
    initial : ndarray, optional
        Start values of the free cells, in the representation (default 0, as in the
        paper; ``-inf`` for ``log``).  Not for ``direct``.
    progress : callable, optional
        ``progress(iterations, max_change)`` after every read-back.
    representation : {"log", "temperature", "complement"}
        What is stored and iterated: ``p = log w`` of the complement ``w = 1 - u``, which
        never underflows and guides from every connected cell (the default); the paper's
        ``u`` (walls 1, goal 0); or ``w`` itself (walls 0, goal 1), which keeps relative
        precision down to ~1e-308 where ``1 - u`` is lost next to 1.0.  ``max_change`` is
        ``max |w' - w| / w'`` for the log field and the complement, ``max |u' - u|`` for
        the temperature.  With ``omega="auto"`` or a fixed omega above 1 the complement
        is solved in two phases (:func:`.relax.two_phases`).
    stencil : {"5", "9"}, optional
        The Laplacian: ``"9"`` runs the named relaxation's nine-point kin (``gs``, ``sor``,
        ``egsor``, ``4egsor`` -> ``gs9`` ... ``4egsor9``, the temperature only,
        :mod:`.ninepoint`); any other method on it is refused in one line.  Default: the
        method's own (five-point but for the nine-point names).

    Returns
    -------
    SolveResult
        Checked before it is returned (:mod:`.check`): its ``residual`` is the equation's,
        and a field that stopped as converged with a residual above what its criterion
        allows, or with values that are not finite on the goal's region, raises
        :class:`LbbcError` instead.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(32).outer_wall().goal((16, 16)).build()
    >>> field = lt.solve(scene)                       # the log field, direct
    >>> field.converged, field.criterion
    (True, 'exact')
    >>> lt.solve(scene, "4egsor", representation="temperature").criterion
    'max change'

    Notes
    -----
    The stopping rule bounds the last change, not the error: the error is about
    ``rho / (1 - rho)`` times the change, ``rho`` the iteration's convergence
    rate, so Jacobi and Gauss-Seidel (rho near 1) stop far from the solution
    at a tolerance that leaves SOR and the block methods within 1e-8.
    """
    opts = _options(scene, method, omega, tol, max_iter, initial, progress, representation,
                    stencil=stencil)
    return _solve([scene], opts)[0]


def _solve(scenes, opts):
    """One :class:`SolveResult` per scene (one shape), by the method's family, each checked
    (:mod:`.check`): a field that says it converged and is not a solution is an error --
    but for the log field's default, the direct method, whose failed field goes on to the
    ordered sweeps (:func:`_finish_inexact`)."""
    m = opts.method
    results = (m.solver(scenes, opts) if m.solver is not None
               else [relax(scene, opts) for scene in scenes])
    limit = check.bound(m.iterative, opts.tol, opts.precision)
    crit = m.criterion(opts.representation)
    walls = _walls_digests(scenes)

    def checked(pair):
        (s, r), key = pair, walls[id(pair[0])]
        try:
            return replace(r, residual=check.verify(s, r, limit, crit, m.system), criterion=crit,
                           note=opts.note, walls=key)
        except LbbcError:
            if m.name != "direct" or opts.chosen:      # (a default direct is the log field's)
                raise
            return None                    # handed on below (kernels from this thread only)

    if len(scenes) > 1:                          # numpy's ufuncs let go of the GIL: the
        from concurrent.futures import ThreadPoolExecutor   # checks of a batch in threads

        with ThreadPoolExecutor(min(len(scenes), os.cpu_count() or 1)) as pool:
            out = list(pool.map(checked, zip(scenes, results)))
    else:
        out = [checked((scenes[0], results[0]))]
    out = [_finish_inexact(s, r, opts) if c is None else c for s, r, c in zip(scenes, results, out)]
    short = [r for r in out if not r.converged]
    if short:
        r = short[0]
        warnings.warn(NotConvergedWarning(
            f"{m.name} did not converge in {r.iterations} iterations ({crit} "
            f"{r.measure:.3g} > tol {r.tol:g}) for {len(short)} of {len(out)} field(s); "
            f"raise max_iter{' or use the direct method' if m.name != 'direct' else ''}"),
            stacklevel=3)
    return out


def _walls_digests(scenes):
    """Each scene's :func:`.walls_digest` by ``id``, hashed once for scenes of equal walls
    (a batch's goals)."""
    out, first = {}, None
    for s in scenes:
        if first is not None and np.array_equal(s.kind == WALL, first.kind == WALL):
            out[id(s)] = out[id(first)]
        else:
            first, out[id(s)] = s, walls_digest(s)
    return out


def _finish_inexact(scene, result, opts):
    """The log field of ``scene`` by ``LARGE_LOG_METHOD``'s sweeps, in place of the direct
    method's ``result``, which failed its check: on a large cluttered map the float64
    factorization can lose couplings below float64's range (a random 1024^2 map lost 5,536
    entries of its factor; its fields went wrong where they fall below about e^-700).  On
    the CPU such a factor is made again in scaled arithmetic (:data:`.direct.EXACT_FLOOR`);
    a device keeps the float64 one.  The sweeps start cold, from a subsolution, as they
    always do: a field that failed its check is not one, and from it the iterates would not
    be valid descents from the first sweep on."""
    r = check.residual(scene, result.u, "log", precision=result.precision)
    note = (f"{scene.name or 'scene'}: direct: the field failed its check (residual {r:.3g}; "
            "its factor can lose couplings below float64's range): the "
            f"{LARGE_LOG_METHOD} sweeps solved it again")
    warnings.warn(DirectInexactWarning(note), stacklevel=5)
    opts = _options(scene, LARGE_LOG_METHOD, None, None, None, None, opts.progress, "log")
    out = _solve([scene], replace(opts, note=note))[0]
    return replace(out, seconds=out.seconds + result.seconds,
                   compile_seconds=out.compile_seconds + result.compile_seconds)


def solve_many(scene, goals, method=None, *, memory=None, **options):
    """One :class:`SolveResult` per goal of ``goals`` on ``scene``'s walls.

    Each result equals ``solve(scene.with_goal(goal), method, **options)``, computed
    together: ``direct`` factors the map once and solves every goal from it; the log
    field's sweeps advance a batch of fields in the same kernel launches; both run the
    fields of a batch side by side, one per thread on the CPU.  A batch holds as many
    fields as ``memory`` bytes allow (default ``BATCH_MEMORY``, 512 MiB).  The
    temperature and the complement are solved one goal after the other.

    Parameters
    ----------
    goals : sequence of (row, col)
        Distinct free cells.
    memory : int, optional
        Bytes a batch may take.
    **options
        As for :func:`solve` (``omega``, ``tol``, ``max_iter``, ``representation``,
        ``progress``, ``stencil``).

    Examples
    --------
    >>> import numpy as np
    >>> import lbbc_taichi as lt
    >>> scene = lt.SceneBuilder(32).outer_wall().build()
    >>> a, b = lt.solve_many(scene, [(5, 5), (20, 9)])
    >>> bool(np.allclose(a.u, lt.solve(scene.with_goal((5, 5))).u, rtol=0, atol=1e-12))
    True
    """
    scenes = _goal_scenes(scene, goals)
    known = {"omega", "tol", "max_iter", "representation", "progress", "stencil"}
    if set(options) - known:
        raise LbbcError(f"{sorted(set(options) - known)[0]}: not an option of solve_many; "
                        f"expected {', '.join(sorted(known))} or memory")
    opts = _options(scenes[0], method, options.get("omega"), options.get("tol"),
                    options.get("max_iter"), None, options.get("progress"),
                    options.get("representation", DEFAULT), memory, options.get("stencil"))
    return _solve(scenes, opts)


def _goal_scenes(scene, goals):
    """``scene`` with each of ``goals`` (distinct free cells) as its goal, or a one-line error."""
    try:
        goals = [tuple(g) for g in goals]
    except TypeError:
        raise LbbcError(f"goals: expected a sequence of [row, col] cells, got {goals!r}") from None
    if not goals:
        raise LbbcError("goals: the list is empty; expected at least one [row, col] cell")
    scenes = [scene.with_goal(g) for g in goals]              # each: in the grid, not a wall
    seen = set()
    for s in scenes:
        if s.goal in seen:
            raise LbbcError(f"goals: [{s.goal[0]}, {s.goal[1]}] appears twice; expected distinct goals")
        seen.add(s.goal)
    return scenes


def omega_scan(scene, method, omegas, *, tol=None, max_iter=None, representation="temperature",
               progress=None):
    """The paper's procedure: iterations to converge for each omega (each solve as
    :func:`solve` runs it: the complement over-relaxed in two phases; the log field and the
    direct method take no omega, and say so).

    Returns
    -------
    dict
        ``{omega: iterations}`` (``None`` where ``max_iter`` was reached); ``progress(k,
        omega, iterations)`` after the ``k``-th.
    """
    out = {}
    for k, w in enumerate(omegas, start=1):
        r = solve(scene, method, omega=float(w), tol=tol, max_iter=max_iter,
                  representation=representation)
        out[float(w)] = r.iterations if r.converged else None
        if progress:
            progress(k, float(w), out[float(w)])
    return out


__all__ = ["solve", "solve_many", "factor_cache", "omega_scan", "available_methods", "get_method", "SolveResult",
           "Method", "METHODS", "optimal_omega", "check_omega", "jacobi_radius",
           "REPRESENTATIONS", "F32_TOL_FLOOR", "default_max_iter"]
