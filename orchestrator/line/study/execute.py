"""Running a study on Dask distributed.

:func:`plan_study` (client, before anything runs): every case's scenario is written out and
checked as a scenario (FMUs built once, here, into the folders the base scenario names: the
workers read them by path, so client and workers share a filesystem — measured in
``studies/README.md``: building the three FMUs costs 3 s, a case 10–60 s); a case whose folder
holds a completed run of the same digest is skipped (resume).

:func:`execute` submits the remaining cases to a Dask cluster — a ``LocalCluster`` of one
single-threaded worker process per core by default, or an existing scheduler — and gathers
them as they finish: each case's ``case.json`` is the record, the study table is rewritten
as cases land (at most every :data:`TABLE_INTERVAL_S`, and at the end), a progress bar (or,
when stderr is not a terminal, one log line per case) shows the ETA. A worker that dies mid-case (kill -9, segfault) makes the scheduler re-run the
case on another worker (up to ``distributed.scheduler.allowed-failures`` = 3 deaths, then the
case is recorded as failed); Ctrl-C (or SIGTERM, exit 143) cancels the cases, closes a local
cluster (its workers stop), keeps every finished case and says how to resume.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import signal
import sys
import threading
import time
import tomllib
from pathlib import Path
from typing import Callable

from distributed.diagnostics.plugin import WorkerPlugin

from ...cosim.errors import ScenarioError
from .case_folder import (CASE_FILE, case_document, digest_of, flatten_summary, is_complete,
                   prepare_case, read_case, scenario_text)
from .expansion import check_override_paths, expand_cases, override_source
from .spec import Case, Study, StudyError
from .table import case_row, write_table

__all__ = ["PlannedCase", "Plan", "plan_study", "execute", "StudyInterrupted", "connect",
           "default_workers", "collect_rows"]

_log = logging.getLogger("ocsim.study")
SCHEDULER_TIMEOUT_S = 5.0


class StudyInterrupted(Exception):
    """Ctrl-C or SIGTERM: the message says what was kept and how to resume; ``exit_code`` is
    128 + the signal."""

    def __init__(self, message: str, exit_code: int = 130):
        super().__init__(message)
        self.exit_code = exit_code


class _Terminated(KeyboardInterrupt):
    """SIGTERM, taken like Ctrl-C (a batch system stopping the study)."""


@contextlib.contextmanager
def _sigterm_as_interrupt():
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_terminated(signum, frame):
        raise _Terminated()

    previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@dataclasses.dataclass
class PlannedCase:
    case: Case
    dir: Path
    digest: str
    text: str
    done: bool


@dataclasses.dataclass
class Plan:
    study: Study
    out: Path
    cases: list[PlannedCase]

    @property
    def to_run(self) -> list[PlannedCase]:
        return [c for c in self.cases if not c.done]

    @property
    def axis_names(self) -> list[str]:
        return [a.name for a in self.study.axes]


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _read_doc(path: Path) -> tuple[dict, str]:
    text = path.read_text(encoding="utf-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"scenario `{path}` is not valid TOML: {exc}", key=str(path)) from None
    return doc, text


def plan_study(study: Study, out: Path, *, builder=None, describe=None) -> Plan:
    """Write out and check every case of ``study`` (see the module docstring).

    ``describe`` (tests with fake model descriptions) is passed to the scenario loader.
    Raises StudyError (exit 2) for any invalid case, naming the study key that set the value.
    """
    from ..scenario import parse_scenario

    out = Path(out)
    base_doc, _ = _read_doc(study.scenario)
    check_override_paths(study, base_doc, [*study.set, *(a.parameter for a in study.axes)],
                         f"the base scenario `{study.scenario.name}`")
    docs = {study.scenario: base_doc}
    if study.baseline is not None:
        docs[study.baseline] = _read_doc(study.baseline)[0]
    planned: list[PlannedCase] = []
    for case in expand_cases(study):
        case_dir = out / "cases" / case.id
        doc = case_document(docs[case.scenario], case, case.scenario.parent)
        text = scenario_text(doc, case, study.path)
        try:
            sc = parse_scenario(text, base_dir=case_dir, path=case_dir / "scenario.toml",
                                describe=describe, builder=builder)
        except ScenarioError as exc:
            src = override_source(study, getattr(exc, "key", None))
            where = f" (set by `{src}`)" if src else ""
            raise StudyError(f"case `{case.id}`{where}: {exc}", key=getattr(exc, "key", None)) \
                from exc
        digest = digest_of(doc, sc)
        planned.append(PlannedCase(case, case_dir, digest, text, is_complete(case_dir, digest)))
    return Plan(study, out, planned)


#: Dask settings of ocsim's LocalCluster: no statistical profiler (it samples every worker
#: thread's stack every 10 ms for the dashboard's profile page), and the event loop's tick, the
#: system monitor and the memory monitor every 1, 5 and 5 s instead of 20, 500 and 100 ms. An
#: idle cluster of 2 workers, each blocked 40 s in a subprocess (an `ocsim aero` case waiting
#: for its solver), took 6.6 core-s with Dask's defaults (5 % of a core per worker, 6 % in the
#: scheduler's process) and 0.8 core-s with these: docs/journal/2026-12-25-dask-idle-cost.md.
#: What a case computes does not depend on them; a worker over its memory limit is still
#: caught, within 5 s.
QUIET_DASK = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "5s",
}


def connect(scheduler: str | None, workers: int | None):
    """A Dask client: on ``scheduler`` (StudyError when it does not answer within
    SCHEDULER_TIMEOUT_S), else on a new LocalCluster of ``workers`` single-threaded processes.
    Returns (client, cluster or None)."""
    from distributed import Client, LocalCluster

    if not logging.getLogger("ocsim").isEnabledFor(logging.DEBUG):  # `ocsim -v` shows Dask's
        logging.getLogger("distributed").setLevel(logging.WARNING)
    if scheduler:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise StudyError(f"`--scheduler` {scheduler!r} does not answer within "
                             f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__}: {exc}); rule: the "
                             "address of a running `dask scheduler`, e.g. tcp://host:8786",
                             key="--scheduler") from None
        cluster = None
    else:
        import dask

        with dask.config.set(QUIET_DASK):     # the workers take it at their spawn
            cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                                   processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        client = Client(cluster)
        client.register_plugin(IgnoreSigint(), name="ocsim-ignore-sigint")
    client.register_plugin(TrimThreshold(), name="ocsim-trim-threshold")   # every cluster's
    return client, cluster


#: [B] glibc's trim threshold in a study's workers (:class:`TrimThreshold`)
TRIM_THRESHOLD_B = 16 << 20
#: [B] glibc's mmap threshold with it: the largest glibc's own adaptive threshold reaches on
#: 64-bit (DEFAULT_MMAP_THRESHOLD_MAX), which a set trim threshold stops adapting
MMAP_THRESHOLD_B = 32 << 20


def set_trim_threshold(nbytes: int = TRIM_THRESHOLD_B, mmap_bytes: int = MMAP_THRESHOLD_B) -> bool:
    """Set this process's glibc ``M_TRIM_THRESHOLD`` [B] (freed memory at the top of the heap
    goes back to the kernel only beyond it) and ``M_MMAP_THRESHOLD`` [B] (blocks below it come
    from the heap, not from a fresh mapping each time) with ``mallopt``. Returns whether the C
    library took both (False where it is not glibc)."""
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):          # no C library by name, no mallopt
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3          # glibc's malloc.h
    return bool(mallopt(m_trim_threshold, int(nbytes))) and bool(
        mallopt(m_mmap_threshold, int(mmap_bytes)))


class TrimThreshold(WorkerPlugin):
    """Worker plugin of every study's cluster (a LocalCluster's or ``--scheduler``'s, workers
    joining later included): glibc's trim and mmap thresholds at :data:`TRIM_THRESHOLD_B`,
    :data:`MMAP_THRESHOLD_B`. Dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_`` =
    65 536 B, so the pages of the arrays a catenary step frees went back to the kernel and
    faulted in again at the next step's allocations: with it, a seed §6.1 case ran ≈ 1.27×
    slower (`ocsim run` with the same environment variable: 1.27×; with these thresholds set at
    its start: 1.03×, within the noise; docs/journal/2026-12-25-worker-malloc-trim.md). Where
    the memory goes, not what is computed: the results are the same bits. A solver the worker
    starts as a child process does not inherit ``mallopt``: ``ocsim aero`` drops the variable
    from its solver's environment instead (:data:`..aero.foam.DROPPED_ENV`)."""

    def setup(self, worker):
        if not set_trim_threshold():
            _log.debug("worker %s: the C library did not take M_TRIM_THRESHOLD", worker.address)


