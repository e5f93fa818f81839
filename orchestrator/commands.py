"""What each ``ocsim`` command does (the parser and the exit codes are in :mod:`ocsim.cli`).

Model-side commands (``statics``, ``modes``, the targets of ``wind-check``) run the model
packages in a subprocess (:mod:`ocsim.line.model_call`), never in this process, which
may host the FMUs that ship the same packages.
"""
from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Dict, List, Optional

from .line.summary_text import SUMMARY_ROWS, format_summary, format_value

from .api import (DEFAULT_FMU_DIR, RUN_ARTEFACTS, prepare_run_dir,  # noqa: F401 (re-exported)
                  reporting_builder as _reporting_builder, scenario_errors as _scenario_errors)
from .errors import EXIT_BAD_INPUT, EXIT_FAILED, Interrupted, RunFailed, UsageError  # noqa: F401

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"
#: the EN 50318:2002 scenarios run by ``ocsim validate en50318``: speed [km/h] -> file
EN50318_SCENARIOS = {250: SCENARIOS / "en50318_2002_250.toml",
                     300: SCENARIOS / "en50318_2002_300.toml"}


def _counts(args) -> Dict[str, int]:
    counts = {}
    for name in ("spans", "droppers_per_span", "wind_points_per_span", "pantographs"):
        value = getattr(args, name, None)
        if value is not None:
            counts[name] = value
    return counts


def cmd_build(args) -> int:
    from . import api
    from .line.build import FMU_SOURCES

    kinds = args.only or [k for k, s in FMU_SOURCES.items() if s.available]
    missing = [k for k in FMU_SOURCES if k not in kinds]
    built = api.build(args.out, kinds=kinds, counts=_counts(args),
                      compile_kernel=not getattr(args, "no_kernel", False),
                      progress=False if getattr(args, "quiet", False) else None,
                      aero_tables=getattr(args, "aero_tables", None) or ())
    for path in built.values():
        print(f"built {path}  (validates with zero problems)")
    if "catenary" in built and getattr(args, "aero_tables", None):
        from .cosim.fmu_file import describe_fmu
        from .line.aero_build import describe_tables

        for line in describe_tables(describe_fmu(built["catenary"]).build_options):
            print(line)
    if missing and not args.only:
        print(f"not built (sources not yet in this checkout): {', '.join(missing)}")
    return 0


def ensure_fmu(kind: str, out: Path, counts: Optional[Dict[str, int]] = None) -> Path:
    """Path of a built FMU in ``out``, checked, built or rebuilt exactly as a scenario's FMU
    is (:func:`ocsim.line.fmu_files.fmu_resolver`: missing, other counts, other
    sources)."""
    from .line.build import FMU_SOURCES
    from .line.fmu_files import fmu_resolver

    path = out / f"{FMU_SOURCES[kind].model_identifier}.fmu"
    table = {"kind": kind, "path": str(path), "counts": dict(counts or {})}
    with _scenario_errors():
        return fmu_resolver(builder=_reporting_builder)(kind, table, Path(".")).path


