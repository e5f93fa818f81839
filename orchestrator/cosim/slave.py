"""The slave contract: what the master (algorithms, execution) drives, and FMU log books.

:class:`Slave` is one co-simulation slave (one FMU instance). Implementations:
:class:`~ocsim.cosim.fmpy_slave.FMPySlave` (an FMU through FMPy) and, for tests of the
master without FMUs, the fakes in ``tests/fakes.py``.

Lifecycle the master follows::

    instantiate → setup_experiment → (set phase-1 values) → enter_initialization_mode
    → (set phase-2 values, initial exchange) → exit_initialization_mode
    → [set inputs → do_step → get outputs]* → terminate → free
"""

from __future__ import annotations

import abc
import collections
import logging
from typing import Any

import numpy as np

from .errors import ScenarioError, status_label
from .variables import Variable, suggest

__all__ = ["Slave", "LogBook", "OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING",
           "LOG_HISTORY", "LOG_LEVELS"]

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)

#: Number of FMU log messages kept per instance for error reports.
LOG_HISTORY = 20

#: FMI status → Python logging level of the FMU's messages.
LOG_LEVELS = {
    OK: logging.INFO,
    WARNING: logging.WARNING,
    DISCARD: logging.WARNING,
    ERROR: logging.ERROR,
    FATAL: logging.CRITICAL,
    PENDING: logging.INFO,
}


class LogBook:
    """Routes the messages of one instance into `logging` (logger ``ocsim.fmu.<instance>``)
    and keeps the last ones for error reports."""

    def __init__(self, instance: str, history: int = LOG_HISTORY):
        self.logger = logging.getLogger(f"ocsim.fmu.{instance}")
        self.lines: collections.deque[str] = collections.deque(maxlen=history)
        self.n_errors = 0  # error or fatal messages so far

    def add(self, status: int, category: str, message: str) -> None:
        label = status_label(status).upper()
        line = f"[{label}] {category}: {message}" if category else f"[{label}] {message}"
        self.lines.append(line)
        if status in (ERROR, FATAL):
            self.n_errors += 1
        self.logger.log(LOG_LEVELS.get(status, logging.ERROR), "%s", line)


class Slave(abc.ABC):
    """Abstract co-simulation slave (one FMU instance).

    Subclasses implement the ``_``-free abstract methods. Vector get/set methods take value
    references as any integer sequence (a numpy ``uint32`` array avoids a copy) and return numpy
    arrays (strings: a list). Every failure raises :class:`SimulationError`.

    Attributes
    ----------
    name : str
        Instance name.
    variables : dict of str to Variable
        All variables by name, in model-description order.
    guid : str or None
        GUID of the model description (None for fakes).
    can_get_and_set_state : bool
        Whether :meth:`get_state`/:meth:`set_state` are supported.
    rollback_enabled : bool
        Set by the algorithm when it may restore a state after a step (FMI's
        ``noSetFMUStatePriorToCurrentPoint`` is then False).
    """

    name: str
    variables: dict[str, Variable]
    guid: str | None = None
    can_get_and_set_state: bool = False
    rollback_enabled: bool = False

    # lifecycle
    @abc.abstractmethod
    def instantiate(self) -> None: ...

    @abc.abstractmethod
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None: ...

    @abc.abstractmethod
    def enter_initialization_mode(self) -> None: ...

    @abc.abstractmethod
    def exit_initialization_mode(self) -> None: ...

    @abc.abstractmethod
    def do_step(self, t: float, h: float) -> int:
        """Advance from ``t`` by ``h``; return the status (OK) or raise SimulationError."""

    @abc.abstractmethod
    def terminate(self) -> None: ...

    @abc.abstractmethod
    def free(self) -> None: ...

    # values
    @abc.abstractmethod
    def get_real(self, vrs) -> np.ndarray: ...

    @abc.abstractmethod
    def set_real(self, vrs, values) -> None: ...

    @abc.abstractmethod
    def get_integer(self, vrs) -> np.ndarray: ...

    @abc.abstractmethod
    def set_integer(self, vrs, values) -> None: ...

    @abc.abstractmethod
    def get_boolean(self, vrs) -> np.ndarray: ...

    @abc.abstractmethod
    def set_boolean(self, vrs, values) -> None: ...

    @abc.abstractmethod
    def get_string(self, vrs) -> list[str]: ...

    @abc.abstractmethod
    def set_string(self, vrs, values) -> None: ...

    # state
    @abc.abstractmethod
    def get_state(self) -> Any: ...

    @abc.abstractmethod
    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None:
        """Release a state obtained from :meth:`get_state` (no-op by default)."""

    @property
    @abc.abstractmethod
    def last_log_lines(self) -> tuple[str, ...]: ...

    # helpers shared by all slaves
    def variable(self, name: str) -> Variable:
        """The variable called ``name``; ScenarioError with a suggestion if there is none."""
        try:
            return self.variables[name]
        except KeyError:
            raise ScenarioError(
                f"instance `{self.name}` has no variable `{name}`{suggest(name, self.variables)}",
                key=f"{self.name}.{name}",
            ) from None

    def get(self, type_: str, vrs):
        """Get values of one base type (``"Real"``, ``"Integer"``, ``"Boolean"``, ``"String"``)."""
        return getattr(self, _GETTERS[type_])(vrs)

    def set(self, type_: str, vrs, values) -> None:
        """Set values of one base type."""
        getattr(self, _SETTERS[type_])(vrs, values)

    def reader(self, type_: str, vrs):
        """A callable ``() -> values`` that gets the variables ``vrs`` of one base type, as
        :meth:`get` does; for the same value references read again and again (the master's
        exchange and recorder), which an implementation may prepare once (FMPySlave: the FMI
        function, buffers and pointers). Default: :meth:`get`."""
        vrs = np.array(vrs, dtype=np.uint32)
        return lambda: self.get(type_, vrs)

    def writer(self, type_: str, vrs):
        """A callable ``(values) -> None`` that sets the variables ``vrs`` of one base type, as
        :meth:`set` does (the counterpart of :meth:`reader`). Default: :meth:`set`."""
        vrs = np.array(vrs, dtype=np.uint32)
        return lambda values: self.set(type_, vrs, values)


_GETTERS = {"Real": "get_real", "Integer": "get_integer", "Enumeration": "get_integer",
            "Boolean": "get_boolean", "String": "get_string"}
_SETTERS = {"Real": "set_real", "Integer": "set_integer", "Enumeration": "set_integer",
            "Boolean": "set_boolean", "String": "set_string"}