class IgnoreSigint(WorkerPlugin):
    """Worker plugin of a LocalCluster: its worker processes ignore SIGINT. A terminal's Ctrl-C
    reaches the whole process group; the client then stops the workers itself (closing the
    cluster), instead of each worker dying with its own KeyboardInterrupt traceback."""

    def setup(self, worker):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def collect_rows(plan: Plan) -> list[dict]:
    """Table rows of every case from its folder (``case.json``, ``summary.json``)."""
    rows = []
    for pc in plan.cases:
        info = read_case(pc.dir) or {"id": pc.case.id, "point": pc.case.point,
                                     "values": [list(v) for v in pc.case.values],
                                     "seed": pc.case.seed, "status": "pending"}
        q = {}
        if info.get("status") == "completed":
            try:
                q = flatten_summary(json.loads((pc.dir / "summary.json").read_text()))
            except (OSError, ValueError):
                info = {**info, "status": "failed", "message": "summary.json missing or unreadable"}
        rows.append(case_row(info, q, plan.axis_names))
    return rows


class _Progress:
    """tqdm bar over cases on a terminal, else one log line per case with the ETA."""

    def __init__(self, total: int, enabled: bool | None, stream=None):
        from tqdm import tqdm

        self.stream = stream or sys.stderr
        self.total = total
        self.done = 0
        self.t0 = time.perf_counter()
        tty = self.stream.isatty() if hasattr(self.stream, "isatty") else False
        self.bar = tqdm(total=total, unit="case", file=self.stream, dynamic_ncols=True,
                        desc="study") if (enabled is None and tty) or enabled is True else None
        self.lines = enabled is not False and self.bar is None

    def update(self, case_id: str, info: dict) -> None:
        self.done += 1
        wall = info.get("wall_time_s")
        status = info.get("status")
        if self.bar is not None:
            self.bar.set_postfix_str(f"{case_id}: {status}", refresh=False)
            self.bar.update(1)
            if status != "completed":
                self.bar.write(f"case {case_id} {status}: {(info.get('message') or '')[:300]}")
            return
        if self.lines:
            elapsed = time.perf_counter() - self.t0
            eta = elapsed / self.done * (self.total - self.done)
            took = f" in {wall:.1f} s" if isinstance(wall, (int, float)) else ""
            msg = f": {info.get('message')}" if status != "completed" and info.get("message") else ""
            print(f"[{self.done}/{self.total}] case {case_id} {status}{took}; elapsed "
                  f"{_hms(elapsed)}, ETA {_hms(eta)}{msg[:300]}", file=self.stream, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


#: [s] the study's table (table.csv/.parquet and the aggregates) is written again when a case
#: ends at least this long after its last writing, and always at the end and on an
#: interrupt; the case folders hold every result meanwhile (a study run again rebuilds the
#: table from them). Writing it after every case cost the main process 85-115 ms of CPU per
#: case on the 161-case ensemble, ~2 % of the two cores the workers step on.
TABLE_INTERVAL_S = 10.0


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def execute(plan: Plan, *, scheduler: str | None = None, workers: int | None = None,
            progress: bool | None = None, runner: str | None = None,
            on_case: Callable[[dict], None] | None = None, resume_hint: str = "") -> dict:
    """Run the cases of ``plan`` that are not done; returns counts
    {"run", "skipped", "completed", "failed"}. See the module docstring."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError

    from .case_folder import run_case

    plan.out.mkdir(parents=True, exist_ok=True)
    todo = plan.to_run
    counts = {"run": 0, "skipped": len(plan.cases) - len(todo), "completed": 0, "failed": 0}
    if not todo:
        write_table(collect_rows(plan), plan.axis_names, plan.out)
        return counts
    client, cluster = connect(scheduler, workers)
    bar = None
    futures = {}
    try:
        with _sigterm_as_interrupt():
            for pc in todo:
                prepare_case(pc.dir, pc.text, pc.case, pc.digest)
            write_table(collect_rows(plan), plan.axis_names, plan.out)
            written = time.monotonic()
            bar = _Progress(len(todo), progress)
            for pc in todo:
                f = client.submit(run_case, str(pc.dir.resolve()), runner, pure=False,
                                  key=f"ocsim-case-{pc.case.id}-{pc.digest[:12]}-{time.time_ns()}")
                futures[f.key] = (f, pc)
            for f in as_completed([f for f, _ in futures.values()]):
                pc = futures.pop(f.key)[1]
                try:
                    info = f.result()
                except FutureCancelledError:
                    continue
                except Exception as exc:  # noqa: BLE001 -- KilledWorker and the like: failed
                    info = {**(read_case(pc.dir) or {}), "status": "failed",
                            "message": f"{type(exc).__name__}: {exc} (the worker process "
                                       "running this case died repeatedly)"}
                    (pc.dir / CASE_FILE).write_text(json.dumps(info, indent=2, default=str))
                # the result is on disk and here: let the worker forget it, or a worker dying
                # later would make the scheduler recompute this case ("lost computed task")
                f.release()
                counts["run"] += 1
                counts["completed" if info.get("status") == "completed" else "failed"] += 1
                if time.monotonic() - written >= TABLE_INTERVAL_S:
                    write_table(collect_rows(plan), plan.axis_names, plan.out)
                    written = time.monotonic()
                bar.update(pc.case.id, info)
                if on_case:
                    on_case(info)
            write_table(collect_rows(plan), plan.axis_names, plan.out)     # every case in it
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
        for f, _ in list(futures.values()):
            f.cancel()
        local = cluster is not None
        _close(client, cluster)
        client = cluster = None
        write_table(collect_rows(plan), plan.axis_names, plan.out)
        done = sum(1 for pc in plan.cases if is_complete(pc.dir, pc.digest))
        term = isinstance(exc, _Terminated)
        stopped = ("the local workers were stopped" if local else
                   "its cases on the cluster were cancelled")
        raise StudyInterrupted(
            f"interrupted{' by SIGTERM' if term else ''}: {done} of {len(plan.cases)} cases are "
            f"complete and kept in {plan.out} (table.csv); {stopped}. Resume with the same "
            f"command{(': ' + resume_hint) if resume_hint else ''} — completed cases are skipped.",
            exit_code=128 + (signal.SIGTERM if term else signal.SIGINT)) from None
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            _close(client, cluster)
    return counts


def _close(client, cluster) -> None:
    try:
        client.close(timeout=10)
    except Exception:  # noqa: BLE001 -- closing must not hide the study's own outcome
        _log.debug("closing the Dask client failed", exc_info=True)
    if cluster is not None:
        try:
            cluster.close(timeout=10)
        except Exception:  # noqa: BLE001
            _log.debug("closing the local cluster failed", exc_info=True)
