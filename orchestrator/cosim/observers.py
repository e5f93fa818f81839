"""Observers: receive events of an execution, never change it (libcosim's ``observer/``).

Events, called by :class:`~ocsim.cosim.execution.Execution`:

- ``simulation_initialized(execution)`` -- after the initial exchange, at t0 (k = 0);
- ``step_complete(execution, k, t)`` -- after communication step k−1 → k, time t = t0 + k·h;
- ``simulation_finished(execution, error)`` -- at the end, ``error`` is None or the exception.
"""

from __future__ import annotations

import sys
import time
from typing import Sequence

import numpy as np

from .results.layout import Signal
from .variables import Variable

__all__ = ["Observer", "RecorderObserver", "ProgressObserver"]


class Observer:
    """Base class with no-op event handlers."""

    def simulation_initialized(self, execution) -> None:
        pass

    def step_complete(self, execution, k: int, t: float) -> None:
        pass

    def simulation_finished(self, execution, error: BaseException | None) -> None:
        pass


class RecorderObserver(Observer):
    """Records ``signals`` every ``stride`` communication steps (and at t0) into ``writer``.

    Reads each slave's recorded variables with one get call per variable type; where the
    algorithm's exchange reads the same slave after its step anyway, the recorded variables
    are read in that same get (:meth:`~.algorithm.connections.Exchange.request_reads`) and
    taken from it (the values are those a get after the step gives: nothing is set on the
    slave between that read and the record, else the recorder reads itself).

    Parameters
    ----------
    signals : sequence of (instance, Variable)
    writer : a writer of :mod:`ocsim.cosim.results` (``append(t, row)``, ``close()``)
    stride : int
        Record when k % stride == 0.
    close_writer : bool
        Close the writer at ``simulation_finished`` (default True).
    """

    def __init__(self, signals: Sequence[tuple[str, Variable]], writer, stride: int = 1,
                 close_writer: bool = True):
        if stride < 1:
            raise ValueError(f"`stride` must be ≥ 1, got {stride}")
        self.signals = list(signals)
        self.writer = writer
        self.stride = int(stride)
        self.close_writer = close_writer
        plan: dict[tuple[str, str], list[int]] = {}
        for col, (inst, var) in enumerate(self.signals):
            plan.setdefault((inst, var.base_type), []).append(col)
        self._plan = [
            (inst, type_, np.asarray([self.signals[c][1].vr for c in cols], dtype=np.uint32),
             np.asarray(cols))
            for (inst, type_), cols in plan.items()
        ]
        # per plan entry: (prepared reader, handle of the exchange's read or None, columns)
        self._reads: list = []
        # the whole row is one get, in column order: the row is that get's values
        self._one_read = (len(self._plan) == 1
                          and self._plan[0][3].tolist() == list(range(len(self.signals))))
        self.rows = 0

    @staticmethod
    def signal_list(signals: Sequence[tuple[str, Variable]]) -> list[Signal]:
        return [Signal.of(inst, var) for inst, var in signals]

    def _prepare(self, execution) -> None:
        exchange = getattr(execution.algorithm, "exchange", None)
        self._exchange = exchange if hasattr(exchange, "request_reads") else None
        self._reads = []
        for inst, type_, vrs, cols in self._plan:
            handle = None
            if self._exchange is not None:
                handle = self._exchange.request_reads(inst, type_, vrs, self.stride)
            self._reads.append((execution.slaves[inst].reader(type_, vrs), handle, cols.tolist()))

    def _values(self, read, handle, taken: bool):
        """The values of one planned read: those the exchange read for it after the step
        (``taken`` and still valid), else a read of its own."""
        values = self._exchange.requested_values(handle) if taken and handle is not None \
            else None
        return read() if values is None else values

    def _record(self, execution, t: float, taken: bool = True) -> None:
        # the values as Python numbers (one tolist per read, not one numpy scalar per value;
        # the writer stores them in the signal's own type: the same bits)
        if self._one_read:
            read, handle, _ = self._reads[0]
            row = _as_list(self._values(read, handle, taken))
        else:
            row: list = [None] * len(self.signals)
            for read, handle, cols in self._reads:
                for c, v in zip(cols, _as_list(self._values(read, handle, taken))):
                    row[c] = v
        self.writer.append(t, row)
        self.rows += 1

    def simulation_initialized(self, execution):
        self._prepare(execution)
        self._record(execution, execution.algorithm.time_at(0), taken=False)

    def step_complete(self, execution, k, t):
        if k % self.stride == 0:
            self._record(execution, t)

    def simulation_finished(self, execution, error):
        if self.close_writer:
            self.writer.close()
        else:
            self.writer.flush()


def _as_list(values) -> list:
    """``values`` (a numpy array of a get, or a list of strings) as a list."""
    return values.tolist() if isinstance(values, np.ndarray) else list(values)


class ProgressObserver(Observer):
    """Progress over the communication steps: a tqdm bar on a terminal, else a log line on
    stderr every ``log_interval`` seconds of wall time (CI, log files, cluster workers).

    Parameters
    ----------
    total_steps : int
    disable : bool or None
        None (default): the bar on a terminal, log lines otherwise; True: nothing; False: the bar.
    log_interval : float
        [s] Wall time between two log lines (default 30 s).
    """

    def __init__(self, total_steps: int, disable: bool | None = None, desc: str = "ocsim",
                 update_every: int = 100,
                 log_interval: float = 30.0, stream=None):
        self.total_steps = int(total_steps)
        self.stream = stream or sys.stderr
        tty = self.stream.isatty()
        self.disable = (not tty) if disable is None else disable
        self.log_lines = disable is None and not tty
        self.desc = desc
        self.update_every = max(1, int(update_every))
        self.log_interval = float(log_interval)
        self.bar = None
        self._shown = 0
        self._wall0 = self._last_line = 0.0

    def simulation_initialized(self, execution):
        from tqdm import tqdm

        self._wall0 = self._last_line = time.monotonic()
        self.bar = tqdm(total=self.total_steps, unit="step", desc=self.desc, disable=self.disable,
                        dynamic_ncols=True, leave=True, file=self.stream)

    def step_complete(self, execution, k, t):
        if self.bar is not None and (k % self.update_every == 0 or k == self.total_steps):
            self.bar.update(k - self._shown)
            self._shown = k
            self.bar.set_postfix_str(f"t = {t:.3f} s", refresh=False)
        if self.log_lines and k % self.update_every == 0:
            now = time.monotonic()
            if now - self._last_line >= self.log_interval:
                self._last_line = now
                self.stream.write(self.line(k, t, now - self._wall0) + "\n")
                self.stream.flush()

    def line(self, k: int, t: float, elapsed: float) -> str:
        """``<desc>: step k of n (p %), t = … s, … s elapsed, about … s left``."""
        share = k / self.total_steps if self.total_steps else 1.0
        left = elapsed * (1.0 - share) / share if share > 0 else float("nan")
        return (f"{self.desc}: step {k} of {self.total_steps} ({100 * share:.0f} %), "
                f"t = {t:.4g} s, {elapsed:.0f} s elapsed, about {left:.0f} s left")

    def simulation_finished(self, execution, error):
        if self.bar is not None:
            if error is not None:
                self.bar.set_postfix_str(f"stopped at t = {execution.algorithm.time:.6g} s")
            self.bar.close()
