"""Fixed-step master algorithms: Jacobi, Gauss–Seidel and iterative coupling with rollback.

All three share the machinery of :class:`FixedStepAlgorithm` (after libcosim's
``fixed_step_algorithm``):

- **Integer time.** The algorithm counts communication steps ``k``; the time is always computed
  as ``t_k = t0 + k·h`` (never accumulated), so 1000 steps of 0.1 s end exactly at 100.0.
- **Decimation.** A slave with step multiple ``m`` steps only when ``k % m == 0``, from ``t_k``
  by ``m·h``; its inputs are set just before its step and its outputs are refreshed just after it
  (so between its steps other slaves see its output at ``t_{k+m}``, held).
- **Vectorised exchange.** For each slave the outputs that feed connections are read with one
  get call per variable type; each slave's inputs are written with one set call per type
  (prepared once: :meth:`Slave.reader`, :meth:`Slave.writer`). The recorder's variables of a
  slave are read in the same get in the steps it records (``Exchange.request_reads``).
- **Initial exchange** (:meth:`FixedStepAlgorithm.initialize`): propagation sweeps in
  initialisation mode until the exchanged values stop changing, then
  ``exitInitializationMode`` slave by slave in ``init_order`` with the inputs refreshed
  from the slaves that already left initialisation (so e.g. the pantograph receives the wire
  height of the catenary's static equilibrium), then propagation sweeps again so every input is
  consistent with the outputs at t0.
- **Failures.** Failures of all slaves stepped in one communication step are collected into one
  :class:`~ocsim.cosim.errors.SimulationError`.

Algorithms
----------
``jacobi``
    All due slaves get their inputs from the outputs at ``t_k``, then all step. First order in
    ``h`` in the coupling error.
``gauss-seidel``
    Slaves step one after the other in ``order``; each gets the freshest outputs of the slaves
    before it (e.g. ``["wind", "catenary", "pantograph1"]`` gives the pantograph the wire state
    at ``t_{k+1}``; put the pantographs first for the other variant). First order.
``iterative``
    Strongly coupled: slaves are grouped into strongly connected components of the connection
    graph; acyclic slaves step once (Gauss–Seidel in topological order), each cyclic group is
    stepped, its states restored (``fmi2SetFMUstate``) and stepped again with the updated inputs
    until every monitored exchanged quantity changes by at most ``atol + rtol·|x|`` between two
    iterations (:class:`~ocsim.cosim.errors.CouplingError` after ``max_iterations``). Optional
    under-relaxation of the Real inputs with factor ``relaxation``.
"""

from __future__ import annotations

import logging
from typing import Mapping, Sequence

import numpy as np

from ..errors import ScenarioError, SimulationError
from ..shared_rules import WHOLE_MULTIPLE_RTOL, whole_multiple
from ..slave import Slave
from ..variables import suggest
from .connections import Connection, Exchange, same_values

__all__ = ["FixedStepAlgorithm", "JacobiAlgorithm", "GaussSeidelAlgorithm", "time_grid",
           "whole_steps", "check_order", "check_step_multiple"]

_log = logging.getLogger("ocsim.algorithm")


#: most steps a run may count: the step counter k is exact up to 2**53 in a float (t0 + k·h)
MAX_STEPS = 2 ** 53


def whole_steps(ratio: float, what: str, key: str) -> int:
    """``ratio`` as a whole number ≥ 1 of steps, else ScenarioError naming ``key`` (the one rule
    for stop time, output interval and step multiples, shared by scenario and algorithm; the
    arithmetic is the models' own, :func:`~ocsim.cosim.shared_rules.whole_multiple`)."""
    if not np.isfinite(ratio) or ratio > MAX_STEPS:
        raise ScenarioError(f"{what} = {ratio!r} steps: must be a finite whole number ≤ 2**53 "
                            "(the step count is exact only up to there)", key=key)
    n = whole_multiple(ratio)
    if n is None:
        raise ScenarioError(f"{what} must be a whole number ≥ 1, got {ratio!r} (relative "
                            f"tolerance {WHOLE_MULTIPLE_RTOL:g})", key=key)
    return n


def check_step_multiple(m, key: str) -> int:
    """A decimation factor (``step_multiple``) is an integer ≥ 1, else ScenarioError."""
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise ScenarioError(f"`{key}` = {m!r} must be an integer ≥ 1", key=key)
    return int(m)


