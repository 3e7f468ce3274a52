"""The registry of solver methods: a plain dict from name to :class:`Method`.

A method is a relaxation (a unit and how it sweeps: the paper's five, run by the
sweep driver) or a family with a solver of its own behind the same contract:
``solver(scenes, options)`` returns one :class:`.result.SolveResult` per scene.
Each method says which representations it solves, what its tolerance means and what it
accepts, and checks a solve's options itself (:meth:`Method.check`): the registry is the
one source of those rules.  Adding a method is one module and one ``register`` line.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import LbbcError
from ..validation import positive

METHODS = {}

#: The stopping rules a tolerance can mean (``SolveResult.criterion``), each with how a
#: summary names the measure it stopped on: the largest change of the last sweep
#: ``max |u' - u|``, its largest relative change ``max |w' - w| / w'``, the relative error
#: that change and the rate it falls at leave (:func:`.result.estimated_error`), the
#: largest residual over 4, or none (a direct solve, exact to rounding).
CRITERIA = {"max change": "max change", "relative change": "max relative change",
            "estimated error": "estimated relative error", "residual": "max |r|/4",
            "exact": "exact"}
#: float32 resolves about 1e-7 of the field's range: a tolerance below this cannot be met.
F32_TOL_FLOOR = 1e-6
#: A default tolerance in float32 is at least this: SOR's change stalls near 1e-6 there.
F32_DEFAULT_TOL = 1e-5


@dataclass(frozen=True)
class Method:
    """A solver method.

    Attributes
    ----------
    name : str
    unit : (int, int)
        Rows and columns of the unit a relaxation solves at once (1x1: point methods).
    jacobi : bool
        Two buffers, every unit from the previous iteration (no colours).
    relaxed : bool
        Takes a relaxation factor omega (a number in (0, 2) or ``"auto"``); any other
        method takes none (``omega=None`` or ``"auto"``, which leave it to the method).
    solver : callable, optional
        ``solver(scenes, options)`` for a family of its own; ``None`` for a relaxation.
    representations : tuple of str
        The fields it solves.
    tols : dict, optional
        Default tolerance per representation; empty for a method without iterations.
    criteria : dict
        What ``tol`` bounds, per representation (a key of :data:`CRITERIA`).
    description : str
    system : str
        The discrete system its field solves, which its check measures (:mod:`.check`):
        ``"five-point"``, ``"half-sweep"`` (:mod:`.halfsweep`) or ``"nine-point"``
        (:mod:`.ninepoint`).
    growth : float
        How its seconds grow with the free cells ``n`` on maps of one kind, as ``n^growth``
        (from the measured scaling: a relaxation at its optimal omega and a factorization
        1.5, Gauss-Seidel and Jacobi 2, multigrid 1): what the bench extrapolates its
        before-run estimate from.
    """

    name: str
    unit: tuple = (1, 1)
    jacobi: bool = False
    relaxed: bool = True
    solver: object = None
    representations: tuple = ("temperature", "complement")
    tols: dict = field(default_factory=lambda: {"temperature": 1e-10, "complement": 1e-10})
    criteria: dict = field(default_factory=lambda: {"temperature": "max change",
                                                    "complement": "relative change"})
    description: str = ""
    growth: float = 1.5
    system: str = "five-point"

    @property
    def iterative(self):
        """Has iterations, a tolerance and a bound on them."""
        return bool(self.tols)

    def criterion(self, representation):
        return self.criteria[representation]

    def check(self, scene, representation, omega, tol, max_iter, initial, precision,
              default_max_iter):
        """``(omega, tol, max_iter)`` checked for a solve of ``scene``, or a one-line
        :class:`LbbcError` naming the option and what this method takes."""
        from .omega import check_omega

        if representation not in self.representations:
            takers = [m.name for m in METHODS.values() if representation in m.representations]
            other = " or ".join(f"representation={r!r}" for r in self.representations)
            raise LbbcError(f"method: {self.name} does not solve the {representation} field; "
                            f"expected one of {', '.join(takers)} for it, or {other}")
        if self.relaxed:
            omega = check_omega("auto" if omega is None else omega)
        elif omega not in (None, "auto"):
            raise LbbcError(f"omega: the {self.name} method does not relax; expected no omega, "
                            f"or one of {', '.join(relaxing())} with omega={omega!r}")
        if not self.iterative:
            for key, value in (("tol", tol), ("max_iter", max_iter), ("initial", initial)):
                if value is not None:
                    raise LbbcError(f"{key}: the {self.name} method has no iterations; "
                                    f"expected no {key}, or an iterative method "
                                    f"({', '.join(iterative_for(representation))})")
            return omega, None, None
        floor = F32_TOL_FLOOR if precision == "f32" else 0.0
        if tol is None:
            tol = max(self.tols[representation], F32_DEFAULT_TOL if precision == "f32" else 0.0)
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (tol > 0 and math.isfinite(tol)):
            raise LbbcError(f"tol: expected a positive number, got {tol!r}")
        if tol < floor:
            raise LbbcError(f"tol: {tol:g} is below what float32 can resolve; expected tol >= "
                            f"{floor:g} with precision f32 (use f64 for smaller)")
        max_iter = default_max_iter if max_iter is None else positive(max_iter, "max_iter")
        if initial is not None and np.shape(initial) != scene.shape:
            raise LbbcError(f"initial: expected an array of shape {scene.shape}, got "
                            f"{np.shape(initial)}")
        return omega, float(tol), int(max_iter)


def register(method):
    METHODS[method.name] = method
    return method


def available_methods(representation=None):
    """Names of the registered methods (those that solve ``representation``, if given), in
    registration order."""
    return [n for n, m in METHODS.items()
            if representation is None or representation in m.representations]


def relaxing():
    """Names of the methods that take an omega."""
    return [n for n, m in METHODS.items() if m.relaxed]


def iterative_for(representation):
    return [n for n, m in METHODS.items() if m.iterative and representation in m.representations]


def tol_help():
    """Each iterative family's default tolerance and what it bounds, for ``--tol``'s help."""
    seen = {}
    for m in METHODS.values():
        for rep, tol in m.tols.items():
            seen.setdefault((tol, m.criteria[rep], rep), []).append(m.name)
    return "; ".join(f"{'/'.join(names)} on the {rep}: {tol:g} ({crit})"
                     for (tol, crit, rep), names in seen.items())


@dataclass(frozen=True)
class SolveOptions:
    """What a solver is asked for, checked (see :func:`lbbc_taichi.solvers.solve`).

    ``tol`` and ``max_iter`` are ``None`` for a method without iterations; ``memory``
    bounds the bytes a batch of fields may take; ``progress(iterations, change)``;
    ``note`` why the method is not the one asked for (the results carry it); ``chosen``
    whether the caller named the method (a default one may hand a field on, see
    :func:`lbbc_taichi.solvers._solve`).
    """

    method: Method
    representation: str
    omega: object
    tol: float
    max_iter: int
    initial: object
    progress: object
    arch: str
    precision: str
    memory: int
    note: str = ""
    chosen: bool = True
