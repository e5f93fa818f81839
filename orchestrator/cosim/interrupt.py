"""Interrupts of a run (Ctrl-C, SIGTERM) taken between communication steps.

A signal that arrives while an FMU is inside ``fmi2DoStep`` would raise ``KeyboardInterrupt``
inside the FMU's own Python code (pythonfmu FMUs run in the host's interpreter), which pythonfmu
turns into ``fmi2Fatal``: the run would end as "instance `catenary`: fmi2DoStep failed
(fatal)". :func:`deferred_interrupts` instead records the signal and lets the current step
finish; :class:`~ocsim.cosim.execution.Execution` checks :func:`requested` after every
step and stops with :class:`RunInterrupted`. A second signal of the same kind interrupts at
once (the default behaviour), so a hung FMU can still be stopped.

A signal that is ignored when the block is entered stays ignored. A POSIX shell starts a
background job (``ocsim run ... &`` from a script, where job control is off) with SIGINT
ignored, so that a Ctrl-C meant for the foreground does not stop it; Python then installs no
``KeyboardInterrupt`` for SIGINT either. So such a run (and such a study) keeps running
through Ctrl-C and is stopped by SIGTERM (``kill PID``), which is honoured as usual, at a step
boundary; a run started with SIGINT at its default stops at a step boundary on Ctrl-C.
"""

from __future__ import annotations

import contextlib
import signal
import threading

from .errors import OrchestratorError

__all__ = ["RunInterrupted", "deferred_interrupts", "requested", "SIGNAL_NAMES"]

SIGNAL_NAMES = {signal.SIGINT: "Ctrl-C (SIGINT)", signal.SIGTERM: "SIGTERM"}
_pending: list[int] = []


class RunInterrupted(OrchestratorError):
    """The user (or the system) interrupted the run between two steps.

    Attributes: ``signal`` (number), ``time`` [s] reached, ``exit_code`` (128 + signal).
    """

    def __init__(self, signum: int, time: float | None):
        self.signal = int(signum)
        self.time = time
        self.exit_code = 128 + int(signum)
        when = f" at t = {time:.9g} s" if time is not None else " during initialisation"
        super().__init__(f"interrupted by {SIGNAL_NAMES.get(signum, f'signal {signum}')}{when}")


def requested() -> int | None:
    """The signal received since :func:`deferred_interrupts` was entered, or None."""
    return _pending[0] if _pending else None


@contextlib.contextmanager
def deferred_interrupts():
    """Within the block, SIGINT and SIGTERM are recorded instead of raised (main thread only;
    elsewhere, e.g. in a Dask worker thread, the block changes nothing). A signal ignored on
    entry (SIG_IGN, a background job's SIGINT) stays ignored (module docstring)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}

    def record(signum, frame):
        _pending.append(signum)
        signal.signal(signum, previous[signum])   # a second one acts at once

    for s in SIGNAL_NAMES:
        if signal.getsignal(s) is not signal.SIG_IGN:    # an ignored one stays ignored
            previous[s] = signal.signal(s, record)
    _pending.clear()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _pending.clear()
