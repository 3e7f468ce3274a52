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


#: ``"auto"`` aims this fraction of ``2 - omega_opt`` above the optimum.
ABOVE_OPTIMUM = 0.02


def auto_omega(mu):
    """The omega ``"auto"`` uses: a little above Young's optimum for ``mu``.

    Iterations to the stopping rule fall steeply as omega rises to the optimum and
    rise gently past it (at the optimum the iteration matrix is defective, so the
    error decays like ``k (omega - 1)^k``).  Scans at 0.0005 steps on every scene put
    the fewest iterations 1-2.5 % of ``2 - omega_opt`` above the optimum
    (bench/results/auto-omega.md); aiming 2 % above also covers a slightly low
    Lanczos estimate.
    """
    w = optimal_omega(mu)
    return w + ABOVE_OPTIMUM * (2.0 - w)
