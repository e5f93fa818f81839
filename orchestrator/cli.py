"""The ``ocsim`` command line: the parser and the exit codes.

Commands: ``build``, ``wind-check``, ``statics``, ``modes``, ``run SCENARIO --out DIR``,
``report DIR``, ``export-csv DIR``, ``export-netcdf DIR``, ``salvage DIR``, ``validate en50318``, ``study STUDY``,
``aero`` (:mod:`ocsim.aero`); ``ocsim COMMAND --help`` for each.
What each does is in :mod:`ocsim.commands`.

Exit codes: 0 success, 1 a simulation or build failed, 2 bad input (unknown option value,
bad parameter, missing file, invalid scenario or study), 130 a run or study interrupted by
Ctrl-C, 143 by SIGTERM.

Interrupts (:data:`INTERRUPTS`, in the help of ``run`` and ``study``): a run stops at a step
boundary and keeps its results so far; started with SIGINT ignored (a background job of a
shell without job control: ``ocsim run ... &`` in a script), ``ocsim`` keeps ignoring Ctrl-C,
as the shell intends, and SIGTERM stops it (:mod:`ocsim.cosim.interrupt`).
"""
from __future__ import annotations

import argparse
import logging
import sys
from typing import Callable, Dict, List, Optional

from .commands import (DEFAULT_FMU_DIR, EN50318_SCENARIOS, EXIT_BAD_INPUT, EXIT_FAILED,
                       Interrupted, RunFailed, UsageError, cmd_build, cmd_export_csv, cmd_export_netcdf, cmd_modes, cmd_report,
                       cmd_export_ssp, cmd_run, cmd_salvage, cmd_statics, cmd_study, cmd_validate,
                       cmd_wind_check)

__all__ = ["main", "make_parser", "EXIT_BAD_INPUT", "EXIT_FAILED", "EXTRA_COMMANDS"]


def _add_count_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spans", type=int, help="number of spans S (default 10)")
    p.add_argument("--wind-points-per-span", dest="wind_points_per_span", type=int,
                   help="wind points per span P on each wire (default 5)")
    p.add_argument("--droppers-per-span", dest="droppers_per_span", type=int,
                   help="droppers per span D (default 5)")
    p.add_argument("--pantographs", type=int, help="number of pantographs K (default 1)")


COMMANDS: Dict[str, Callable] = {}

#: how ``run`` and ``study`` take interrupts (the end of their help)
INTERRUPTS = ("Interrupts: Ctrl-C (SIGINT) or SIGTERM stops it and keeps what is finished (a "
              "run stops at a step boundary, a study keeps its finished cases): exit 130 or "
              "143. Started with SIGINT ignored (a background job: `ocsim ... &` in a "
              "script) it keeps ignoring Ctrl-C, as the shell intends; SIGTERM (`kill PID`) "
              "still stops it.")


