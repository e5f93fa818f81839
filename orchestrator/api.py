"""ocsim's public API: what the ``ocsim`` command line does, as functions (``import ocsim``).

The command line (:mod:`ocsim.commands`) calls these functions and prints what they return;
they print nothing on stdout and raise the typed errors of :mod:`ocsim.errors` (the same the
command line reports, with the same messages). What they say while they work (an FMU being
built, the catenary's kernel being compiled, a progress bar) goes to stderr, as progress.

>>> import ocsim
>>> run = ocsim.run("scenarios/en50318_2002_300.toml", out="out/en300")   # doctest: +SKIP
>>> run.statistics["pantograph1"]["mean"]                                  # doctest: +SKIP
>>> ds = run.to_xarray()                                                   # doctest: +SKIP
>>> ds["pantograph1.contact_force"].plot()                                 # doctest: +SKIP
"""
from __future__ import annotations

import contextlib
import json
import shutil
import sys
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional

from .errors import Interrupted, RunFailed, UsageError
from .runs import Run, Study, open_run, open_study

__all__ = ["run", "study", "build", "open_run", "open_study", "Run", "Study",
           "DEFAULT_FMU_DIR", "RUN_ARTEFACTS", "prepare_run_dir", "load_scenario"]

#: where ``ocsim build`` puts the FMUs by default (relative to the working folder)
DEFAULT_FMU_DIR = Path("build") / "fmus"
#: what a run writes into its folder (``overwrite=True`` removes exactly these first)
RUN_ARTEFACTS = ("results.h5", "results.csv", "results.nc", "manifest.json", "summary.json",
                 "report.html", "plots")


