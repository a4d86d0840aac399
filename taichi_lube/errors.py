"""Exceptions of taichi_lube."""

from __future__ import annotations


class ConvergenceError(RuntimeError):
    """An iterative solve stopped before reaching its tolerance.

    Attributes
    ----------
    iterations : int
        Iterations (sweeps) done.
    residual : float
        Normalised residual reached.
    tol : float
        Tolerance asked for.
    """

    def __init__(self, message: str, *, iterations: int, residual: float, tol: float):
        super().__init__(message)
        self.iterations = iterations
        self.residual = residual
        self.tol = tol


class ResultWarning(UserWarning):
    """A result read back that did not converge or failed: the views show it, and mark it."""