def _add_run_folder_parsers(sub) -> None:
    """The commands that read a finished run folder: report, export-csv, export-netcdf, salvage."""
    p = sub.add_parser("report", help="plots and the report page of a finished run",
                       description="Write the PNG plots a run supports into DIR/plots/ (or "
                                   "--out): contact force over position and its spectrum, "
                                   "support uplift, mid-span displacements, their spectra, "
                                   "maximum deviation along the spans, seed eq. 16 indices; "
                                   "and DIR/report.html, one self-contained page with the "
                                   "summary table beside the ranges it is checked against, "
                                   "the plots, the scenario and its overrides, the manifest.")
    p.add_argument("run_dir", metavar="DIR", help="folder written by `ocsim run`")
    p.add_argument("--out", metavar="PLOTS", help="plot folder (default DIR/plots)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("export-csv", help="results.h5 of a run as CSV",
                       description="Write DIR/results.h5 as CSV (time column, one column per "
                                   "signal) to DIR/results.csv or --out.")
    p.add_argument("run_dir", metavar="DIR", help="folder written by `ocsim run`")
    p.add_argument("--out", metavar="FILE", help="CSV file (default DIR/results.csv)")
    p.add_argument("--signals", nargs="+", metavar="SIGNAL",
                   help="only these signals, e.g. pantograph1.contact_force")
    p.set_defaults(func=cmd_export_csv)

    p = sub.add_parser("export-netcdf", help="a run's results as netCDF-4 (xarray)",
                       description="Write the results of DIR as a netCDF-4 file (h5netcdf), "
                                   "the Dataset of ocsim.open_run(DIR).to_xarray(): the time "
                                   "coordinate [s], every recorded variable with its unit and "
                                   "description, vector variables along their index dimension "
                                   "with the position along the line [m] where they have one, "
                                   "the scenario, overrides and manifest as attributes. A "
                                   "partial run gives the rows on disk, marked `partial` = 1.")
    p.add_argument("run_dir", metavar="DIR", help="folder written by `ocsim run`")
    p.add_argument("--out", metavar="FILE", help="netCDF file (default DIR/results.nc)")
    p.add_argument("--signals", nargs="+", metavar="SIGNAL",
                   help="only these: instance.variable, or instance.base for a whole vector, "
                        "e.g. pantograph1.contact_force catenary.cw_dz")
    p.set_defaults(func=cmd_export_netcdf)

    salvage_help = "the readable rows of a run's truncated or damaged results file"
    p = sub.add_parser("salvage", help=salvage_help, description=(
                    "Copy every complete row of DIR's results file up to the first chunk "
                    "that is cut off, missing or fails its checksum into a new run folder "
                    "(default DIR.salvaged): a valid results file with those rows bit for bit, "
                    "and DIR's manifest with status \"salvaged\" and what was recovered. DIR is "
                    "only read. Exit 2 when nothing is recoverable or the new folder exists. "
                    "Cost: reading and writing the recovered rows (seconds per 100 MB)."))
    p.add_argument("run_dir", metavar="DIR", help="folder written by `ocsim run`")
    p.add_argument("--out", metavar="NEW", help="new run folder (default DIR.salvaged)")
    p.set_defaults(func=cmd_salvage)


