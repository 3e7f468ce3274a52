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

    Starts at ``omega0``, a lower bound of the optimum (from the scene's largest
    free rectangle, :mod:`.bounds`).  After each change of omega it lets one
    ``period`` of transient pass, then measures the rate
    ``lam = (d_k / d_(k-period))^(1/period)`` (``d`` the 2-norm of the change)
    over the next; ``lam`` gives ``mu`` and so ``omega_opt``.  Omega only moves
    up, and adapting stops once two measurements show the rate at the optimum's
    (``lam <= omega - 1``: every eigenvalue then has modulus ``omega - 1``), but
    not before ``settle`` iterations: until the boundary values have crossed the
    grid (about half its width), the rate is below its asymptotic value.
    """

    def __init__(self, omega0=1.0, period=8, settle=0):
        self.omega = float(omega0)
        self.period = period
        self.settle = settle
        self.frozen = False
        self._changed_at = 0
        self._at_optimum = 0

    def observe(self, sq, omegas):
        """Update from the history of squared-change sums; returns the omega to use next."""
        n, w, p = len(sq), self.omega, self.period
        if self.frozen or n - self._changed_at < 2 * p:
            return w
        a, b = sq[-1 - p], sq[-1]
        if not (a > 0 and b > 0):
            return w
        lam = math.sqrt(b / a) ** (1.0 / p)
        if lam >= 1.0:
            return w
        if lam <= (w - 1.0) * 1.01:
            if n >= self.settle:
                self._at_optimum += 1
                self.frozen = self._at_optimum >= 2
            return w
        self._at_optimum = 0
        mu2 = (lam + w - 1.0) ** 2 / (lam * w * w)
        new = optimal_omega(math.sqrt(min(mu2, 1.0)))
        if new > w + 1e-4:
            self.omega = new
            self._changed_at = n
        return self.omega