def check_order(order: Sequence[str], instances, key: str) -> list[str]:
    """``order`` lists every instance of ``instances`` exactly once, else ScenarioError."""
    order = list(order)
    unknown = [n for n in order if n not in instances]
    if unknown:
        raise ScenarioError(f"`{key}` names unknown instance `{unknown[0]}`"
                            f"{suggest(unknown[0], instances)}", key=key)
    twice = sorted({n for n in order if order.count(n) > 1})
    if twice:
        raise ScenarioError(f"`{key}` lists instance `{twice[0]}` twice: {order}", key=key)
    missing = [n for n in instances if n not in order]
    if missing:
        raise ScenarioError(f"`{key}` must list every instance; missing {missing}", key=key)
    return order


def time_grid(start_time: float, step_size: float, n_steps: int) -> np.ndarray:
    """Communication times ``t0 + k·h`` for k = 0 … n_steps (never accumulated)."""
    return start_time + np.arange(n_steps + 1, dtype=np.int64) * step_size


class FixedStepAlgorithm:
    """Base of the fixed-step algorithms (see module docstring).

    Parameters
    ----------
    step_size : float
        [s] Communication step h, > 0 and finite.
    start_time : float
        [s] t0.
    step_multiples : mapping of str to int, optional
        Decimation factor per instance (default 1).
    order : sequence of str, optional
        Order of the slaves (Gauss–Seidel stepping, exitInitializationMode, propagation);
        default the order of ``slaves`` in :meth:`setup`.
    init_iterations : int
        Maximum propagation sweeps in each initial-exchange phase.
    init_order : sequence of str, optional
        Order of ``exitInitializationMode`` (default ``order``). Put the catenary before the
        pantographs so that they receive the wire height of its static equilibrium and start in
        static contact, also when they step first (Gauss–Seidel "pantographs first").
    """

    name = "fixed-step"

    def __init__(self, step_size: float, *, start_time: float = 0.0,
                 step_multiples: Mapping[str, int] | None = None,
                 order: Sequence[str] | None = None, init_iterations: int = 20,
                 init_order: Sequence[str] | None = None):
        if not (np.isfinite(step_size) and step_size > 0):
            raise ScenarioError(f"The communication step `step_size` must be finite and > 0, got {step_size!r}",
                                key="step_size")
        if not np.isfinite(start_time):
            raise ScenarioError(f"`start_time` must be finite, got {start_time!r}", key="start_time")
        self.step_size = float(step_size)
        self.start_time = float(start_time)
        self._multiples_arg = dict(step_multiples or {})
        self._order_arg = list(order) if order is not None else None
        self._init_order_arg = list(init_order) if init_order is not None else None
        self.init_iterations = int(init_iterations)
        self.k = 0
        self.slaves: dict[str, Slave] = {}
        self.counters = {"steps": 0, "slave_steps": {}, "iterations": 0, "max_iterations_used": 0,
                         "rollbacks": 0}

    # -- configuration ------------------------------------------------------------------------
    def setup(self, slaves: Mapping[str, Slave], connections: Sequence[Connection]) -> None:
        """Take the slaves (instantiated) and the checked connections."""
        self.slaves = dict(slaves)
        self.connections = list(connections)
        for c in self.connections:
            for inst in (c.source, c.target):
                if inst not in self.slaves:
                    raise ScenarioError(f"connection `{c}` names unknown instance `{inst}`"
                                        f"{suggest(inst, self.slaves)}", key=str(c))
        order = self._order_arg if self._order_arg is not None else list(self.slaves)
        self.order = check_order(order, self.slaves, "simulation.order")
        init_order = self._init_order_arg if self._init_order_arg is not None else order
        self.init_order = check_order(init_order, self.slaves, "simulation.init_order")
        self.multiples = {}
        for n in self.slaves:
            self.multiples[n] = check_step_multiple(self._multiples_arg.get(n, 1),
                                                    f"instances.{n}.step_multiple")
        for n in self._multiples_arg:
            if n not in self.slaves:
                raise ScenarioError(f"`step_multiples` names unknown instance `{n}`"
                                    f"{suggest(n, self.slaves)}", key="step_multiples")
        self.exchange = Exchange(self.slaves, self.connections)
        held: dict[str, set[str]] = {}
        for c in self.connections:   # a slower source's outputs are held over the target's steps
            if self.multiples[c.source] > self.multiples[c.target]:
                held.setdefault(c.target, set()).add(c.source)
        self.exchange.set_held_sources(held)
        self.counters["slave_steps"] = {n: 0 for n in self.slaves}
        #: every slave steps at every communication step (no decimation)
        self._all_due = all(m == 1 for m in self.multiples.values())

    # -- time ---------------------------------------------------------------------------------
    def time_at(self, k: int) -> float:
        """t_k = t0 + k·h."""
        return self.start_time + k * self.step_size

    @property
    def time(self) -> float:
        return self.time_at(self.k)

    def steps_until(self, stop_time: float) -> int:
        """Number of communication steps from t0 to ``stop_time`` (must be a whole number)."""
        return whole_steps((stop_time - self.start_time) / self.step_size,
                           f"(`stop_time` − `start_time`) / `step_size` = ({stop_time!r} − "
                           f"{self.start_time!r}) / {self.step_size!r}", "simulation.stop_time")

    def due(self, name: str, k: int | None = None) -> bool:
        return (self.k if k is None else k) % self.multiples[name] == 0

    # -- initial exchange ---------------------------------------------------------------------
    def _propagate(self) -> int:
        """Gauss–Seidel sweeps of push/refresh until the outputs stop changing."""
        ex = self.exchange
        for n in self.order:
            ex.refresh(n)
        for sweep in range(1, self.init_iterations + 1):
            before = ex.snapshot()
            for n in self.order:
                ex.push(n, ex.gather(n))
                ex.refresh(n)
            if same_values(before, ex.snapshot()):
                return sweep
        _log.warning("initial exchange not settled after %d sweeps", self.init_iterations)
        return self.init_iterations

    def initialize(self) -> None:
        """Initial exchange; call with all slaves in initialisation mode. Leaves them in step mode."""
        ex = self.exchange
        ex.end_requests()
        self._propagate()
        for n in self.init_order:
            ex.push(n, ex.gather(n))
            self.slaves[n].exit_initialization_mode()
            ex.refresh(n)
        self._propagate()
        self.k = 0

    # -- stepping -----------------------------------------------------------------------------
    def _step_slave(self, name: str, failures: list) -> bool:
        m = self.multiples[name]
        try:   # t_k = t0 + k·h as time_at forms it
            self.slaves[name].do_step(self.start_time + self.k * self.step_size, m * self.step_size)
        except SimulationError as exc:
            failures.extend(exc.failures)
            return False
        self.counters["slave_steps"][name] += 1
        return True

    def step(self) -> float:
        """Advance one communication step; return the new time t_{k+1}."""
        self.exchange.begin_step(self.k + 1)
        self._do_step()
        self.k += 1
        self.counters["steps"] += 1
        return self.time

    def _do_step(self) -> None:
        raise NotImplementedError


