"""``ocsim aero``: the sub-parser (:func:`add_parser`, registered by ``cli.py``) and the command.

It plans one case per (angle, speed) (:mod:`.case`), runs those not yet settled — in this
process when ``--workers 1``, else on a Dask LocalCluster of one single-threaded worker per core
or on ``--scheduler``, as ``ocsim study`` does — with a line per finished case, then writes one
table per speed with its provenance, plot and Den Hartog factor (:mod:`.table`).
"""
from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

__all__ = ["add_parser", "cmd_aero", "parse_angles"]

COST = ("Cost (CPU time measured on the project's loaded 2-core machine): the Re = 100 "
        "validation cylinder 67 core-s (4.4 k cells, --validation cylinder-re100-ci) to 177 "
        "core-s (8.8 k cells); the grooved contact wire (k-ω SST, 80 D/U, Courant 0.9) about "
        "3.8 µs per cell and time step: 15.7 k steps on the 12 k-cell coarse mesh, 707 core-s "
        "(12 core-min per (angle, speed), measured), the 23 k medium mesh 2 277 core-s (38 "
        "core-min, measured over two runs, 3 D/U of it computed twice at a resume), the 46 k fine "
        "mesh (36 k steps) 6 097 core-s (102 core-min, measured); the Re = 1e4 cylinder "
        "(--validation cylinder-re1e4, 23 k cells, 100 D/U) 2 618 core-s. Cost cuts measured on the coarse "
        "mesh against that plain run: --max-courant 3 --outer-correctors 3 573 core-s and "
        "--max-courant 6 --outer-correctors 4 417 core-s, but C_D -1.5 % and -2.4 % (not "
        "recommended); --start-from the medium-mesh case at the same angle (interpolated) with "
        "--discard 10 --end-time 60 518 core-s, C_D +0.2 %, C_L +0.0005; --discard 10 "
        "--min-periods 6 --stop-when-settled replayed on the fine run: stops at 40 D/U (half "
        "the cost), C_D -0.01 %, C_L -0.0035, but on the 10 m/s medium run it never stops; "
        "recommended: --discard 20 --min-periods 6 --stop-when-settled (38 % saved, C_D "
        "within 0.22 %, on both contact-wire runs replayed; the slower-starting cylinder is "
        "not stopped); --march (each angle from its settled neighbour, --march-discard 10): "
        "alpha = 2.5 deg from the alpha = 0 case on the medium wake with 0.010 D wall cells (29 k "
        "cells, about 60 core-s per D/U) stopped at 45 D/U in 2 713 core-s, against 3 618 core-s "
        "(60 D/U) for alpha = 0 from the uniform inflow (docs/journal/2026-12-25-aero-march.md; "
        "docs/journal/2026-12-24-aero-cfd-groundwork.md, "
        "docs/journal/2026-12-25-aero-cost-cuts.md, docs/journal/2026-12-25-aero-fine-level.md). "
        "The cases are independent: N workers divide the wall time by N. Cases are resumable: "
        "re-running the same command continues the unfinished ones and skips the settled.")


