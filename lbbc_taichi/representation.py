"""How a harmonic field is stored: the paper's temperature, its complement, or its log.

``temperature``: ``u``, walls 1 and goal 0 (the paper).  ``complement``: ``w = 1 - u``,
walls 0 and goal 1; the same field, but the quantity that decides where to go, ``1 - u``,
keeps its relative precision down to ~1e-308 instead of vanishing next to 1.0.  ``log``:
``p = log w``, which never underflows (it is solved in scaled storage, see
:mod:`.solvers.ordered`).  Every representation has a descent key that is lowest at the
goal (``u``, ``-w``, ``-p``; negation is exact).

``log`` is the default: on real maps the temperature is exactly flat on most cells
(``1 - u`` below 1e-16) and the complement underflows in mazes, while the log field
guides plain descent home from every connected cell.  The paper's reproductions ask
for ``temperature`` by name.
"""

import numpy as np

from .errors import LbbcError

REPRESENTATIONS = ("temperature", "complement", "log")
#: What ``solve``, ``plan`` and the CLI use unless told otherwise.
DEFAULT = "log"


def check_representation(name):
    if name not in REPRESENTATIONS:
        raise LbbcError(f"representation: unknown representation {name!r}; expected one of "
                        f"{', '.join(REPRESENTATIONS)}")
    return name


def field_values(field, representation=None):
    """``(array, representation)`` of a field: a :class:`SolveResult` (or anything with
    ``u`` and ``representation``) carries its own; a plain array needs ``representation``.
    A result whose representation differs from a given one is an error, never a silent
    reinterpretation."""
    own = getattr(field, "representation", None)
    if own is not None:
        if representation is not None and check_representation(representation) != own:
            raise LbbcError(f"representation: the field is a {own} field; expected "
                            f"representation={own!r} or none")
        return np.asarray(field.u, dtype=np.float64), own
    if representation is None:
        raise LbbcError("representation: a plain array does not say what it holds; expected "
                        "representation='temperature', 'complement' or 'log'")
    return np.asarray(field, dtype=np.float64), check_representation(representation)


def descent_key(field, representation):
    """``field`` as a cost that is lowest at the goal, whatever its representation."""
    field = np.asarray(field, dtype=np.float64)
    return field if check_representation(representation) == "temperature" else -field


def to_temperature(field, representation):
    """The paper's ``u`` from any representation (what float64 keeps of it)."""
    field = np.asarray(field, dtype=np.float64)
    if check_representation(representation) == "temperature":
        return field
    return 1.0 - (field if representation == "complement" else np.exp(field))


def finite_cost(key, npdt):
    """A descent key with its infinities (walls of the log field, unreached cells) at the
    largest finite values of the device's float type: Taichi compiles with fast math."""
    big = float(np.finfo(npdt).max) / 4
    return np.ascontiguousarray(np.nan_to_num(np.asarray(key, dtype=np.float64), nan=big,
                                              posinf=big, neginf=-big))