def cmd_wind_check(args) -> int:
    from .line.model_call import ModelInputError, call_model
    from .line.windcheck import wind_check

    if args.segments < 2:
        raise UsageError(f"`--segments` must be >= 2, got {args.segments}")
    params = {"seed": args.seed}
    if args.method is not None:
        params["method"] = args.method
    if args.sample_target is not None:
        params["sample_target"] = args.sample_target
    try:  # the model's own parameter rules, before anything is built or run
        call_model("ocsim_wind.parameters:WindParams", **params)
    except ModelInputError as exc:
        raise UsageError(str(exc)) from exc
    build = {"spans": args.spans, "wind_points_per_span": args.wind_points_per_span}
    fmu = ensure_fmu("wind", Path(args.fmu_dir), build)
    out = Path(args.out)
    try:
        summary = wind_check(out, fmu, segments=args.segments, seed=args.seed,
                             progress=not args.quiet, params=params, build=build)
    except ModelInputError as exc:
        raise UsageError(str(exc)) from exc
    print(f"\nWind check of {fmu.name}, method {summary['method']!r}, sample target "
          f"{summary['sample_target']!r}: {args.segments} segments of "
          f"{summary['segment_length_s']:.1f} s ({summary['segments_from']}) at point "
          f"{summary['point']} (contact wire)")
    print(f"{'component':28s} {'var sim':>9s} {'var target':>10s}  {'bands within 4 SE':>18s}"
          f"  {'sim/target per band (0.02-2 Hz)'}")
    for name, c in summary["components"].items():
        ratios = " ".join(f"{r:.2f}" for r in c["simulated_over_target"])
        print(f"{name:28s} {c['variance_simulated']:9.3f} {c['variance_target']:10.3f}  "
              f"{c['bands_within_4_se']:>8d} of {len(c['z_scores']):<8d}  {ratios}")
    print("co-coherence, 0.02-2 Hz where Davenport > 0.05: max |simulated - Davenport|, "
          f"max |{summary['model']} - Davenport|, max |z| simulated vs {summary['model']}")
    for name, c in summary["coherence"].items():
        parts = "; ".join(f"{sep}: {v['max_abs_simulated_minus_davenport']:.3f}, "
                          f"{v['max_abs_model_minus_davenport']:.3f}, "
                          f"{v['max_abs_z_simulated_vs_model']:.1f}" for sep, v in c.items())
        print(f"  {name:28s} {parts}")
    print(f"plots: {out / 'spectra.png'}, {out / 'coherence.png'}, {out / 'timeseries.png'}")
    return 0


def cmd_statics(args) -> int:
    import numpy as np

    from .line.model_call import ModelInputError, call_model

    try:
        reports = call_model("ocsim_catenary.reports:statics_reports", names=args.param_sets)
    except ModelInputError as exc:
        raise UsageError(str(exc)) from exc
    for report in reports:
        name = report["param_set"]
        D = len(report["dropper_x"])
        err = np.max(np.abs(report["height_error"]))
        print(f"\n{name}: {D} droppers, static contact-wire height at every dropper within "
              f"{err * 1e3:.3g} mm of the design (rule: 1 mm)")
        print(f"{'dropper':>7s} {'x [m]':>9s} {'cut length [m]':>15s} {'installed [m]':>14s} "
              f"{'force [N]':>10s} {'CW height [m]':>14s} {'design [m]':>11s} {'error [mm]':>11s}")
        rows = range(D) if args.all else _inner_span(report, report["span_length"])
        for m in rows:
            print(f"{m + 1:7d} {report['dropper_x'][m]:9.3f} {report['dropper_length'][m]:15.4f} "
                  f"{report['dropper_installed_length'][m]:14.4f} "
                  f"{report['dropper_force'][m]:10.2f} {report['contact_height'][m]:14.4f} "
                  f"{report['design_height'][m]:11.4f} {report['height_error'][m] * 1e3:11.2e}")
        if not args.all:
            print("(droppers of one central span; --all lists every dropper)")
    return 0


