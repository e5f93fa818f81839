"""Master algorithms (after libcosim's ``algorithm/``): the fixed-step family and its registry.

- :mod:`.connections`: :class:`Connection`, its rules, and the vectorised value exchange;
- :mod:`.fixed_step`: integer time, decimation, initial exchange, Jacobi and Gauss–Seidel;
- :mod:`.iterative`: strongly coupled iteration with rollback (FMU state save/restore).
"""

from __future__ import annotations

from ..errors import ScenarioError
from ..variables import suggest
from .connections import Connection, Exchange, check_connection
from .fixed_step import (FixedStepAlgorithm, GaussSeidelAlgorithm, JacobiAlgorithm, check_order,
                         check_step_multiple, time_grid, whole_steps)
from .iterative import IterativeAlgorithm

__all__ = ["Connection", "Exchange", "check_connection", "FixedStepAlgorithm", "JacobiAlgorithm",
           "GaussSeidelAlgorithm", "IterativeAlgorithm", "ALGORITHMS", "algorithm_class", "make_algorithm",
           "time_grid", "whole_steps", "check_order", "check_step_multiple"]

#: name → class registry used by scenarios.
ALGORITHMS = {
    "jacobi": JacobiAlgorithm,
    "gauss-seidel": GaussSeidelAlgorithm,
    "iterative": IterativeAlgorithm,
}


def algorithm_class(name, key: str = "algorithm") -> type[FixedStepAlgorithm]:
    """The class of the algorithm ``name`` (:data:`ALGORITHMS`), else ScenarioError naming
    ``key`` (the one check of an algorithm's name: a scenario's, a caller's)."""
    if not isinstance(name, str) or name not in ALGORITHMS:
        raise ScenarioError(f"`{key}` must be one of {sorted(ALGORITHMS)}, got {name!r}"
                            f"{suggest(str(name), ALGORITHMS)}", key=key)
    return ALGORITHMS[name]


def make_algorithm(name: str, step_size: float, **options) -> FixedStepAlgorithm:
    """Create an algorithm by name (``"jacobi"``, ``"gauss-seidel"``, ``"iterative"``)."""
    cls = algorithm_class(name)
    try:
        return cls(step_size, **options)
    except TypeError as exc:
        raise ScenarioError(f"invalid option for `algorithm = \"{name}\"`: {exc}", key="algorithm") from None
