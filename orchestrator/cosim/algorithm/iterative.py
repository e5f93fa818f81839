"""Iterative (strongly coupled) co-simulation with rollback: see the ``iterative`` entry of
:mod:`ocsim.cosim.algorithm.fixed_step`'s module docstring."""

from __future__ import annotations

import logging
from typing import Sequence

import numpy as np

from ..errors import CouplingError, ScenarioError, SimulationError
from ..variables import suggest
from .fixed_step import GaussSeidelAlgorithm

__all__ = ["IterativeAlgorithm"]

_log = logging.getLogger("ocsim.algorithm")


class IterativeAlgorithm(GaussSeidelAlgorithm):
    """Strong coupling with rollback (see module docstring).

    Parameters
    ----------
    rtol, atol : float
        Convergence when every monitored quantity changes by at most ``atol + rtol·|x|``
        between two iterations.
    max_iterations : int
        Iterations allowed per step (≥ 2: convergence is judged between two iterates).
    relaxation : float
        Under-relaxation factor ω in (0, 1] for Real inputs from the second iteration on.
    monitor : sequence of str, optional
        ``"instance.variable"`` outputs judged for convergence; default every Real output
        exchanged inside a cyclic group.
    """

    name = "iterative"

    def __init__(self, step_size, *, rtol: float = 1e-8, atol: float = 1e-10,
                 max_iterations: int = 50, relaxation: float = 1.0,
                 monitor: Sequence[str] | None = None, **kwargs):
        super().__init__(step_size, **kwargs)
        if not (rtol >= 0 and atol >= 0 and rtol + atol > 0):
            raise ScenarioError(f"`rtol` and `atol` must be ≥ 0 and not both 0, got {rtol!r}, {atol!r}",
                                key="rtol")
        if not (isinstance(max_iterations, int) and max_iterations >= 2):
            raise ScenarioError(f"`max_iterations` must be an integer ≥ 2, got {max_iterations!r}",
                                key="max_iterations")
        if not (0 < relaxation <= 1):
            raise ScenarioError(f"`relaxation` must be in (0, 1], got {relaxation!r}", key="relaxation")
        self.rtol, self.atol = float(rtol), float(atol)
        self.max_iterations = max_iterations
        self.relaxation = float(relaxation)
        self.monitor = list(monitor) if monitor is not None else None

    def setup(self, slaves, connections):
        super().setup(slaves, connections)
        self.blocks = self._blocks()
        for block, cyclic in self.blocks:
            if not cyclic:
                continue
            ms = {self.multiples[n] for n in block}
            if len(ms) > 1:
                raise ScenarioError(
                    f"instances {block} are coupled in a loop and must share one `step_multiple`, "
                    f"got {[self.multiples[n] for n in block]}", key="step_multiple")
            for n in block:
                s = self.slaves[n]
                if not s.can_get_and_set_state:
                    raise ScenarioError(
                        f"`algorithm = \"iterative\"` restores FMU states, but instance `{n}` does "
                        "not declare canGetAndSetFMUstate; use \"gauss-seidel\" or \"jacobi\"",
                        key="algorithm")
                s.rollback_enabled = True
        known = {f"{c.source}.{c.source_variable.name}" for c in self.connections
                 if c.source_variable.base_type == "Real"}
        for m in self.monitor or ():
            if m not in known:
                raise ScenarioError(f"`monitor` entry `{m}` is not an exchanged Real output"
                                    f"{suggest(m, known)}", key="monitor")

    def _blocks(self) -> list[tuple[list[str], bool]]:
        """Strongly connected components in topological order (ties by ``order``)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        idx = {n: i for i, n in enumerate(self.order)}
        n = len(self.order)
        edges = {(idx[c.source], idx[c.target]) for c in self.connections}
        rows = [e[0] for e in edges]
        cols = [e[1] for e in edges]
        graph = csr_matrix((np.ones(len(edges)), (rows, cols)), shape=(n, n))
        _, labels = connected_components(graph, directed=True, connection="strong")
        comps: dict[int, list[str]] = {}
        for name in self.order:
            comps.setdefault(labels[idx[name]], []).append(name)
        deps = {c: set() for c in comps}
        for a, b in edges:
            if labels[a] != labels[b]:
                deps[labels[b]].add(labels[a])
        result, done = [], set()
        while len(done) < len(comps):
            ready = [c for c in comps if c not in done and deps[c] <= done]
            c = min(ready, key=lambda c: idx[comps[c][0]])
            done.add(c)
            members = comps[c]
            cyclic = len(members) > 1 or (idx[members[0]], idx[members[0]]) in edges
            result.append((members, cyclic))
        return result

    def _monitored(self, block: Sequence[str]) -> tuple[np.ndarray, list[str]]:
        ex = self.exchange
        vals, names = [], []
        for n in block:
            if "Real" not in ex.cache[n]:
                continue
            v = np.asarray(ex.cache[n]["Real"], dtype=float)
            nm = ex.out_names[n]["Real"]
            if self.monitor is not None:
                keep = np.array([x in self.monitor for x in nm], dtype=bool)
                v, nm = v[keep], [x for x, k in zip(nm, keep) if k]
            vals.append(v)
            names.extend(nm)
        return (np.concatenate(vals) if vals else np.empty(0)), names

    def _do_step(self):
        failures: list = []
        for block, cyclic in self.blocks:
            due = [n for n in block if self.due(n)]
            if not due:
                continue
            if not cyclic:
                self._sweep(due, failures)
                if failures:
                    raise SimulationError(failures=failures)
                continue
            self._iterate(due, failures)

    def _iterate(self, block: list[str], failures: list) -> None:
        states = {n: self.slaves[n].get_state() for n in block}
        last_inputs: dict[str, dict] = {}

        def relax(name, values):
            if iteration > 1 and self.relaxation < 1.0 and "Real" in values and name in last_inputs:
                values = dict(values)
                values["Real"] = (self.relaxation * np.asarray(values["Real"])
                                  + (1.0 - self.relaxation) * last_inputs[name]["Real"])
            if "Real" in values:
                last_inputs[name] = {"Real": np.array(values["Real"], dtype=float)}
            return values

        try:
            previous = None
            for iteration in range(1, self.max_iterations + 1):
                if iteration > 1:
                    for n in block:
                        self.slaves[n].set_state(states[n])
                        self.exchange.forget(n)      # its inputs are those of the state again
                    self.counters["rollbacks"] += 1
                # without relaxation the values are not changed: the plain sweep (held values
                # not set again, see Exchange.push_fresh)
                self._sweep(block, failures, relax if self.relaxation < 1.0 else None)
                if failures:
                    raise SimulationError(failures=failures)
                current, names = self._monitored(block)
                if previous is not None:
                    scale = self.atol + self.rtol * np.abs(current)
                    ratio = np.abs(current - previous) / scale
                    worst = int(np.argmax(ratio)) if ratio.size else -1
                    if ratio.size == 0 or ratio[worst] <= 1.0:
                        break
                previous = current
            else:
                lines = tuple(line for n in block for line in self.slaves[n].last_log_lines[-5:])
                raise CouplingError(block, self.time, self.max_iterations, float(ratio[worst]),
                                    names[worst], lines)
            self.counters["iterations"] += iteration
            self.counters["max_iterations_used"] = max(self.counters["max_iterations_used"], iteration)
        finally:
            for n in block:
                try:
                    self.slaves[n].free_state(states[n])
                except SimulationError:
                    pass  # the step failure being raised is the one to report
