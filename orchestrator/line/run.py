"""``ocsim run``: one overhead-line scenario into a run folder, with its EN 50317 summary.

:func:`run_scenario` is :func:`ocsim.cosim.execution.run_experiment` (manifest, results
written as the run goes) followed by :func:`ocsim.line.summary.write_summary`
(``summary.json``).
"""

from __future__ import annotations

from typing import Sequence

from ..cosim.execution import RunResult, SlaveFactory, run_experiment
from ..cosim.observers import Observer
from ..cosim.system import Scenario
from .summary import write_summary

__all__ = ["run_scenario"]


def run_scenario(scenario: Scenario, out_dir, *, slave_factory: SlaveFactory | None = None,
                 progress: bool | None = None, extra_observers: Sequence[Observer] = ()
                 ) -> RunResult:
    """Run ``scenario`` into ``out_dir`` (``results.h5``, ``manifest.json``, ``summary.json``).

    See :func:`~ocsim.cosim.execution.run_experiment` for the arguments and the failure
    behaviour (a SimulationError after the results so far and a "failed" manifest are on disk).
    A run whose catenary will compile its kernel (the first on a machine) says so on stderr
    before it starts (:mod:`ocsim.line.kernel_notice`).
    """
    notices = []
    if slave_factory is None:   # FMU slaves: announce a compile of the catenary's kernel
        from .kernel_notice import KernelNotice, pending_kernels

        notices = [KernelNotice(state, progress) for state in pending_kernels(scenario)]
    for notice in notices:
        notice.start()
    try:
        return run_experiment(scenario, out_dir, slave_factory=slave_factory,
                              progress=progress, extra_observers=extra_observers,
                              first_observers=notices, finish=write_summary)
    finally:
        for notice in notices:
            notice.stop(ok=False)      # no-op when the initialisation ended it