def _inner_span(report, span_length):
    """Indices of the droppers of the central span (inner spans repeat each other)."""
    import numpy as np

    span = np.floor(np.asarray(report["dropper_x"]) / span_length).astype(int)
    return np.flatnonzero(span == (span.max() + 1) // 2)


def cmd_modes(args) -> int:
    from .line.model_call import call_model

    span = getattr(args, "midspan_span", 5)
    rows = call_model("ocsim_catenary.reports:modes_table", midspan_span=span)
    print(f"First natural frequencies at the static equilibrium, ours against the seed (Song et "
          f"al. 2018, Tables 3-5): in each direction the mode of largest participation at the "
          f"contact wire's mid-span of span {span}, in the family (band of first modes) of "
          f"largest participation")
    print(f"{'table':>5s} {'case':>10s} {'lateral':>8s} {'seed':>5s} {'diff':>7s} {'family':>9s} "
          f"{'vertical':>9s} {'seed':>5s} {'diff':>7s} | bands lowest-highest/count [Hz]: "
          f"vertical, lateral contact wire, lateral messenger")
    fam_name = {"lateral_contact": "cw", "lateral_messenger": "messenger", None: "-"}
    for r in rows:
        rep = r["report"]
        bands = "  ".join(_band(rep["families"][k]) for k in
                          ("vertical", "lateral_contact", "lateral_messenger"))
        print(f"{r['table']:>5s} {r['case']:>10s} {r['lateral']:8.3f} {r['seed_lateral']:5.2f} "
              f"{r['lateral_diff'] * 100:+6.1f}% {fam_name[rep['lateral_family']]:>9s} "
              f"{r['vertical']:9.3f} {r['seed_vertical']:5.2f} {r['vertical_diff'] * 100:+6.1f}% "
              f"| {bands}{'  CROSSING' if rep['crossing'] else ''}")
    for r in rows:
        if r["report"]["crossing"]:
            print(f"CROSSING, table {r['table']} {r['case']}: {r['report']['crossing_reason']}")
    if getattr(args, "modes", False):
        for r in rows:
            _print_family_modes(r)
    print("Definitions (energy shares, participation, families, crossing): "
          "fmus/catenary/catenary_model/modal.py; the differences: fmus/catenary/README.md §5")
    return 0


def _band(f) -> str:
    if not f["count"]:
        return "-"
    return (f"{f['lowest']:.3f}-{f['highest']:.3f}/{f['count']}"
            + ("" if f["complete"] else "+ (cut: more modes needed)"))


def _print_family_modes(row) -> None:
    rep = row["report"]
    print(f"\ntable {row['table']} {row['case']}: modes of the first families (energy share of "
          f"the direction; of it, contact wire / messenger; participation at x = "
          f"{rep['midspan_x']:g} m, lateral / vertical)")
    for name, fam in rep["families"].items():
        print(f"  {name} (family participation lateral {fam['participation_lateral']:.3f}, "
              f"vertical {fam['participation_vertical']:.3f})")
        for m in fam["modes"]:
            print(f"    {m['frequency']:8.4f} Hz  {m['direction']:>8s} {m['direction_share']:5.2f}"
                  f"  cw {m['contact_share']:5.2f}  mw {m['messenger_share']:5.2f}  "
                  f"p_lat {m['participation_lateral']:6.3f}  p_vert {m['participation_vertical']:6.3f}")


def parse_overrides(items: Optional[List[str]]) -> Dict[str, object]:
    """``KEY=VALUE`` strings (VALUE in TOML syntax; a bare word is a string) → dict."""
    import tomllib

    out: Dict[str, object] = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"`--set {item}` must be KEY=VALUE, e.g. simulation.step_size=0.001")
        key, text = (s.strip() for s in item.split("=", 1))
        try:
            out[key] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = text
    return out


def _load(path: Path, overrides: Optional[Dict[str, object]] = None):
    """Load a scenario (FMUs built on demand); :func:`ocsim.api.load_scenario`."""
    from .api import load_scenario

    return load_scenario(path, overrides)


def _run(scenario_path: Path, out: Path, quiet: bool,
         overrides: Optional[Dict[str, object]] = None, overwrite: bool = False) -> dict:
    """Run one scenario with :func:`ocsim.run`; returns the summary, the post-processing
    settings, the scenario and the run's result (errors: those of :func:`ocsim.run`)."""
    from . import api

    run = api.run(scenario_path, out, set=overrides, overwrite=overwrite,
                  progress=False if quiet else None)
    sc = run.scenario_object
    return {"summary": run.result.summary, "post": sc.postprocess, "scenario": sc,
            "result": run.result, "run": run}


def cmd_run(args) -> int:
    path = Path(args.scenario)
    out = Path(args.out) if args.out else Path("out") / path.stem
    run = _run(path, out, args.quiet, parse_overrides(args.set), overwrite=args.overwrite)
    print(f"\n{run['scenario'].title}: {out}")
    print(format_summary(run["summary"], run["post"]))
    print(f"results: {out / 'results.h5' if (out / 'results.h5').exists() else out / 'results.csv'}, "
          f"{out / 'manifest.json'}, {out / 'summary.json'}; plots: ocsim report {out}")
    return 0


def _run_dir(text: str) -> Path:
    """A run folder whose results file is the one its manifest recorded, else UsageError
    (the checks of :func:`ocsim.runs.check_run_folder`)."""
    from .runs import check_run_folder

    d = Path(text)
    check_run_folder(d)
    return d


def _os_error(exc: OSError) -> str:
    """An OSError as "`path`: reason" (the path in backticks like every other message)."""
    if exc.filename:
        return f"`{exc.filename}`: {exc.strerror or exc}"
    return str(exc)