def prepare_run_dir(out: Path, overwrite: bool) -> None:
    """Make ``out`` ready to take a run: not a file, writable, and not holding another run
    unless ``overwrite`` (then the old run's artefacts, :data:`RUN_ARTEFACTS`, are removed, so
    nothing stale stays beside the new one). Raises :class:`~ocsim.errors.UsageError`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"`--out` = `{out}` is a file; give a folder for the run")
    old = out / "manifest.json"
    if old.is_file() and not overwrite:
        try:
            m = json.loads(old.read_text(encoding="utf-8"))
            what = f"a run of \"{m.get('title')}\" (status {m.get('status')}, started {m.get('started')})"
        except (OSError, ValueError):
            what = "a run (its manifest.json is unreadable)"
        raise UsageError(f"`{out}` already holds {what}; use --overwrite to replace it, or "
                         "another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".ocsim_write_test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"cannot write the run folder `{out}`: {exc.strerror or exc}") from None
    if overwrite:
        for name in RUN_ARTEFACTS:
            p = out / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()


def reporting_builder(kind, out_dir, counts, aero_tables=()):
    """``build_fmu`` that says on stderr what it builds (a build takes ~10 s) and, building
    the catenary, compiles its kernel as ``ocsim build`` does (announced; nothing to do when
    this machine has it): the builder of :func:`run` and :func:`study`."""
    from .line.build import build_fmu
    from .line.kernel_notice import compile_kernel

    extra = f" and the aerodynamic tables {[str(t) for t in aero_tables]}" if aero_tables else ""
    print(f"building {kind} FMU into {out_dir} with counts {counts or 'default'}{extra} ...",
          file=sys.stderr)
    path = build_fmu(kind, out_dir, counts, aero_tables=list(aero_tables))
    if kind == "catenary":
        compile_kernel(path)
    return path


@contextlib.contextmanager
def scenario_errors():
    """ScenarioError -> UsageError (exit 2); a failed build behind it -> BuildError (exit 1)."""
    from .cosim.errors import ScenarioError
    from .line.build import BuildError

    try:
        yield
    except ScenarioError as exc:
        if isinstance(exc.__cause__, BuildError):
            raise exc.__cause__ from None
        raise UsageError(str(exc)) from exc


def load_scenario(path, overrides: Optional[Mapping[str, Any]] = None):
    """Load and check a scenario (FMUs built on demand, saying so on stderr).

    Returns the checked :class:`~ocsim.cosim.system.Scenario`; raises
    :class:`~ocsim.errors.UsageError` (an invalid scenario) or
    :class:`~ocsim.line.build.BuildError` (an FMU that does not build)."""
    from .line.scenario import load_scenario as _load

    with scenario_errors():
        return _load(Path(path), builder=reporting_builder, overrides=dict(overrides or {}))


def run(scenario, out=None, *, set: Optional[Mapping[str, Any]] = None,  # noqa: A002
        overwrite: bool = False, progress: Optional[bool] = None) -> Run:
    """Run a scenario into a run folder (``ocsim run``).

    Parameters
    ----------
    scenario : str or path-like
        The scenario file (TOML), e.g. ``"scenarios/en50318_2002_300.toml"``. Its FMUs are
        built on demand (missing, built with other counts, or from other sources).
    out : str or path-like, optional
        The run folder (created); default ``out/<scenario file stem>``.
    set : mapping of str to value, optional
        Overrides of scenario keys, dotted key → value in the key's own type, e.g.
        ``{"simulation.stop_time": 1.0, "instances.wind.parameters.seed": 3}``
        (``ocsim run --set KEY=VALUE``); recorded in the manifest (``overrides``).
    overwrite : bool, default False
        Replace a run already in ``out`` (else that is a :class:`~ocsim.errors.UsageError`).
    progress : bool or None, default None
        Progress bar on stderr: True on, False off, None only on a terminal. The catenary's
        kernel compile (first run on a machine) is announced on stderr either way.

    Returns
    -------
    Run
        The completed run (:func:`open_run` of ``out``): ``summary``, ``statistics``,
        ``manifest``, ``to_xarray()``.

    Raises
    ------
    UsageError
        The scenario does not load, an FMU refuses a parameter value in initialisation
        (nothing simulated), or ``out`` holds another run.
    BuildError
        An FMU could not be built.
    RunFailed
        The simulation failed; the results so far and ``manifest.json`` (status "failed")
        are in ``out``. The FMU's :class:`~ocsim.cosim.errors.SimulationError` is the cause.
    Interrupted
        Ctrl-C or SIGTERM: stopped at a step boundary, the results so far kept (status
        "interrupted"); ``exit_code`` 130 or 143.
    """
    from .cosim.errors import ParameterRefused, ScenarioError, SimulationError
    from .cosim.interrupt import RunInterrupted
    from .line.run import run_scenario

    path = Path(scenario)
    out = Path(out) if out is not None else Path("out") / path.stem
    sc = load_scenario(path, set)
    prepare_run_dir(out, overwrite)
    try:
        res = run_scenario(sc, out, progress=progress)
    except ScenarioError as exc:    # checks made when the run starts (e.g. the results' size)
        raise UsageError(str(exc)) from exc
    except RunInterrupted as exc:
        raise Interrupted(f"{exc}; the results up to there and manifest.json (status "
                          f"\"interrupted\") are in {out}", exc.exit_code) from exc
    except SimulationError as exc:
        if isinstance(exc, ParameterRefused) and exc.time is None:   # typed by the FMU
            raise UsageError(f"{exc}\n(a parameter value the FMU refuses; nothing was "
                             "simulated)") from exc
        raise RunFailed(f"{exc}\n(results written so far and manifest.json are in {out})") from exc
    if res.steps != sc.n_steps:   # every run must reach its stop time
        raise RunFailed(f"the run stopped after {res.steps} of {sc.n_steps} steps")
    done = open_run(out)
    done.scenario_object = sc
    done.result = res
    return done


def build(out=DEFAULT_FMU_DIR, *, kinds: Optional[Iterable[str]] = None,
          counts: Optional[Mapping[str, int]] = None, compile_kernel: bool = True,
          progress: Optional[bool] = None, aero_tables: Iterable = ()) -> Dict[str, Path]:
    """Build and validate the FMUs (``ocsim build``).

    Parameters
    ----------
    out : str or path-like, default ``build/fmus``
        The folder the FMUs are written into (``WindField.fmu``, ``Catenary.fmu``,
        ``Pantograph.fmu``).
    kinds : iterable of str, optional
        Some of ``"wind"``, ``"catenary"``, ``"pantograph"``; default every FMU whose sources
        are in this checkout.
    counts : mapping of str to int, optional
        Build counts: ``spans`` (default 10), ``droppers_per_span`` (5),
        ``wind_points_per_span`` (5), ``pantographs`` (1).
    compile_kernel : bool, default True
        After building the catenary, compile its fast-path kernel (numba) into the user cache
        (once per machine, about 40 s; seconds when cached), so a first run or a study's
        workers find it ready.
    progress : bool or None
        Progress of the kernel compile: True, False, None only on a terminal.
    aero_tables : iterable of path-like, optional
        Aerodynamic table files (the catenary's format, e.g. written by ``ocsim aero``) to
        build into the catenary FMU, each with its ``*_cd_speed.csv`` companion when one is
        beside it (``fmus/catenary/README.md`` §1); read and checked by the catenary's reader
        before anything is built; selected by their file stem (``contact_aero_table``).

    Returns
    -------
    dict of str to Path
        kind → path of the built FMU, in the order built.

    Raises
    ------
    UsageError
        An unknown kind, a count outside its range, or a refused table (before anything is
        built).
    BuildError
        An FMU could not be built, or does not validate with zero problems.
    """
    from .line.build import FMU_SOURCES, BuildError, build_fmu, check_counts
    from .line.kernel_notice import compile_kernel as _compile

    try:   # before any build work: the count, the value and the rule (exit 2)
        checked = check_counts(dict(counts or {}),
                               label=lambda name: "--" + name.replace("_", "-"))
    except BuildError as exc:
        raise UsageError(str(exc)) from exc
    kinds = list(kinds) if kinds is not None else [k for k, s in FMU_SOURCES.items() if s.available]
    for kind in kinds:
        if kind not in FMU_SOURCES:
            raise UsageError(f"`kinds` must be some of {sorted(FMU_SOURCES)}, got {kind!r}")
    aero_tables = list(aero_tables or ())
    if aero_tables:
        from .line.aero_build import AeroTableError, wanted

        if "catenary" not in kinds:
            raise UsageError("`--aero-table` builds tables into the catenary FMU, which is not "
                             f"among the FMUs to build ({', '.join(kinds)})")
        try:    # the catenary's reader, and no shipped name (exit 2 before any build)
            wanted(aero_tables)
        except AeroTableError as exc:
            raise UsageError(str(exc)) from exc
    built: Dict[str, Path] = {}
    for kind in kinds:
        try:
            built[kind] = build_fmu(kind, Path(out), checked,
                                    aero_tables=aero_tables if kind == "catenary" else ())
        except BuildError as exc:
            from .line.aero_build import AeroTableError

            if isinstance(exc, AeroTableError):
                raise UsageError(str(exc)) from exc
            raise
        if kind == "catenary" and compile_kernel:
            _compile(built[kind], progress=progress)
    return built


def study(study_file, out=None, *, workers: Optional[int] = None,
          scheduler: Optional[str] = None, seeds: Optional[int] = None, quick: bool = False,
          progress: Optional[bool] = None, plots: bool = True,
          set: Optional[Dict[str, object]] = None) -> Study:
    """Run a study: a sweep and seed ensemble over a scenario, on Dask (``ocsim study``).

    Every case (point × seed) is written out and checked first (the FMUs are built here,
    once, and the catenary's kernel compiled); cases already complete in ``out`` are skipped
    (resume). The table and the aggregates are rewritten as each case lands.

    Parameters
    ----------
    study_file : str or path-like
        The study file (TOML, ``studies/*.toml``).
    out : str or path-like, optional
        The study folder; default ``out/studies/<stem>`` (``<stem>-quick`` with ``quick``).
    workers : int, optional
        Local worker processes (default: one per core); excludes ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to run the cases on.
    seeds : int, optional
        Run only the first ``seeds`` seeds of the ensemble.
    quick : bool, default False
        The study file's quick variant (seconds: the CI variant).
    progress : bool or None
        Progress bar on stderr: True, False, None only on a terminal.
    plots : bool, default True
        Draw the study's figures into ``out/plots`` at the end.
    set : dict, optional
        ``{dotted scenario key: value}`` added to the study's ``[set]`` for every case (and the
        baseline where ``[set]`` reaches it), e.g. ``{"instances.catenary.parameters.
        contact_aero_table": "contact_wire_seed2018"}``; an axis's parameter is refused. The
        cases' digests include it: give another ``out`` to keep both variants.

    Returns
    -------
    Study
        The study folder (:func:`open_study`) with ``counts`` of this call (cases ``run``,
        ``completed``, ``failed``, ``skipped``), ``plots`` (the figures written) and ``page``
        (``out/index.html``: the figures with the seed's claims and our verdicts). Failed
        cases are in ``counts["failed"]`` and the table's ``status``/``message``: not raised.

    Raises
    ------
    UsageError
        Bad ``workers``/``scheduler``, an invalid study or case, a scheduler that does not
        answer.
    BuildError
        An FMU could not be built.
    Interrupted
        Ctrl-C or SIGTERM: the finished cases and their table are kept.
    """
    from .cosim.errors import ScenarioError
    from .line.build import BuildError
    from .line.kernel_notice import ensure_kernels
    from .line.study import execute as ex
    from .line.study.spec import load_study

    if workers is not None and workers < 1:
        raise UsageError(f"`--workers` = {workers} must be ≥ 1")
    if workers is not None and scheduler:
        raise UsageError("`--workers` and `--scheduler` exclude each other (the cluster at "
                         "`--scheduler` has its own workers)")
    path = Path(study_file)
    try:
        spec = load_study(path, quick=quick, seeds=seeds, overrides=set)
        out = Path(out) if out is not None else Path("out") / "studies" / (
            path.stem + ("-quick" if quick else ""))
        plan = ex.plan_study(spec, out, builder=reporting_builder)
    except ScenarioError as exc:
        if isinstance(exc.__cause__, ScenarioError) and isinstance(exc.__cause__.__cause__, BuildError):
            raise exc.__cause__.__cause__ from None
        raise UsageError(str(exc)) from exc
    todo = len(plan.to_run)
    print(f"{spec.title}: {len(plan.cases)} cases ({len(spec.points())} points × "
          f"{len(spec.seeds)} seed{'s' if len(spec.seeds) > 1 else ''}"
          f"{' + baseline' if spec.baseline else ''}); "
          f"{len(plan.cases) - todo} complete already, {todo} to run; folder {out}",
          file=sys.stderr)
    if todo and scheduler is None:   # local workers share this machine's kernel cache
        ensure_kernels([(c.text, c.dir) for c in plan.to_run], progress=progress)
    hint = " ".join(["ocsim study", str(path), "--out", str(out)] + (["--quick"] if quick else [])
                    + ([f"--seeds {seeds}"] if seeds else [])
                    + ([f"--scheduler {scheduler}"] if scheduler else []))
    try:
        counts = ex.execute(plan, scheduler=scheduler, workers=workers, progress=progress,
                            resume_hint=hint)
    except ScenarioError as exc:      # the scheduler does not answer
        raise UsageError(str(exc)) from exc
    except ex.StudyInterrupted as exc:
        raise Interrupted(str(exc), exc.exit_code) from None
    written = []
    if plots:
        from .line.study.plots import study_plots

        written = study_plots(plan)
    from .line.study.page import write_study_page

    try:
        page = write_study_page(plan, written)
    except OSError as exc:
        raise UsageError(f"cannot write the study page in `{out}`: {exc.strerror or exc}") from None
    done = open_study(out)
    done.counts = dict(counts)
    done.plots = list(written)
    done.page = page
    return done