class JacobiAlgorithm(FixedStepAlgorithm):
    """Parallel (Jacobi) coupling: every due slave gets the outputs at t_k, then all step."""

    name = "jacobi"

    def _do_step(self):
        ex = self.exchange
        due = self.order if self._all_due else [n for n in self.order if self.due(n)]
        for n in due:
            ex.push_fresh(n)
        failures: list = []
        ok = [n for n in due if self._step_slave(n, failures)]
        if failures:
            raise SimulationError(failures=failures)
        for n in ok:
            ex.refresh(n)


class GaussSeidelAlgorithm(FixedStepAlgorithm):
    """Serial (Gauss–Seidel) coupling in ``order``: each slave sees the newest outputs."""

    name = "gauss-seidel"

    def _sweep(self, names: Sequence[str], failures: list, values_hook=None) -> None:
        ex = self.exchange
        for n in names:
            if values_hook is None:
                ex.push_fresh(n)      # held values of a slower slave not set again
            else:
                ex.push(n, values_hook(n, ex.gather(n)))
            if self._step_slave(n, failures):
                ex.refresh(n)

    def _do_step(self):
        failures: list = []
        self._sweep(self.order if self._all_due else [n for n in self.order if self.due(n)],
                    failures)
        if failures:
            raise SimulationError(failures=failures)