def cmd_report(args) -> int:
    from .cosim.errors import OrchestratorError
    from .line.plots import report, run_state

    d = _run_dir(args.run_dir)
    try:
        written = report(d, args.out)
    except OSError as exc:
        raise UsageError(f"cannot report `{d}`: {_os_error(exc)}") from None
    except (OrchestratorError, KeyError, ValueError) as exc:
        raise UsageError(f"cannot report `{d}`: {exc}") from exc
    partial = run_state(d)
    try:
        from .line.report_page import write_run_page

        html = write_run_page(d, written, note=partial)
    except OSError as exc:
        raise UsageError(f"cannot write the report page of `{d}`: {_os_error(exc)}") from None
    if partial:
        print(f"note: {partial}; the plots and the page say so", file=sys.stderr)
    for path in written:
        print(path)
    print(f"{len(written)} plots written; page: {html}")
    return 0


def cmd_export_csv(args) -> int:
    from .cosim.errors import OrchestratorError
    from .cosim.results import export_csv

    d = _run_dir(args.run_dir)
    h5 = d / "results.h5"
    if not h5.is_file():
        raise UsageError(f"`{d}` has no results.h5 (a run recorded as CSV already has results.csv)")
    out = Path(args.out) if args.out else d / "results.csv"
    try:
        export_csv(h5, out, args.signals)
    except KeyError as exc:
        raise UsageError(str(exc.args[0]) if exc.args else str(exc)) from exc
    except OSError as exc:
        raise UsageError(f"cannot export `{h5}`: {_os_error(exc)}") from None
    except OrchestratorError as exc:
        raise UsageError(f"cannot export `{h5}`: {exc}") from exc
    print(out)
    return 0


def cmd_salvage(args) -> int:
    """The recoverable rows of a run's results into a new run folder (the old one only read)."""
    import json

    from .cosim.errors import OrchestratorError
    from .cosim.results import results_file, results_integrity, salvage_results, write_json

    d = Path(args.run_dir)
    if not (d / "manifest.json").is_file():
        raise UsageError(f"`{d}` is not a run folder: no manifest.json")
    try:
        manifest = json.loads((d / "manifest.json").read_text(encoding="utf-8"))
        src = results_file(d)
    except (OSError, ValueError, OrchestratorError) as exc:
        raise UsageError(f"cannot salvage `{d}`: {exc}") from None
    new = Path(args.out) if args.out else d.with_name(d.name + ".salvaged")
    if new.is_file() or (new.is_dir() and any(new.iterdir())):
        raise UsageError(f"`--out` = `{new}` exists and is not empty; salvage writes a new "
                         "run folder (give another --out)")
    try:
        new.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot make the run folder `{new}`: {exc.strerror or exc}") from None
    try:
        rec = salvage_results(src, new / src.name)
    except OrchestratorError as exc:
        with contextlib.suppress(OSError):
            new.rmdir()   # made empty above: leave nothing
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"cannot salvage `{d}`: {_os_error(exc)}") from None
    start = manifest.get("start_time") or 0.0
    manifest.update(
        status="salvaged", sim_time_s=max(0.0, rec.last_time - start),
        results_file=results_integrity(new / src.name),
        salvage={"from": str(d.resolve()), "status_before": manifest.get("status"),
                 "source_bytes": src.stat().st_size, "rows": rec.rows,
                 "recorded_rows": rec.recorded, "last_time": rec.last_time,
                 "why_no_more": rec.reason})
    write_json(new / "manifest.json", manifest)
    of = f" of {rec.recorded}" if rec.recorded is not None else ""
    print(f"{rec.rows}{of} rows recovered (t up to {rec.last_time:.6g} s) into {new / src.name}"
          + (f"; no more because {rec.reason}" if rec.reason else ""))
    print(f"manifest: {new / 'manifest.json'} (status \"salvaged\"); plots: ocsim report {new}")
    return 0