def make_parser() -> argparse.ArgumentParser:
    # Long on purpose: one declarative table of every command and option, so that the help a
    # user reads is in one place; the work of each command is in ocsim.commands.
    parser = argparse.ArgumentParser(
        prog="ocsim",
        description="ocsim: railway overhead contact line under 3D stochastic wind with a "
                    "moving pantograph, as FMI 2.0 co-simulation FMUs.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("build", help="build and validate the FMUs",
                       description="Build every FMU (or --only some) into DIR and validate "
                                   "each with FMPy; fails if any has a problem. Building the "
                                   "catenary also compiles its fast-path kernel (numba) into "
                                   "the user cache, once per machine (about 40 s; seconds when "
                                   "cached), so a first run or a study's workers find it ready.")
    p.add_argument("--out", default=str(DEFAULT_FMU_DIR), help="output folder (default %(default)s)")
    p.add_argument("--only", nargs="+", choices=["wind", "catenary", "pantograph"],
                   help="build only these FMUs")
    p.add_argument("--no-kernel", dest="no_kernel", action="store_true",
                   help="do not compile the catenary's kernel (the first run does it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar for the kernel compile")
    p.add_argument("--aero-table", dest="aero_tables", action="append", default=[],
                   metavar="FILE", help="an aerodynamic table (alpha_deg,cd,cl CSV, e.g. from "
                   "`ocsim aero`) to build into the catenary FMU with its *_cd_speed.csv "
                   "companion if beside it; selected by its file stem (contact_aero_table); "
                   "repeatable; checked before anything is built")
    _add_count_options(p)
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("wind-check", help="check WindField.fmu against its target statistics",
                       description="Run WindField.fmu (default build, 102 points) in FMPy and "
                                   "plot simulated versus target spectra and coherence. Cost on "
                                   "a quiet 2-core machine: about 20 s with the default 32 "
                                   "segments (`--method spectral`: one FMU instance per "
                                   "segment, about 10 s each at 102 points), plus about 10 s "
                                   "the first time (the build).")
    p.add_argument("--out", default="out/wind-check", help="folder for plots (default %(default)s)")
    p.add_argument("--fmu-dir", default=str(DEFAULT_FMU_DIR),
                   help="where WindField.fmu is, or is built (default %(default)s)")
    p.add_argument("--segments", type=int, default=32,
                   help="independent 204.8 s segments to average (default %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default %(default)s; "
                   "spectral: the first of the segments' seeds)")
    p.add_argument("--method", choices=["ar", "spectral"], default=None,
                   help="wind generator (default: the FMU's, 'ar'); 'spectral' runs one FMU "
                        "instance per segment (only seeds give independent spectral segments)")
    p.add_argument("--sample-target", choices=["received", "band-limited", "aliased"],
                   default=None, help="spectrum the samples carry (default: the FMU's)")
    p.add_argument("--spans", type=int, default=10, help="build counts of the FMU checked "
                   "(default %(default)s; the check's point is the middle of the contact wire)")
    p.add_argument("--wind-points-per-span", dest="wind_points_per_span", type=int, default=5,
                   help="wind points per span P (default %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_wind_check)

    p = sub.add_parser("statics", help="form-finding: dropper lengths and static heights",
                       description="Form-find the named catenary parameter sets and print the "
                                   "dropper lengths and the static contact-wire heights.")
    p.add_argument("param_sets", nargs="*", metavar="SET",
                   help="seed-2018, en50318-2002, benchmark-2015 (default: all)")
    p.add_argument("--all", action="store_true", help="list every dropper, not one span")
    p.set_defaults(func=cmd_statics)

    p = sub.add_parser(
        "modes", help="first natural frequencies against seed Tables 3-5",
        description="The seed catenary and its Table 4 (tension) and Table 5 (span) variants: "
                    "per direction the band of first modes, the mode of largest participation "
                    "at the evaluated mid-span (what the seed's tables list) beside the seed, "
                    "and a flag where the lateral families of the two wires cross.")
    p.add_argument("--midspan-span", type=int, default=5, metavar="S",
                   help="span whose contact-wire mid-span is evaluated (default 5, the seed's)")
    p.add_argument("--modes", action="store_true",
                   help="also list every mode of the first families: energy share per wire "
                        "and participation at the mid-span")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser(
        "run", help="run a scenario (coupled FMUs) and print its summary", epilog=INTERRUPTS,
        description="Load SCENARIO (TOML; schema in orchestrator/cosim/system.py and orchestrator/line/scenario.py), build missing FMUs "
                    "with the counts it needs, run it with a progress bar, write DIR/results.h5, "
                    "DIR/manifest.json and DIR/summary.json, and print the summary table "
                    "(EN 50317 statistics of every pantograph's contact force). Exit 2 for an "
                    "invalid scenario, 1 for a failed simulation, 130 on Ctrl-C. Cost on a "
                    "quiet 2-core machine: the EN 50318 300 km/h scenario 5-6 s, the seed's "
                    "80 s wind-only case 4-5 s, the wind + pantograph case about 5 s (FMU "
                    "builds the first time: about 10 s each; the catenary's numba kernel the "
                    "first time on a machine: about 40 s).")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, e.g. "
                   "scenarios/en50318_2002_300.toml")
    p.add_argument("--out", metavar="DIR", help="run folder (default out/<scenario name>)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario value (TOML syntax), repeatable, e.g. "
                        "--set simulation.step_size=0.001 "
                        "--set instances.catenary.parameters.element_length=0.25")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run already in DIR (its results, manifest, summary and "
                        "plots are removed first); without it such a DIR is refused")
    p.set_defaults(func=cmd_run)

    _add_run_folder_parsers(sub)

    p = sub.add_parser("validate", help="validation cases (EN 50318:2002)",
                       description="Run the EN 50318:2002 reference case at 250 and 300 km/h "
                                   "through the three FMUs (scenarios/en50318_2002_*.toml) and "
                                   "print each quantity, its reference range, ocsim's value and "
                                   "in/out. Cost: about 15 s for both speeds on a quiet "
                                   "2-core machine (the fast catenary path).")
    p.add_argument("case", choices=["en50318"], help="validation case")
    p.add_argument("--out", metavar="DIR", default="out/validate",
                   help="folder for the run folders (default %(default)s)")
    p.add_argument("--speeds", nargs="+", type=int, choices=sorted(EN50318_SCENARIOS),
                   default=sorted(EN50318_SCENARIOS), help="speeds in km/h (default: both)")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when a quantity is outside its range")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser(
        "study", help="a sweep and seed ensemble over a scenario, on Dask", epilog=INTERRUPTS,
        description="Run every case of STUDY (a base scenario, axes of parameter values, an "
                    "ensemble of wind seeds; schema in orchestrator/line/study/spec.py) as an "
                    "ordinary run folder DIR/cases/<case>/, on a Dask LocalCluster of one "
                    "single-threaded worker per core or on --scheduler; skip cases already "
                    "complete (resume); write DIR/table.csv|parquet, DIR/aggregates.csv|parquet "
                    "and DIR/plots/. Exit 2 for an invalid study, 1 if a case failed, 130 on "
                    "Ctrl-C (finished cases are kept). Cost on a quiet 2-core machine: the "
                    "wind-only studies 3-10 min each, the pantograph-in-wind ones 2-4 min "
                    "(41 runs of ~5 s: 1 min 52 s measured, 81 runs); --quick variants under a "
                    "minute.")
    p.add_argument("study", metavar="STUDY", help="study file, e.g. studies/wind_speed.toml")
    p.add_argument("--out", metavar="DIR", help="study folder (default out/studies/<name>[-quick])")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--seeds", type=int, metavar="K", help="seeds per point (replaces the study's)")
    p.add_argument("--quick", action="store_true", help="the study's [quick] variant (CI)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="add a scenario value to the study's [set] (TOML syntax), repeatable, "
                        "e.g. --set instances.catenary.parameters.contact_aero_table="
                        "contact_wire_seed2018; not an axis's parameter; the cases' "
                        "digests include it (use another --out to keep both variants)")
    p.add_argument("--no-plots", dest="no_plots", action="store_true", help="table only")
    p.add_argument("--quiet", action="store_true", help="no progress bar or per-case lines")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser(
        "export-ssp", help="a scenario as an SSP 1.0 archive (for libcosim, ecos, ...)",
        description="Write SCENARIO as an SSP 1.0 archive: the FMUs under resources/, "
                    "SystemStructure.ssd (components, connectors, connections, parameter "
                    "bindings, start/stop and base step), one SSV parameter set per instance, "
                    "and OspSystemStructure.xml for libcosim. Exit 2 for bad input.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--out", metavar="FILE", required=True, help="archive to write, e.g. system.ssp")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario value (TOML syntax), repeatable")
    p.set_defaults(func=cmd_export_ssp)

    from .aero import add_parser as add_aero_parser   # ocsim aero (orchestrator/aero/)
    add_aero_parser(sub)
    for name, register in EXTRA_COMMANDS.items():
        register(sub)
    return parser


def _reported_in_failure(record: logging.LogRecord) -> bool:
    """Console filter: an FMU's error message is printed once, in the failure the command
    reports (instance, call, time and that message); ``--verbose`` shows every message."""
    return not (record.name.startswith("ocsim.fmu.") and record.levelno >= logging.ERROR)


#: further commands register themselves here: name -> function(subparsers)
EXTRA_COMMANDS: Dict[str, Callable] = {}


def main(argv: Optional[List[str]] = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:
        for handler in logging.getLogger().handlers:
            handler.addFilter(_reported_in_failure)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    from ocsim.line.build import BuildError
    from ocsim.cosim.errors import SimulationError

    try:
        return args.func(args)
    except UsageError as exc:
        print(f"ocsim {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BuildError as exc:
        print(f"ocsim {args.command}: build failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except RunFailed as exc:
        print(f"ocsim {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except Interrupted as exc:
        print(f"ocsim {args.command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:        # outside a run (a build, wind-check, a second Ctrl-C)
        print(f"ocsim {args.command}: interrupted by Ctrl-C", file=sys.stderr)
        return 130
    except SimulationError as exc:    # an FMU call failed outside a scenario run (wind-check)
        print(f"ocsim {args.command}: simulation failed: {exc}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
