"""The errors of ocsim's public API, the same the ``ocsim`` command line reports.

Every error the API (:mod:`ocsim.api`) raises on purpose is an :class:`OcsimError`; its
``exit_code`` is the command line's exit code for it (:mod:`ocsim.cli` prints the message and
exits with it), so a script and a terminal see the same typed error with the same message:

======================================  =====  ============================================
error                                   exit   raised when
======================================  =====  ============================================
:class:`UsageError`                     2      bad input: a scenario or study that does not
                                               load, a value an FMU refuses, an ``out``
                                               folder holding another run
:class:`NotARunError` (a UsageError)    2      :func:`ocsim.open_run` of a folder that is not
                                               a run folder
:class:`DamagedResultsError` (UsageE.)  2      the results file is not the one the run wrote,
                                               or cannot be read (says what can be salvaged)
:class:`NewerFormatError` (UsageError)  2      a run folder written by a newer ocsim
:class:`BuildError`                     1      an FMU could not be built or does not validate
:class:`RunFailed`                      1      the simulation failed (an FMU call failed, or
                                               the run stopped short of its stop time)
:class:`Interrupted`                    130    Ctrl-C (SIGINT), 143 for SIGTERM: the run
                                               stopped at a step boundary, results kept
======================================  =====  ============================================

The error that caused one (an FMU's :class:`~ocsim.cosim.errors.SimulationError`, a scenario's
:class:`~ocsim.cosim.errors.ScenarioError`) is its ``__cause__``.
"""

from __future__ import annotations

__all__ = ["OcsimError", "UsageError", "NotARunError", "DamagedResultsError",
           "NewerFormatError", "RunFailed", "Interrupted", "EXIT_FAILED", "EXIT_BAD_INPUT"]

#: exit code of a failed simulation or build
EXIT_FAILED = 1
#: exit code of bad input
EXIT_BAD_INPUT = 2


class OcsimError(Exception):
    """Root of the errors of ocsim's API; ``exit_code`` is the command line's exit code."""

    exit_code = EXIT_FAILED


class UsageError(OcsimError):
    """Bad input from the user (a scenario, a study, an option, a folder): exit code 2."""

    exit_code = EXIT_BAD_INPUT


class NotARunError(UsageError):
    """A folder given as a run folder is not one (no ``manifest.json``, or not ocsim's)."""


class DamagedResultsError(UsageError):
    """A run's results file is missing, changed since the run wrote it, or unreadable."""


class NewerFormatError(UsageError):
    """A run folder or results file was written by a newer ocsim (a higher
    ``ocsim_results_version`` than this ocsim reads)."""


class RunFailed(OcsimError):
    """A simulation failed: exit code 1 (the results so far and the manifest are on disk)."""


class Interrupted(OcsimError):
    """The user interrupted a run or a study: exit code 128 + signal (130 for Ctrl-C, 143
    for SIGTERM); the results up to the step boundary (a study: its finished cases) are kept.

    Parameters
    ----------
    message : str
        What was interrupted and where its results are.
    exit_code : int
        130 (SIGINT) or 143 (SIGTERM).
    """

    def __init__(self, message: str, exit_code: int = 130):
        super().__init__(message)
        self.exit_code = exit_code
