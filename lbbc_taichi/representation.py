"""How a harmonic field is stored: the paper's temperature, its complement, or its log.

``temperature``: ``u``, walls 1 and goal 0 (the paper).  ``complement``: ``w = 1 - u``,
walls 0 and goal 1; the same field, but the quantity that decides where to go, ``1 - u``,
keeps its relative precision down to ~1e-308 instead of vanishing next to 1.0.  ``log``:
``p = log w``, which never underflows.  Every representation has a descent key that is
lowest at the goal (``u``, ``-w``, ``-p``; negation is exact).
"""

import numpy as np

from .errors import LbbcError

REPRESENTATIONS = ("temperature", "complement", "log")


def check_representation(name):
    if name not in REPRESENTATIONS:
        raise LbbcError(f"representation: unknown representation {name!r}; expected one of "
                        f"{', '.join(REPRESENTATIONS)}")
    return name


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
