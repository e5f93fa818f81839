"""Exceptions of the wind-field model: one root, one per kind of failure."""


class WindError(Exception):
    """Root of every error raised by :mod:`ocsim_wind`."""


class ParameterError(WindError, ValueError):
    """A parameter breaks a rule; the message names it, its value and the rule."""


class ModelError(WindError):
    """The model cannot be built from valid-looking parameters (e.g. a residual
    covariance that is not positive definite)."""
