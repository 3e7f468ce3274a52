"""The relaxation factor: checking a given omega and the optimum for a spectral radius.

For a consistently ordered (red-black) method the optimum is
``omega_opt = 2 / (1 + sqrt(1 - mu^2))`` (Young), ``mu`` the (block) Jacobi
spectral radius; :mod:`.spectrum` estimates ``mu`` for ``omega="auto"``.
"""

import math

import numpy as np

from ..errors import LbbcError


def check_omega(omega):
    """A valid fixed omega in (0, 2), or ``"auto"``."""
    if isinstance(omega, str):
        if omega == "auto":
            return omega
        try:
            omega = float(omega)
        except ValueError:
            raise LbbcError(f"omega: expected 'auto' or a number in (0, 2), got {omega!r}") from None
    if isinstance(omega, bool) or not isinstance(omega, (int, float, np.floating)):
        raise LbbcError(f"omega: expected 'auto' or a number in (0, 2), got {omega!r}")
    omega = float(omega)
    if not (0.0 < omega < 2.0):          # NaN fails this too
        raise LbbcError(f"omega: expected a number in (0, 2), got {omega!r}")
    return omega


def optimal_omega(mu):
    """``2 / (1 + sqrt(1 - mu^2))`` for a Jacobi spectral radius ``mu`` in [0, 1)."""
    mu = min(max(mu, 0.0), 1.0 - 1e-15)
    return 2.0 / (1.0 + math.sqrt(1.0 - mu * mu))
