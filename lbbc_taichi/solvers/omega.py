"""The relaxation factor: checking a given omega, choosing one, and the paper's scan.

``"auto"`` adapts omega during the solve from the observed rate at which the
changes shrink (Carre 1961; Hageman & Young, *Applied Iterative Methods*, 1981,
ch. 9).  For a consistently ordered (red-black) method run with ``omega`` below
the optimum, the dominant eigenvalue ``lam`` of the iteration and the (block)
Jacobi spectral radius ``mu`` satisfy ``(lam + omega - 1)^2 = lam omega^2 mu^2``,
so a measured ``lam`` gives ``mu`` and the optimum
``omega_opt = 2 / (1 + sqrt(1 - mu^2))``.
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


def box_radius(method, rows, cols):
    """The (block) Jacobi spectral radius of an empty ``rows x cols`` box of free cells."""
    point = (math.cos(math.pi / (rows + 1)) + math.cos(math.pi / (cols + 1))) / 2.0
    return 1.0 - (1.0 - point) * method.radius_factor / 0.5


class AdaptiveOmega:
    """Carre's adaptive omega, fed with each iteration's sum of squared changes.

    Starts at ``omega = 1``.  Every ``period`` iterations the observed rate
    ``lam = (d_k / d_(k-m))^(1/m)`` (``d`` the 2-norm of the change) gives an
    estimate of ``mu`` and so of ``omega_opt``; omega only moves up, and stops
    adapting once the rate shows it is at or past the optimum
    (``lam <= omega - 1``).
    """

    def __init__(self, period=16, window=8):
        self.omega = 1.0
        self.period = period
        self.window = window
        self._since = 0
        self.frozen = False

    def observe(self, sq, omegas):
        """Update from the full history of squared-change sums; returns the omega to use next."""
        self._since += 1
        if self.frozen or len(sq) < self.window + 2:
            return self.omega
        tail = np.asarray(sq[-(self.window + 1):])
        used = np.asarray(omegas[-(self.window + 1):])
        if not np.all(used == self.omega) or np.any(tail <= 0):
            return self.omega
        lam = math.sqrt(tail[-1] / tail[0]) ** (1.0 / self.window)
        w = self.omega
        if lam >= 1.0:
            return w
        if lam <= (w - 1.0) * 1.02:
            self.frozen = True
            return w
        mu2 = (lam + w - 1.0) ** 2 / (lam * w * w)
        new = optimal_omega(math.sqrt(min(mu2, 1.0)))
        if new > w:
            self.omega = new
        return self.omega
