"""The registry of solver methods: a plain dict from name to :class:`Method`."""

from dataclasses import dataclass

METHODS = {}


@dataclass(frozen=True)
class Method:
    """A relaxation method: the unit it solves exactly and how it sweeps.

    Attributes
    ----------
    name : str
    unit : (int, int)
        Rows and columns of the unit solved at once (1x1: point methods).
    jacobi : bool
        Two buffers, every unit from the previous iteration (no colours).
    relaxed : bool
        Accepts a relaxation factor omega; otherwise omega is 1.
    radius_factor : float
        ``c`` in the (block) Jacobi spectral radius ``1 - c pi^2 h^2`` of the empty box.
    """

    name: str
    unit: tuple
    jacobi: bool = False
    relaxed: bool = True
    radius_factor: float = 0.5
    description: str = ""


def register(method):
    METHODS[method.name] = method
    return method


def available_methods():
    """Names of the registered methods, in registration order."""
    return list(METHODS)
