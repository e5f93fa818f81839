"""Exceptions of the ocsim orchestrator.

One root, :class:`OrchestratorError`, with two branches:

- :class:`ScenarioError` -- the scenario (TOML file, parameters, connections, recorded signals)
  is wrong. Raised before anything is simulated; the message names the key in backticks, the
  value and the rule, with a "did you mean" suggestion where one exists.
- :class:`SimulationError` -- an FMU (or a fake slave) failed during the run. Shaped like FMPy's
  ``FMICallException`` (``function``, ``status``) plus the instance name, the simulation time and
  the FMU's last log lines. When several slaves fail in the same communication step the
  algorithm collects all of them into one :class:`SimulationError` (``failures``).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

__all__ = [
    "OrchestratorError",
    "ScenarioError",
    "SimulationError",
    "ParameterRefused",
    "PARAMETER_REFUSED",
    "SlaveFailure",
    "CouplingError",
    "STATUS_LABELS",
    "status_label",
]

#: the FMI log category in which an ocsim FMU logs a value its model refuses (the
#: ``PARAMETER_REFUSED`` of ``fmus/common/ocsim_fmi_common.py``, declared in each FMU's
#: ``<LogCategories>``); the FMPy adapter raises :class:`ParameterRefused` for it
PARAMETER_REFUSED = "ocsimParameterRefused"

#: FMI 2.0 status codes (fmi2Status) by value.
STATUS_LABELS = ("ok", "warning", "discard", "error", "fatal", "pending")


def status_label(status: int | None) -> str:
    """Return the FMI name of ``status`` ("ok", "warning", ..., or "illegal return code")."""
    if status is None:
        return "no status"
    if 0 <= int(status) < len(STATUS_LABELS):
        return STATUS_LABELS[int(status)]
    return "illegal return code"


class OrchestratorError(Exception):
    """Root of all errors raised by the orchestrator."""


class ScenarioError(OrchestratorError):
    """The scenario is invalid.

    Parameters
    ----------
    message : str
        What is wrong, naming the key in backticks, the value and the rule.
    key : str, optional
        Dotted scenario key (``"instances.catenary.parameters.tensoin"``) or variable name.
    """

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


@dataclasses.dataclass(frozen=True)
class SlaveFailure:
    """One failed FMI call of one slave.

    Attributes
    ----------
    instance : str
        Instance name of the slave (as in the scenario).
    function : str
        FMI function that failed (``"fmi2DoStep"``, ``"fmi2ExitInitializationMode"``, ...).
    status : int or None
        FMI status returned (2 discard, 3 error, 4 fatal), or None when the call raised.
    time : float or None
        [s] Simulation time at which the call was made (start of the step for fmi2DoStep).
    log_lines : tuple of str
        The FMU's last log messages, oldest first.
    detail : str
        Extra explanation (e.g. how a coupling iteration failed).
    logged : bool
        The call returned OK but the FMU logged an error during it (pythonfmu's
        initialisation hooks and getters cannot return a failure status).
    """

    instance: str
    function: str
    status: int | None
    time: float | None
    log_lines: tuple[str, ...] = ()
    detail: str = ""
    logged: bool = False

    @property
    def fmu_message(self) -> str:
        """The FMU's own message: its last error or fatal log line without the status and
        category prefix (``""`` when it logged none)."""
        for line in reversed(self.log_lines):
            if line.startswith(("[ERROR]", "[FATAL]")):
                text = line.split("] ", 1)[1]
                head, sep, rest = text.partition(": ")
                own = sep and (head.startswith("logStatus") or head == PARAMETER_REFUSED)
                return rest if own else text
        return ""

    def describe(self) -> str:
        """One message: instance, FMI call, time, status and the FMU's own message."""
        when = "in initialisation" if self.time is None else f"at t = {self.time:.9g} s"
        if self.logged:
            how = "the FMU logged an error"
        elif self.status is None:
            how = "the call raised"
        else:
            how = f"returned fmi2{status_label(self.status).capitalize()}"
        text = f"instance `{self.instance}`: {self.function} failed {when} ({how})"
        own = self.fmu_message
        if own:
            text += f": {own}"
        elif self.log_lines:
            text += f"; last FMU message: {self.log_lines[-1]}"
        elif not self.detail:
            text += "; the FMU logged no message (instantiate it with logging on to see why)"
        if self.detail:
            text += f"; {self.detail}"
        return text


class SimulationError(OrchestratorError):
    """A slave failed during initialisation or stepping.

    Build it either from keyword arguments describing one failure, or from a list of
    :class:`SlaveFailure` (all failures of one communication step).

    Attributes
    ----------
    failures : list of SlaveFailure
        Every failure, in the order the slaves were called.
    instance, function, status, time, log_lines
        Those of the first failure (the FMPy ``FMICallException`` shape).
    """

    def __init__(
        self,
        instance: str | None = None,
        function: str | None = None,
        status: int | None = None,
        time: float | None = None,
        log_lines: Sequence[str] = (),
        detail: str = "",
        *,
        logged: bool = False,
        failures: Sequence[SlaveFailure] | None = None,
    ):
        if failures is None:
            if instance is None or function is None:
                raise TypeError("SimulationError needs `instance` and `function`, or `failures`")
            failures = [
                SlaveFailure(instance, function, status, time, tuple(log_lines), detail, logged)
            ]
        if not failures:
            raise TypeError("SimulationError needs at least one failure")
        self.failures = list(failures)
        first = self.failures[0]
        self.instance = first.instance
        self.function = first.function
        self.status = first.status
        self.time = first.time
        self.log_lines = first.log_lines
        if len(self.failures) == 1:
            message = "Simulation failed: " + first.describe()
        else:
            message = f"Simulation failed in {len(self.failures)} slaves:\n" + "\n".join(
                "- " + f.describe() for f in self.failures
            )
        super().__init__(message)


class ParameterRefused(SimulationError):
    """A slave failed because its FMU refused a value it was given (a parameter, or an input in
    initialisation): the FMU logged its error in the category :data:`PARAMETER_REFUSED`. The
    message, the FMU's own, names the variable, the value and the rule."""


class CouplingError(SimulationError):
    """The iterative coupling did not converge within the allowed iterations.

    Attributes
    ----------
    iterations : int
        Iterations made.
    residual : float
        Largest change of the monitored quantities in the last iteration, normalised by the
        tolerance (``|Δx| / (atol + rtol·|x|)``, converged when ≤ 1).
    worst : str
        ``instance.variable`` with the largest normalised change.
    """

    def __init__(self, instances: Sequence[str], time: float, iterations: int, residual: float,
                 worst: str, log_lines: Sequence[str] = ()):
        self.iterations = iterations
        self.residual = residual
        self.worst = worst
        super().__init__(
            ", ".join(instances),
            "coupling iteration",
            None,
            time,
            log_lines,
            f"not converged after {iterations} iterations: the change of `{worst}` is "
            f"{residual:.3g} times the tolerance (rule: change ≤ atol + rtol·|value|); "
            "reduce the communication step, raise `max_iterations` or use `relaxation` < 1",
        )
