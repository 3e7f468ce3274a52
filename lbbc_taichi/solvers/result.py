"""What a solve returns."""

from dataclasses import dataclass

import numpy as np

from ..representation import descent_key, to_temperature
from .registry import CRITERIA


#: Sweeps over which :func:`estimated_error` measures the rate the change falls at.
RATE_WINDOW = 32


def estimated_error(history):
    """The error an iteration whose largest change per sweep is ``history`` has left, as its
    rate estimates it: a linear iteration's change falls by a factor ``rho`` a sweep, and
    the sum of the changes still to come, ``c rho / (1 - rho)``, is its distance from the
    solution (``rho`` over the last ``RATE_WINDOW`` sweeps; inf while it does not fall or
    before there are that many)."""
    h = np.asarray(history, dtype=np.float64)
    if len(h) and h[-1] == 0.0:
        return 0.0                                   # a sweep that changed nothing
    if len(h) <= RATE_WINDOW or not (h[-1] > 0 and h[-1 - RATE_WINDOW] > 0):
        return float("inf") if len(h) else float("nan")
    rho = (h[-1] / h[-1 - RATE_WINDOW]) ** (1.0 / RATE_WINDOW)
    return float(h[-1] * rho / (1.0 - rho)) if rho < 1.0 else float("inf")


@dataclass(frozen=True, eq=False)
class SolveResult:
    """A harmonic field and how it was computed.

    Attributes
    ----------
    u : ndarray of float64, shape (H, W)
        The field in its ``representation``: the temperature ``u`` (fixed cells hold
        exactly the scene's values), ``w = 1 - u`` or ``log w``.
    iterations : int
        Number of the first iteration whose largest change fell below ``tol``
        (or the iterations run, when not converged).
    converged : bool
        False when ``max_iter`` was reached first.
    max_change : float
        ``max |u^k - u^(k-1)|`` of that last iteration (Table I's "maximum error").
    omega : float
        The relaxation factor used.
    method, arch, precision : str
    seconds : float
        The solve (the estimate of omega included), compilation excluded.
    compile_seconds : float
        Compiling (or loading from Taichi's cache) the kernels of this solve.
    history : ndarray of float64
        ``max_change`` of every iteration, in order.
    tol : float
    free_cells : int
        Cells the solver updates.
    radius : float
        The (block) Jacobi spectral radius behind ``omega="auto"`` (NaN otherwise).
    omega_seconds : float
        Part of ``seconds`` spent estimating it.
    representation : str
        ``"temperature"``, ``"complement"`` or ``"log"`` (see :func:`solve`).
    residual : float
        The field's own residual, in its representation's sense (:mod:`.check`), measured
        after the solve.
    criterion : str
        What ``tol`` bounded: ``"max change"``, ``"relative change"``, ``"residual"`` or
        ``"exact"`` (a direct solve; ``tol``, ``max_change`` and ``omega`` are then NaN).
    note : str
        Why ``method`` is not the default's (a factorization that would not fit), or "".
    walls : str
        The digest of the walls it was solved for (:func:`.scene.model.walls_digest`), by
        which a planner or a team refuses a field of another map; "" where not known.
    """

    u: np.ndarray
    iterations: int
    converged: bool
    max_change: float
    omega: float
    method: str
    arch: str
    precision: str
    seconds: float
    compile_seconds: float
    history: np.ndarray
    tol: float
    free_cells: int
    radius: float = float("nan")
    omega_seconds: float = 0.0
    representation: str = "temperature"
    residual: float = float("nan")
    criterion: str = ""
    note: str = ""
    walls: str = ""

    def descent_key(self):
        """The field as a cost that falls toward the goal in every representation
        (``u``, ``-w`` or ``-log w``; negation is exact)."""
        return descent_key(self.u, self.representation)

    def temperature(self):
        """The paper's ``u`` (``1 - w`` or ``1 - exp(p)``: what float64 keeps of it)."""
        return to_temperature(self.u, self.representation)

    @property
    def cell_updates_per_second(self):
        """Free-cell updates per second of solve time."""
        return self.iterations * self.free_cells / self.seconds if self.seconds > 0 else float("nan")

    @property
    def measure(self):
        """What ``tol`` was held against at the end: :func:`estimated_error` of the history
        for that criterion, else ``max_change``."""
        if self.criterion == "estimated error":
            return estimated_error(self.history)
        return self.max_change

    def summary(self):
        where = (f"{self.seconds:.3f} s on {self.arch}/{self.precision} "
                 f"(+{self.compile_seconds:.2f} s compile)")
        if self.criterion == "exact":
            return (f"{self.method}: exact (a direct solve), residual {self.residual:.2g}, "
                    f"{where}")
        state = "converged" if self.converged else "NOT converged (max_iter reached)"
        omega = f", omega {self.omega:.4f}" if self.omega == self.omega else ""
        return (f"{self.method}: {state} after {self.iterations} iterations, "
                f"{CRITERIA.get(self.criterion, 'max change')} {self.measure:.4g} (tol "
                f"{self.tol:g}), residual {self.residual:.2g}{omega}, {where}")
