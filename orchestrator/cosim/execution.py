"""Execution: owns the slaves, the algorithm and the observers, and runs an experiment.

- :class:`Execution` is the reusable core (the tests drive it with fake slaves)::

      ex = Execution(slaves, connections, algorithm, parameters=..., stop_time=...,
                     observers=[...])
      ex.run()     # initialise (two-phase parameters, initial exchange) and step to stop_time

- :func:`run_experiment` runs a loaded :class:`~ocsim.cosim.system.Scenario` with FMPy
  slaves into a run folder: ``manifest.json`` (at the start with status "running", at the end
  "completed" or "failed"), ``results.h5`` (or ``.csv``) written as the run goes, then the
  caller's ``finish(run_dir)`` (the line layer writes its summary there). On a failure it
  closes the results file (nothing written is lost), writes the manifest with the error and
  re-raises the :class:`~ocsim.cosim.errors.SimulationError` (instance, FMI call, time,
  the FMU's own message).
"""

from __future__ import annotations

import logging
import shutil
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .algorithm import Connection, FixedStepAlgorithm
from . import interrupt
from .errors import ScenarioError
from .observers import Observer, ProgressObserver, RecorderObserver
from .results.integrity import results_integrity
from .results.manifest import utc_now, write_manifest
from .results.reading import results_file
from .results.writers import CSVWriter, HDF5Writer
from .fmpy_slave import FMPySlave
from .slave import Slave
from .variables import suggest
from .work_dirs import make_work_dir

__all__ = ["Execution", "RunResult", "run_experiment", "apply_parameters", "SlaveFactory",
           "fmpy_slave_factory"]

_log = logging.getLogger("ocsim.execution")

#: callable(scenario, instance_name, work_dir) → Slave (not yet instantiated)
SlaveFactory = Callable[[Any, str, Path], Slave]


def _group_by_type(slave: Slave, values: Mapping[str, Any]):
    groups: dict[str, tuple[list[int], list[Any]]] = {}
    for name, value in values.items():
        var = slave.variable(name)
        vrs, vals = groups.setdefault(var.base_type, ([], []))
        vrs.append(var.vr)
        vals.append(value)
    return groups


def apply_parameters(slave: Slave, values: Mapping[str, Any], phase: int) -> list[str]:
    """Set the values settable in FMI phase ``phase`` (1: instantiated, 2: initialisation mode);
    one vectorised set per type. Returns the names set."""
    if phase == 1:
        chosen = {n: v for n, v in values.items() if slave.variable(n).settable_before_initialization}
    else:
        chosen = {n: v for n, v in values.items() if slave.variable(n).settable_in_initialization}
    for type_, (vrs, vals) in _group_by_type(slave, chosen).items():
        slave.set(type_, vrs, vals)
    return list(chosen)


def _check_applied(slave: Slave, values: Mapping[str, Any], set_names: set[str]) -> None:
    unset = [n for n in values if n not in set_names]
    if unset:
        v = slave.variable(unset[0])
        raise ScenarioError(
            f"parameter `{slave.name}.{unset[0]}` could not be set in either FMI phase "
            f"(causality `{v.causality}`, variability `{v.variability}`, initial `{v.initial}`)"
            + (f"; {len(unset) - 1} more: {unset[1:6]}" if len(unset) > 1 else ""),
            key=f"instances.{slave.name}.parameters.{unset[0]}")
    # read back: an FMU that silently ignores a value is caught here
    for type_, (vrs, vals) in _group_by_type(slave, values).items():
        got = slave.get(type_, vrs)
        for vr, want, have in zip(vrs, vals, got):
            if (want != have) if type_ != "Real" else not (float(want) == float(have)):
                name = next(n for n, var in slave.variables.items() if var.vr == vr)
                raise ScenarioError(
                    f"parameter `{slave.name}.{name}` was set to {want!r} but the FMU reports "
                    f"{have.item() if isinstance(have, np.generic) else have!r} (rule: a set "
                    "parameter must be taken as given)",
                    key=f"instances.{slave.name}.parameters.{name}")


@dataclass
class RunResult:
    """Outcome of :meth:`Execution.run` / :func:`run_scenario`."""

    steps: int
    sim_time_s: float
    wall_time_s: float
    counters: dict = field(default_factory=dict)
    #: [s] wall time of the stepping alone (after initialisation), for cost per step
    stepping_wall_s: float | None = None
    #: [s] wall time before the first step: instantiation, parameters, initialisation (a
    #: model's start-up work: the catenary's form-finding, its kernel's compile the first
    #: time on a machine); :func:`run_experiment` also counts the FMUs' loading
    startup_wall_s: float | None = None
    out_dir: Path | None = None
    summary: dict | None = None