def parse_angles(tokens) -> list:
    """[deg] the angles of ``--angles``: numbers and ``START:STOP:STEP`` ranges (STOP included)."""
    out = []
    for tok in tokens:
        parts = str(tok).split(":")
        try:
            if len(parts) == 1:
                vals = [float(parts[0])]
            elif len(parts) == 3:
                a, b, s = map(float, parts)
                if s <= 0 or b < a:
                    raise ValueError
                n = int(round((b - a) / s))
                vals = [a + k * s for k in range(n + 1)]
            else:
                raise ValueError
        except ValueError:
            raise ValueError(f"`--angles` item {tok!r} must be a number or START:STOP:STEP in "
                             "deg with STEP > 0 and STOP ≥ START") from None
        for v in vals:
            if not -90.0 <= v <= 90.0:
                raise ValueError(f"`--angles` value {v:g} deg must be in [-90, 90]")
            out.append(round(v, 6))
    return sorted(set(out))


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``aero`` to the ``ocsim`` sub-parsers."""
    from . import foam
    from .case import AIR_NU
    from .profiles import PROFILES

    p = sub.add_parser(
        "aero", help="C_D, C_L, C_M of a wire cross-section by 2D CFD (OpenFOAM + gmsh)",
        description="Compute the aerodynamic coefficients of a wire cross-section against the "
                    "attack angle by 2D incompressible URANS (OpenFOAM pimpleFoam, k-ω SST with or "
                    "without transition, or laminar) on gmsh meshes, one resumable case folder per (angle, speed) in "
                    "DIR/cases/, and write DIR/<profile>_u<speed>.csv (the catenary's table "
                    "format with its provenance), its plot and the Den Hartog factor. Needs "
                    "OpenFOAM (`apt-get install openfoam`) and gmsh (`pip install gmsh`). Exit "
                    "2 for bad input or missing tools, 1 when a case did not settle or failed "
                    "(the table then holds the others). " + COST)
    # a token like -30:30:2.5 is an angle range, not an option: Python ≤ 3.12's argparse takes
    # only plain negative numbers for values (3.13 takes any "-digit…", this pattern)
    import re

    p._negative_number_matcher = re.compile(r"^-\.?\d")
    p.add_argument("--profile", choices=PROFILES, default="contact_ac120",
                   help="cross-section (default %(default)s; sources in orchestrator/aero/profiles.py)")
    p.add_argument("--angles", nargs="+", default=["0"], metavar="DEG",
                   help="attack angles [deg], numbers or START:STOP:STEP, positive when the "
                        "wind blows upward (default 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--speeds", nargs="+", type=float, metavar="M_S",
                   help="wind speeds [m/s] (default 20; Re = U D / nu)")
    g.add_argument("--reynolds", nargs="+", type=float, metavar="RE",
                   help="Reynolds numbers U D / nu [1] instead of speeds (validation)")
    p.add_argument("--nu", type=float, default=AIR_NU,
                   help="kinematic viscosity of air [m²/s] (default %(default)g, ISO 2533 at 15 °C)")
    p.add_argument("--turbulence", choices=list(foam.TURBULENCE_MODELS), default="kOmegaSST",
                   help="URANS model or laminar (default %(default)s); kOmegaSSTLM: k-omega SST "
                        "with the Langtry-Menter gamma-Re_theta transition model (inflow "
                        "Re_theta from --intensity; wants first-cell y+ <= 1)")
    p.add_argument("--intensity", type=float, default=0.01,
                   help="inflow turbulence intensity [1] (default %(default)g)")
    p.add_argument("--mesh-level", choices=["coarse", "medium", "fine"], default="medium",
                   help="cell sizes ×1.4 / ×1 / ×0.7 of the medium mesh (default %(default)s)")
    p.add_argument("--wall-size", type=float, help="cell size along the section [D] (default 0.02 × level)")
    p.add_argument("--first-layer", type=float, help="first boundary-layer cell [D] (default 5e-4)")
    p.add_argument("--bl-thickness", type=float, help="boundary-layer thickness [D] (default 0.015)")
    p.add_argument("--end-time", type=float, default=80.0,
                   help="simulated time [D/U] (default %(default)g; raise it to extend unsettled cases)")
    p.add_argument("--discard", type=float, default=30.0,
                   help="start-up discarded before averaging [D/U] (default %(default)g)")
    p.add_argument("--min-periods", type=int, default=10,
                   help="whole lift periods averaged at least [1] (twice when irregular; default %(default)s)")
    p.add_argument("--max-courant", type=float, default=0.9,
                   help="Courant number limit of the adjustable time step [1] (default %(default)g)")
    p.add_argument("--outer-correctors", type=int, default=1, metavar="N",
                   help="PIMPLE outer iterations per time step [1] (default %(default)s: the plain "
                        "step at Courant 0.9); with N > 1 raise --max-courant: the cost cut of "
                        "a longer step (momentum relaxed 0.9 but in the last iteration; "
                        "orchestrator/aero/foam.py pimple_dict)")
    p.add_argument("--start-from", metavar="DIR",
                   help="start each case from the latest fields of a case in DIR (an ocsim "
                        "aero output folder or one case folder) of the same profile: the same "
                        "angle at another speed on the same mesh (copied), else the nearest "
                        "angle or another mesh level (interpolated); use with a shorter "
                        "--discard (orchestrator/aero/start.py)")
    p.add_argument("--march", nargs="*", type=float, metavar="SEED_DEG",
                   help="march the angles outward from the seed angles (default: the angle "
                        "nearest 0): each other angle starts from the latest fields of its "
                        "settled neighbour toward the nearest seed (interpolated, as "
                        "--start-from), once that neighbour has settled, and discards "
                        "--march-discard instead of --discard; the other speeds start from the "
                        "same angle at the first speed (copied); a case whose neighbour did not "
                        "settle is not run (orchestrator/aero/march.py)")
    p.add_argument("--march-discard", type=float, default=10.0,
                   help="start-up discarded by a marched case [D/U] (default %(default)g)")
    p.add_argument("--stop-when-settled", action="store_true",
                   help="end each case at the first field write (every 5 D/U) after --discard "
                        "where it is settled and its standard errors and drift are within the "
                        "early-stop rule (orchestrator/aero/coeffs.py STOP_RULE), --end-time "
                        "then being the longest window; a re-run without it extends the case")
    p.add_argument("--wear-fraction", type=float, default=0.2,
                   help="worn profile: flat wear as a fraction of the height [1] (default %(default)g)")
    p.add_argument("--ice-thickness", type=float, default=3e-3,
                   help="iced profile: crescent thickness [m] (default %(default)g)")
    p.add_argument("--out", metavar="DIR", help="output folder (default out/aero/<profile>)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. "
                   "tcp://host:8786 (default: a LocalCluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster workers [1] (default one per core; 1 runs the cases in "
                        "this process, one after the other)")
    p.add_argument("--nice", type=int, default=0, help="niceness of the solver processes "
                   "[0-19] (default %(default)s); with Linux's autogroup scheduling it ranks "
                   "them only against processes of the same session: against work started "
                   "in another terminal or with setsid, set the group's niceness "
                   "(/proc/PID/autogroup)")
    p.add_argument("--quiet", action="store_true", help="no per-case lines")
    p.add_argument("--tables-only", action="store_true",
                   help="run nothing: write the tables of the cases asked for from the settled "
                        "records in --out (a sweep in progress, or one kept as its records)")
    p.add_argument("--validation", choices=["cylinder-re100", "cylinder-re100-ci", "cylinder-re1e4",
                                            "signs"],
                   help="run a validation preset instead (orchestrator/aero/validation.py): "
                        "its case, its figure DIR/<name>.png and the comparison with the "
                        "literature; the other options are ignored but --out and --nice")
    p.set_defaults(func=cmd_aero)
    return p


def _specs(args):
    """The case specs of ``args`` (ValueError for bad input)."""
    from . import foam
    from .case import CaseSpec
    from .mesh import MESH_LEVELS, MeshSpec, check_mesh_spec
    from .profiles import make_profile

    profile = make_profile(args.profile, wear_fraction=args.wear_fraction,
                           ice_thickness=args.ice_thickness)
    base = MeshSpec().scaled(MESH_LEVELS[args.mesh_level])
    over = {k: v for k, v in (("wall_size", args.wall_size), ("first_layer", args.first_layer),
                              ("bl_thickness", args.bl_thickness)) if v is not None}
    mesh = check_mesh_spec(MeshSpec(**{**base.as_dict(), **over}), profile)
    for var, val, lo in (("--end-time", args.end_time, 0.0), ("--discard", args.discard, 0.0),
                         ("--nu", args.nu, 0.0), ("--max-courant", args.max_courant, 0.0)):
        if not val > lo:
            raise ValueError(f"`{var}` = {val:g} must be > {lo:g}")
    if args.discard >= args.end_time:
        raise ValueError(f"`--discard` = {args.discard:g} D/U must be below `--end-time` = "
                         f"{args.end_time:g} D/U")
    if not 0.0 <= args.intensity < 0.5:
        raise ValueError(f"`--intensity` = {args.intensity:g} must be in [0, 0.5)")
    if args.outer_correctors < 1:
        raise ValueError(f"`--outer-correctors` = {args.outer_correctors} must be ≥ 1")
    if not 0 <= args.nice <= 19:
        raise ValueError(f"`--nice` = {args.nice} must be in 0..19")
    angles = parse_angles(args.angles)
    march = getattr(args, "march", None)
    if march is not None and getattr(args, "start_from", None):
        raise ValueError("`--march` and `--start-from` exclude each other (a marched case "
                         "starts from its neighbour in --out)")
    if march is not None and not 0.0 < args.march_discard < args.end_time:
        raise ValueError(f"`--march-discard` = {args.march_discard:g} D/U must be > 0 and below "
                         f"`--end-time` = {args.end_time:g} D/U")
    if args.reynolds:
        points = [(None, re) for re in args.reynolds]
    else:
        points = [(u, u * profile.reference / args.nu) for u in (args.speeds or [20.0])]
    specs = []
    for speed, re in points:
        if not re > 0:
            raise ValueError(f"the Reynolds number {re:g} must be > 0 (`--speeds`/`--reynolds`)")
        flow = foam.FlowSpec(reynolds=re, turbulence=args.turbulence, intensity=args.intensity,
                             end_time=args.end_time, max_courant=args.max_courant,
                             outer_correctors=args.outer_correctors)
        for a in angles:
            spec = CaseSpec(profile, mesh, flow, a, speed, discard=args.discard,
                            min_periods=args.min_periods, nice=args.nice,
                            stop_when_settled=args.stop_when_settled)
            if getattr(args, "start_from", None):
                from dataclasses import replace

                from .start import find_start

                spec = replace(spec, start_from=find_start(args.start_from, profile, mesh, a,
                                                           speed, spec.digest()))
            specs.append(spec)
    if march is not None:
        from .march import march_plan

        return profile, specs, march_plan(specs, march)
    return profile, specs, {}


def cmd_aero(args) -> int:
    from ..commands import UsageError
    from . import foam
    from .case import CaseConflict
    from .mesh import MeshError
    from .profiles import ProfileError

    if args.validation:
        return _validation(args)
    try:
        profile, specs, sources = _specs(args)
    except (ValueError, ProfileError, MeshError) as exc:
        raise UsageError(str(exc)) from None
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"`--workers` = {args.workers} must be ≥ 1")
    if args.workers is not None and args.scheduler:
        raise UsageError("`--workers` and `--scheduler` exclude each other (the cluster at "
                         "`--scheduler` has its own workers)")
    try:
        env = foam.require_tools()
    except foam.FoamMissing as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out) if args.out else Path("out") / "aero" / profile.name
    command = "ocsim aero " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 1 and sys.argv[1] == "aero" else "ocsim aero (called from Python)"
    if args.tables_only:
        return _tables_only(out, profile, specs, command.replace(" --tables-only", ""), env)
    print(f"ocsim aero: {profile.name}, {len(specs)} cases in {out}/cases", file=sys.stderr)
    try:
        specs, records = run_all(specs, out, scheduler=args.scheduler, workers=args.workers,
                                 quiet=args.quiet, sources=sources,
                                 march_discard=args.march_discard if sources else None)
    except CaseConflict as exc:
        raise UsageError(str(exc)) from None
    from .report import write_tables

    tables = write_tables(out, profile, specs, records, command, env)
    for path in tables:
        print(f"wrote {path}", file=sys.stderr)
    return 0 if all(r.get("status") == "ok" for r in records) else 1


def _tables_only(out: Path, profile, specs, command: str, env: dict) -> int:
    """``--tables-only``: the tables of ``specs`` from the settled records in ``out`` (each
    missing or unsettled case named as not run); 0 when every case asked for is settled."""
    from .case import read_record, settled_record
    from .march import not_run_record
    from .report import write_tables

    records = []
    for s in specs:
        rec = read_record(Path(out) / "cases" / s.id)
        done = settled_record(s, rec)
        records.append(done if done is not None else not_run_record(
            s, f"no settled record in its folder ({(rec or {}).get('status', 'no record')})"))
    n = sum(r.get("status") == "ok" for r in records)
    print(f"ocsim aero --tables-only: {n} of {len(specs)} cases settled in {out}/cases",
          file=sys.stderr)
    for path in write_tables(out, profile, specs, records, command, env):
        print(f"wrote {path}", file=sys.stderr)
    return 0 if n == len(specs) else 1


def _validation(args) -> int:
    from ..commands import UsageError
    from . import foam
    from .validation import run_validation

    try:
        foam.require_tools()
    except foam.FoamMissing as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out) if args.out else Path("out") / "aero" / "validation"
    from .case import CaseConflict

    try:
        rec = run_validation(args.validation, out, nice=args.nice)
    except CaseConflict as exc:
        raise UsageError(str(exc)) from None
    av = rec.get("average") or {}
    print(f"{args.validation}: {rec['status']}{' — ' + rec['message'] if rec.get('message') else ''}"
          f"; {(rec.get('mesh_stats') or {}).get('cells')} cells, {rec.get('cpu_time_s', 0):.0f} core-s")
    for key in ("cd", "cl", "cm", "strouhal"):
        if av.get(key) is None:
            continue
        lit = rec["literature"].get(key)
        se = av.get("se_" + key)
        cmp_ = (f"   literature {lit[0]:g}-{lit[1]:g}: {'within' if rec['within'][key] else 'OUTSIDE'}"
                if lit else "")
        print(f"  {key:9s} {av[key]:+.4f}" + (f" ± {se:.1g}" if se else "") + cmp_)
    print(f"figure: {out / (args.validation + '.png')}")
    return 0 if rec["status"] == "ok" and all(rec["within"].values()) else 1


def run_all(specs, out: Path, scheduler=None, workers=None, quiet=False, sources=None,
            march_discard=None):
    """Run every case (skipping the settled ones), one line per finished case. ``sources``
    ({case id: the id of the case it starts from}, :func:`.march.march_plan`) holds a case back
    until its source has finished, then starts it from the source's latest fields with
    ``march_discard`` [D/U] (None: the spec's own discard; not run when the source did not
    settle; plain when the source's folder keeps no fields, :func:`.march.start_after`); a
    held-back case settled already is skipped at once. The specs as run and their records, in
    the order of ``specs``."""
    from .case import read_record, run_case, settled_record
    from .march import not_run_record, start_after

    sources = sources or {}
    total, t0 = len(specs), time.perf_counter()
    records: dict = {}
    run_specs = {s.id: s for s in specs}
    waiting = {s.id: s for s in specs if sources.get(s.id)}
    settled = {}                      # held-back cases settled already: they need not wait
    for sid, s in list(waiting.items()):
        rec = settled_record(s, read_record(Path(out) / "cases" / sid))
        if rec is not None:
            settled[sid] = {**rec, "skipped": True}
            del waiting[sid]

    def line(rec):
        if quiet:
            return
        done = len(records)
        el = time.perf_counter() - t0
        eta = el / done * (total - done)
        av = rec.get("average") or {}
        co = (f"; C_D {av['cd']:.4g} ± {av['se_cd'] or 0:.2g}, C_L {av['cl']:+.4g}, "
              f"St {av['strouhal'] or float('nan'):.3g}, {av['periods']} periods"
              if av.get("cd") is not None else "")
        how = "skipped (settled already)" if rec.get("skipped") else \
            "not run" if rec.get("status") == "not run" else \
            f"in {rec.get('wall_time_s', 0):.0f} s ({rec.get('cpu_time_s', 0):.0f} core-s)"
        msg = f" — {rec['message'][:200]}" if rec.get("message") and rec["status"] != "ok" else ""
        print(f"[{done}/{total}] case {rec['id']} {rec['status']} {how}{co}{msg}; elapsed "
              f"{el / 60:.1f} min, ETA {eta / 60:.1f} min", file=sys.stderr, flush=True)

    def finished(case_id, rec):
        """Record a finished case; the waiting cases it releases, their starts resolved."""
        records[case_id] = rec
        line(rec)
        released = []
        for sid in [k for k, v in waiting.items() if sources[k] == case_id]:
            s = waiting.pop(sid)
            ready = start_after(s, rec, Path(out) / "cases" / case_id, march_discard)
            if isinstance(ready, dict):          # the source did not settle: not run
                released += finished(sid, not_run_record(s, ready["message"]))
                continue
            if ready.start_from is None and not quiet:
                print(f"case {sid} starts from the uniform inflow (discard {ready.discard:g} "
                      f"D/U): its start case {case_id} settled, but its folder keeps no fields",
                      file=sys.stderr, flush=True)
            run_specs[sid] = ready
            released.append(ready)
        return released

    def first_released():
        """The cases the settled held-back ones release (each finished as skipped)."""
        out_ = []
        for sid, rec in settled.items():
            out_ += finished(sid, rec)
        return out_

    def case_dir(s):
        return Path(out) / "cases" / s.id

    if workers == 1 and not scheduler:
        queue = [s for s in specs if s.id not in waiting and s.id not in settled]
        queue += first_released()
        while queue:
            s = queue.pop(0)
            queue += finished(s.id, run_case(s, case_dir(s)))
        return [run_specs[s.id] for s in specs], [records[s.id] for s in specs]
    from distributed import as_completed

    from ..line.study.execute import connect

    from ..commands import UsageError
    from ..line.study.spec import StudyError

    try:
        client, cluster = connect(scheduler, workers)
    except StudyError as exc:        # --scheduler does not answer
        raise UsageError(str(exc)) from None
    try:
        def submit(s):
            fut = client.submit(run_case, s, case_dir(s), pure=False,
                                key=f"aero-{s.id}-{s.digest()}")
            futures[fut] = s
            return fut

        futures: dict = {}
        first = [s for s in specs if s.id not in waiting and s.id not in settled]
        first += first_released()
        pending = as_completed([submit(s) for s in first])
        for fut in pending:
            s = futures[fut]
            try:
                rec = fut.result()
            except Exception as exc:      # a worker error outside run_case's own handling
                rec = {"id": s.id, "status": "failed", "inputs": s.inputs(),
                       "message": f"{type(exc).__name__}: {exc}"}
            for nxt in finished(s.id, rec):
                pending.add(submit(nxt))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return [run_specs[s.id] for s in specs], [records[s.id] for s in specs]
