"""Exceptions of the catenary model package (one root: :class:`CatenaryError`)."""

from __future__ import annotations


class CatenaryError(Exception):
    """Root of every error raised by :mod:`ocsim_catenary`."""


class ParameterError(CatenaryError, ValueError):
    """A parameter or build count breaks a rule; the message names it in backticks."""


class InputError(CatenaryError, ValueError):
    """A step input (contact force, pantograph position, wind) is invalid."""


class ConvergenceError(CatenaryError):
    """The nonlinear solve of a time step (or of the statics) did not converge.

    Attributes
    ----------
    t : float
        [s] time at the end of the step that failed (``nan`` for statics).
    iterations : int
        Newton iterations performed.
    residual : float
        [m] last increment norm (max abs), or [N] residual norm, as stated in the message.
    """

    def __init__(self, message: str, t: float, iterations: int, residual: float):
        super().__init__(message)
        self.t = t
        self.iterations = iterations
        self.residual = residual

    def __reduce__(self):  # picklable across processes
        return (type(self), (self.args[0], self.t, self.iterations, self.residual))