class Execution:
    """Owns slaves, algorithm and observers (see module docstring).

    Parameters
    ----------
    slaves : mapping of instance name → Slave (not yet instantiated)
    connections : sequence of Connection (checked)
    algorithm : FixedStepAlgorithm
    parameters : mapping instance → {variable name: value}
    stop_time : float
        [s] a whole number of communication steps after the algorithm's start time.
    observers : sequence of Observer
    """

    def __init__(self, slaves: Mapping[str, Slave], connections: Sequence[Connection],
                 algorithm: FixedStepAlgorithm, *, stop_time: float,
                 parameters: Mapping[str, Mapping[str, Any]] | None = None,
                 observers: Sequence[Observer] = ()):
        self.slaves = dict(slaves)
        self.connections = list(connections)
        self.algorithm = algorithm
        self.stop_time = float(stop_time)
        self.parameters = {n: dict(p) for n, p in (parameters or {}).items()}
        for n in self.parameters:
            if n not in self.slaves:
                raise ScenarioError(f"parameters given for unknown instance `{n}`"
                                    f"{suggest(n, self.slaves)}", key=f"instances.{n}")
        self.observers = list(observers)
        self.n_steps = algorithm.steps_until(self.stop_time)
        self.initialized = False
        #: time.perf_counter() when the stepping started (None before)
        self.stepping_started: float | None = None
        self._instantiated: list[str] = []

    def add_observer(self, observer: Observer) -> None:
        self.observers.append(observer)

    def initialize(self) -> None:
        """Instantiate, set parameters in both FMI phases (checking each was set), run the
        initial exchange and leave every slave in step mode at t0."""
        t0 = self.algorithm.start_time
        self.algorithm.setup(self.slaves, self.connections)
        set_names: dict[str, set[str]] = {}
        for name, slave in self.slaves.items():
            slave.instantiate()
            self._instantiated.append(name)
            slave.setup_experiment(t0, self.stop_time)
            set_names[name] = set(apply_parameters(slave, self.parameters.get(name, {}), 1))
        for name, slave in self.slaves.items():
            slave.enter_initialization_mode()
            set_names[name] |= set(apply_parameters(slave, self.parameters.get(name, {}), 2))
            _check_applied(slave, self.parameters.get(name, {}), set_names[name])
        self.algorithm.initialize()
        self.initialized = True
        for o in self.observers:
            o.simulation_initialized(self)

    def run(self) -> RunResult:
        """Initialise (if not done) and step to ``stop_time``; on any error notify the observers
        (so the recorder closes its file), free the slaves and re-raise."""
        wall0 = _time.perf_counter()
        error: BaseException | None = None
        try:
            if not self.initialized:
                self.initialize()
            wall_stepping = self.stepping_started = _time.perf_counter()
            alg, observers, n_steps = self.algorithm, self.observers, self.n_steps
            requested = interrupt.requested
            while alg.k < n_steps:
                t = alg.step()
                for o in observers:
                    o.step_complete(self, alg.k, t)
                signal = requested()
                if signal is not None:
                    raise interrupt.RunInterrupted(signal, t)
        except BaseException as exc:
            error = exc
            raise
        finally:
            for o in self.observers:
                try:
                    o.simulation_finished(self, error)
                except Exception:  # an observer failing must not hide the run's error
                    _log.exception("observer %r failed at the end of the run", o)
                    if error is None:
                        raise
            self.close()
        end = _time.perf_counter()
        return RunResult(self.algorithm.k, self.algorithm.time - self.algorithm.start_time,
                         end - wall0, dict(self.algorithm.counters),
                         stepping_wall_s=end - wall_stepping,
                         startup_wall_s=wall_stepping - wall0)

    def close(self) -> None:
        """Terminate and free every instantiated slave; never raises (errors are logged)."""
        for name in reversed(self._instantiated):
            slave = self.slaves[name]
            for call in (slave.terminate, slave.free):
                try:
                    call()
                except Exception as exc:  # noqa: BLE001 -- cleanup must reach every slave
                    _log.warning("cleanup of `%s` (%s) failed: %s", name, call.__name__, exc)
        self._instantiated = []


# ---------------------------------------------------------------------------------------------
# scenario runs
# ---------------------------------------------------------------------------------------------


def fmpy_slave_factory():
    """Slave factory: FMPy slaves of the scenario's FMUs, each FMU file extracted once per
    process and shared by its instances and by later runs (``fmu_file.acquire_extraction``)."""

    def make(scenario, name: str, work_dir: Path) -> Slave:
        spec = scenario.fmus[scenario.instances[name].fmu]
        return FMPySlave(spec.path, name, model_description=spec.description.model_description)

    return make


