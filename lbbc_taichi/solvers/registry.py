"""The registry of solver methods: a plain dict from name to :class:`Method`.

A method is a relaxation (a unit and how it sweeps: the paper's five, run by the
sweep driver) or a family with a solver of its own behind the same contract:
``solver(scenes, options)`` returns one :class:`.result.SolveResult` per scene.
Adding a method is one module and one ``register`` line.
"""

from dataclasses import dataclass

METHODS = {}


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
        Accepts a relaxation factor omega; otherwise omega is 1.
    iterative : bool
        Has iterations, a tolerance and a bound on them.
    solver : callable, optional
        ``solver(scenes, options)`` for a family of its own; ``None`` for a relaxation.
    tol : float, optional
        The method's default tolerance (``None``: the representation's).
    log : bool
        Solves the log field (which needs every value to its relative precision).
    description : str
    """

    name: str
    unit: tuple = (1, 1)
    jacobi: bool = False
    relaxed: bool = True
    iterative: bool = True
    solver: object = None
    tol: float = None
    log: bool = True
    description: str = ""


def register(method):
    METHODS[method.name] = method
    return method


def available_methods():
    """Names of the registered methods, in registration order."""
    return list(METHODS)


@dataclass(frozen=True)
class SolveOptions:
    """What a solver is asked for, checked (see :func:`lbbc_taichi.solvers.solve`).

    ``tol`` and ``max_iter`` are ``None`` for a method without iterations; ``memory``
    bounds the bytes a batch of fields may take; ``progress(iterations, change)``.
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
