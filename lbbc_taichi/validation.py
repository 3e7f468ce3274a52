"""Checks of the numbers a caller passes (counts, seeds, sizes, seconds): each returns the
value as a plain ``int`` (``float`` for seconds) or raises a one-line :class:`LbbcError` naming the key and what was expected.
``bool`` is refused though Python counts it an ``int``; numpy integers are accepted."""

import numpy as np

from .errors import LbbcError

#: Seeds are integers in [0, 2^63): what numpy's generators and Taichi's kernels both take.
SEED_LIMIT = 1 << 63


def is_integer(value):
    """Whether ``value`` is an integer (Python's or numpy's), not a bool."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer))


def integer(value, key, low=None, high=None, expected=None):
    """``value`` as an ``int`` with ``low <= value`` and ``value < high`` (each if given)."""
    if (not is_integer(value) or (low is not None and value < low)
            or (high is not None and value >= high)):
        if expected is None:
            expected = ("an integer" + (f" >= {low}" if low is not None else "")
                        + (f" below {high}" if high is not None else ""))
        raise LbbcError(f"{key}: expected {expected}, got {value!r}")
    return int(value)


def count(value, key, minimum=1):
    """``value`` as an integer ``>= minimum``."""
    return integer(value, key, low=minimum)


def positive(value, key, what="integer"):
    """``value`` as an integer >= 1 (``what`` names it: "number of bytes", ...)."""
    return integer(value, key, low=1, expected=f"a positive {what}")


def seed(value, key="seed"):
    """``value`` as a seed: an integer in [0, 2^63)."""
    return integer(value, key, low=0, high=SEED_LIMIT, expected="an integer in [0, 2^63)")


def seconds(value, key):
    """``value`` as seconds: a number > 0 (``float``; infinity for no limit)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise LbbcError(f"{key}: expected seconds > 0, got {value!r}")
    return float(value)


def spread(value, key):
    """``value`` as a random spread: a finite number >= 0 (``float``)."""
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not 0 <= value < float("inf")):
        raise LbbcError(f"{key}: expected a finite number >= 0, got {value!r}")
    return float(value)