def cmd_validate(args) -> int:
    from .line.en50318 import check_en50318

    out = Path(args.out)
    tables = {}
    for speed in args.speeds:
        # validate owns its run folders below --out and replaces them at each call
        run = _run(EN50318_SCENARIOS[speed], out / f"en50318_2002_{speed}", args.quiet,
                   overwrite=True)
        stats = run["summary"]["pantographs"]["pantograph1"]
        if "error" in stats:
            raise RunFailed(f"{speed} km/h: statistics not available: {stats['error']}")
        tables[speed] = (check_en50318(stats, speed), run)
    print("\nEN 50318:2002 reference case (catenary `en50318-2002`, pantograph `en50318-2002`), "
          "contact force filtered 0–20 Hz, spans 5 and 6")
    labels = {k: (label, unit) for k, label, unit, _ in SUMMARY_ROWS}
    head = f"{'quantity':28s} {'unit':>4s}"
    for speed in tables:
        head += f" | {str(speed) + ' km/h range':>15s} {'ocsim':>8s} {'':3s}"
    print(head)
    for i, (key, (label, unit)) in enumerate(labels.items()):
        line = f"{label:28s} {unit:>4s}"
        for speed, (rows, _) in tables.items():
            r = rows[i]
            rng = f"{r['low']:g}" if r["low"] == r["high"] else f"{r['low']:g} – {r['high']:g}"
            line += f" | {rng:>15s} {format_value(r['value']):>8s} {'in' if r['inside'] else 'OUT':3s}"
        print(line)
    for speed, (rows, run) in tables.items():
        n_in = sum(r["inside"] for r in rows)
        res = run["result"]
        print(f"{speed} km/h: {n_in} of {len(rows)} inside; {res.sim_time_s:.3g} s simulated in "
              f"{res.wall_time_s:.0f} s wall; run folder {out / f'en50318_2002_{speed}'}")
    print("Why ranges are missed, and the discretisation study: orchestrator/README.md")
    failed = sum(not r["inside"] for rows, _ in tables.values() for r in rows)
    return EXIT_FAILED if (args.strict and failed) else 0


def cmd_export_ssp(args) -> int:
    from .cosim.ssp import SspError, export_ssp

    if not Path(args.scenario).is_file():
        raise UsageError(f"scenario `{args.scenario}` not found (a TOML file, e.g. "
                         "scenarios/en50318_2002_300.toml)")
    out = Path(args.out)
    if out.is_dir():
        raise UsageError(f"`--out` = `{out}` is a folder; give the archive's file name, "
                         f"e.g. {out / 'system.ssp'}")
    sc = _load(Path(args.scenario), parse_overrides(args.set))
    try:
        done = export_ssp(sc, out)
    except SspError as exc:
        raise UsageError(str(exc)) from exc
    print(f"{done.path}: {len(done.components)} components, {done.connections} connections, "
          f"parameters {done.parameters}; SystemStructure.ssd (SSP 1.0) and "
          "OspSystemStructure.xml (libcosim) inside")
    return 0


def cmd_study(args) -> int:
    """``ocsim study STUDY.toml``: :func:`ocsim.study` (plan: check every case, build the FMUs;
    run the remaining cases on Dask; the table, the aggregates and the plots), then what it
    did."""
    from . import api

    done = api.study(args.study, args.out, workers=args.workers, scheduler=args.scheduler,
                     seeds=args.seeds, quick=args.quick,
                     progress=False if args.quiet else None, plots=not args.no_plots,
                     set=parse_overrides(getattr(args, "set", None)))
    counts, out = done.counts, done.folder
    print(f"cases run {counts['run']} (completed {counts['completed']}, failed "
          f"{counts['failed']}), skipped as complete {counts['skipped']}")
    print(f"table: {out / 'table.csv'}, {out / 'table.parquet'}; aggregates: "
          f"{out / 'aggregates.csv'}, {out / 'aggregates.parquet'}")
    if not args.no_plots:
        print(f"{len(done.plots)} plots in {out / 'plots'}")
    print(f"page: {done.page}")
    return EXIT_FAILED if counts["failed"] else 0


def cmd_export_netcdf(args) -> int:
    """``ocsim export-netcdf RUN [--out FILE]``: :meth:`ocsim.Run.to_netcdf`."""
    from .runs import open_run

    run = open_run(args.run_dir)
    out = Path(args.out) if args.out else run.folder / "results.nc"
    try:
        path = run.to_netcdf(out, signals=args.signals)
    except KeyError as exc:
        raise UsageError(str(exc.args[0]) if exc.args else str(exc)) from exc
    except OSError as exc:
        raise UsageError(f"cannot write `{out}`: {_os_error(exc)}") from None
    if run.partial:
        print(f"note: {run.partial_note}; the file says so (attribute `partial` = 1)",
              file=sys.stderr)
    print(path)
    return 0