def run_experiment(scenario, out_dir, *, slave_factory: SlaveFactory | None = None,
                   progress: bool | None = None, extra_observers: Sequence[Observer] = (),
                   finish: Callable[[Path], Any] | None = None,
                   first_observers: Sequence[Observer] = ()) -> RunResult:
    """Run a loaded scenario, writing results, manifest and summary into ``out_dir``.

    Parameters
    ----------
    scenario : ocsim.cosim.system.Scenario
    out_dir : path-like (created)
    slave_factory : callable(scenario, name, work_dir) → Slave, optional
        Default: FMPy slaves of the scenario's FMUs.
    progress : bool or None
        Progress bar: True on, False off, None only on a terminal.
    finish : callable(out_dir) → object, optional
        Called after a completed run; its value becomes ``RunResult.summary``.
    first_observers : sequence of Observer, optional
        Notified before the recorder and the progress bar (a notice of the start-up ends
        before the bar of the steps is drawn); ``extra_observers`` after them.

    Raises
    ------
    SimulationError
        A slave failed; results written so far and the manifest (status "failed") are on disk.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    check_results_fit(scenario, out_dir)
    factory = slave_factory or fmpy_slave_factory()
    wall0 = _time.perf_counter()
    manifest = out_dir / "manifest.json"
    started = utc_now()
    write_manifest(manifest, scenario, status="running", sim_time_s=0.0, wall_time_s=0.0,
                   started=started)
    work = make_work_dir()
    execution = None
    try:
        slaves = {name: factory(scenario, name, work) for name in scenario.instances}
        execution = Execution(slaves, scenario.connections, scenario.make_algorithm(),
                              stop_time=scenario.stop_time,
                              parameters={n: i.parameters for n, i in scenario.instances.items()},
                              observers=[*first_observers,
                                         *_observers(scenario, out_dir, progress),
                                         *extra_observers])
        with interrupt.deferred_interrupts(), blas_threads(BLAS_THREADS):
            result = execution.run()
    except BaseException as exc:
        sim = execution.algorithm.time - scenario.start_time if execution and execution.initialized else 0.0
        stopped = isinstance(exc, (interrupt.RunInterrupted, KeyboardInterrupt))
        now = _time.perf_counter()
        begun = execution.stepping_started if execution is not None else None
        write_manifest(manifest, scenario, status="interrupted" if stopped else "failed",
                       sim_time_s=sim, wall_time_s=now - wall0, started=started,
                       error=str(exc) or type(exc).__name__,
                       extra={"startup_wall_s": (begun if begun is not None else now) - wall0,
                              "stepping_wall_s": now - begun if begun is not None else 0.0})
        raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
    result.out_dir = out_dir
    result.wall_time_s = _time.perf_counter() - wall0
    result.startup_wall_s = execution.stepping_started - wall0   # with the FMUs' loading
    write_manifest(manifest, scenario, status="completed", sim_time_s=result.sim_time_s,
                   wall_time_s=result.wall_time_s, started=started,
                   extra={"counters": result.counters,
                          "startup_wall_s": result.startup_wall_s,
                          "stepping_wall_s": result.stepping_wall_s,
                          "results_file": results_integrity(results_file(out_dir))})
    if finish is not None:
        result.summary = finish(out_dir)
    return result


def _observers(scenario, out_dir: Path, progress: bool | None) -> list[Observer]:
    """The recorder (results file written as the run goes) and the progress display."""
    signals = RecorderObserver.signal_list(scenario.record)
    attrs = {"title": scenario.title, "step_size": scenario.step_size,
             "output_interval": scenario.output_interval, "postprocess": scenario.postprocess}
    chunk = {} if scenario.record_chunk_rows is None else {"chunk_rows": scenario.record_chunk_rows}
    if scenario.record_format == "csv":
        writer = CSVWriter(out_dir / "results.csv", signals, attrs, **chunk)
    else:
        writer = HDF5Writer(out_dir / "results.h5", signals, attrs, **chunk)
    return [RecorderObserver(scenario.record, writer, scenario.output_stride),
            ProgressObserver(scenario.n_steps, disable=None if progress is None else not progress,
                             desc=scenario.title)]


#: BLAS threads during a run. The FMUs compute in this interpreter (pythonfmu), and a BLAS
#: call sums in another order with another thread count: results then differ at ~1e-13
#: between a machine, a Dask worker (one thread) and a terminal run. One thread makes a run's
#: numbers independent of where it runs (and was faster on the loaded 2-core machine: a
#: 306 x 8192 mat-vec 1 ms against 11 ms threaded).
BLAS_THREADS = 1


def blas_threads(n: int):
    """Context manager limiting the BLAS/OpenMP thread pools of this process to ``n``.

    threadpoolctl limits the libraries loaded when it is entered; numpy and scipy each bring
    their own OpenBLAS, and the FMUs import scipy only when they are instantiated, so both are
    loaded here first."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n)


#: bytes per recorded value (float64; Integer and Boolean take less, so this bounds from above)
BYTES_PER_VALUE = 8


def results_size(scenario) -> int:
    """[bytes] upper estimate of the results file: rows × (signals + time) × 8."""
    rows = scenario.n_steps // scenario.output_stride + 1
    return rows * (len(scenario.record) + 1) * BYTES_PER_VALUE


def check_results_fit(scenario, out_dir: Path) -> None:
    """Refuse a run whose results would not fit on the disk of ``out_dir`` (before anything
    is written), with the estimate and the space there is."""
    need = results_size(scenario)
    free = shutil.disk_usage(out_dir).free
    if need > free:
        raise ScenarioError(
            f"the results of this run would take about {need / 1e9:.3g} GB "
            f"({scenario.n_steps // scenario.output_stride + 1} rows × {len(scenario.record) + 1} "
            f"columns × {BYTES_PER_VALUE} bytes) but `{out_dir}` has {free / 1e9:.3g} GB free; "
            "record fewer signals, a longer `simulation.output_interval` or a shorter run",
            key="simulation.output_interval")
