"""Exceptions of the pantograph model package (one root, as in the catenary and wind packages)."""

from __future__ import annotations


class PantographError(Exception):
    """Root of every error raised by :mod:`ocsim_pantograph`.

    Raised directly for run-time errors: a non-finite input (`wire_z`, `wire_vz`), a
    communication step that is not an integer multiple of the internal step, stepping before
    :meth:`~ocsim_pantograph.Pantograph.initialize`, or a state that became non-finite.
    """


class ParameterError(PantographError):
    """A parameter is out of its domain. The message names the field in backticks, its value
    and the rule, e.g. "`mass[1]` = -1.0 kg must be > 0"."""
