"""One CFD case per (attack angle, wind speed): its folder, its record, and running it.

A case folder ``<out>/cases/<id>/`` (id ``a+010.0_u20`` for α = +10°, 20 m/s, or
``a+000.0_re100`` when the Reynolds number is given) is an ordinary OpenFOAM case (``Allrun``
re-runs it by hand) with ``case.json``, its record: the inputs, their digest, and the status

- ``ok`` — finished and settled (:func:`.coeffs.average`): the only status a table takes;
- ``not settled`` — finished its window but the averages fail the settle check (say why);
- ``diverged`` — the solver stopped on a floating-point error or non-finite coefficients;
- ``failed`` — meshing or the solver failed otherwise (the message);
- ``OpenFOAM missing`` — OpenFOAM or gmsh not installed (what to install);
- ``running`` — started and not finished (a killed case: re-running resumes it).

:func:`run_case` is what a Dask worker runs: it skips a case already ``ok`` with the same
inputs, resumes an unfinished one from its latest time folder (``startFrom latestTime``), and
continues a finished one when ``end_time`` was raised (the end time is not in the digest, so
a case that has not settled can be given a longer window). A folder holding a case of other
inputs is refused (:class:`CaseConflict`) rather than overwritten.

CPU time: ``cpu_time_s`` is the ``getrusage`` of the child processes (solver, mesh conversion,
mapping) of the runs that finished through :func:`run_case` (a killed run never adds its own);
``solver_cpu_s`` is the solver's own ``ExecutionTime`` summed over every run in its log,
killed ones included (:func:`.foam.solver_cpu_from_log`): the cost of the case's solution.

Cost cuts (``FlowSpec.outer_correctors`` with a larger ``max_courant``; ``start_from``) are
inputs: they enter the digest, except at the values that reproduce the cases recorded before
they existed (``foam.LATER_FIELDS``; no ``start_from``), so those cases keep their digest.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import time
from dataclasses import dataclass
from pathlib import Path

from . import foam
from .coeffs import average, read_force_coeffs
from .mesh import MeshSpec
from .profiles import Profile

__all__ = ["CaseSpec", "CaseConflict", "case_id", "run_case", "read_record", "CASE_FILE",
           "result_key", "settled_record",
           "AIR_NU", "STATUSES"]

CASE_FILE = "case.json"
#: [m²/s] kinematic viscosity of air at 15 °C, 1013 hPa (ISO 2533 standard atmosphere: 1.46e-5)
AIR_NU = 1.46e-5
STATUSES = ("ok", "not settled", "diverged", "failed", "OpenFOAM missing", "running")


class CaseConflict(RuntimeError):
    """The case folder holds a case made with other inputs."""


@dataclass(frozen=True)
class CaseSpec:
    """Everything one case needs (picklable: it travels to a Dask worker).

    alpha_deg : [deg] attack angle (catenary convention: positive when the wind blows upward)
    speed     : [m/s] wind speed, or None when ``flow.reynolds`` is given directly
    discard   : [D/U] start-up discarded before averaging (shorter when ``start_from``)
    min_periods : whole lift periods the average needs (twice that when irregular)
    drift_tol : [1] settle tolerance (:func:`.coeffs.average`)
    nice      : niceness of the solver process (0: none)
    start_from : a :class:`.start.StartFrom` (the initial fields mapped from another case's
                latest time), or None (the uniform inflow)
    stop_when_settled : end the case at the first field write after ``discard`` where
                :func:`.coeffs.stop_rule` holds (``flow.end_time`` is then the longest
                window); not an input of the result's identity, like the end time
    """

    profile: Profile
    mesh: MeshSpec
    flow: foam.FlowSpec
    alpha_deg: float
    speed: float | None
    discard: float = 30.0
    min_periods: int = 10
    drift_tol: float = 0.02
    nice: int = 0
    start_from: object = None
    stop_when_settled: bool = False

    @property
    def id(self) -> str:
        return case_id(self.alpha_deg, self.speed, self.flow.reynolds)

    def inputs(self) -> dict:
        """The inputs that define the case's result (not its end time or niceness)."""
        flow = {k: v for k, v in self.flow.as_dict().items() if k != "end_time"
                and not (k in foam.LATER_FIELDS and v == foam.LATER_FIELDS[k])}
        out = {"profile": self.profile.name, "profile_params": self.profile.params,
               "reference_m": self.profile.reference, "alpha_deg": self.alpha_deg,
               "speed_m_s": self.speed, "mesh": self.mesh.as_dict(), "flow": flow}
        if self.start_from is not None:   # absent when None: older records keep their digest
            out["start_from"] = self.start_from.identity()
        return out

    def digest(self) -> str:
        """16 hex digits of the inputs (numbers as floats: Re = 100 and 100.0 are one case)."""
        text = json.dumps(_as_floats(self.inputs()), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _as_floats(x):
    if isinstance(x, dict):
        return {k: _as_floats(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_as_floats(v) for v in x]
    if isinstance(x, int) and not isinstance(x, bool):
        return float(x)
    return x


def case_id(alpha_deg: float, speed: float | None, reynolds: float) -> str:
    """``a+010.0_u20`` (speed in m/s) or ``a+000.0_re100`` (Reynolds number given)."""
    tail = f"u{speed:g}" if speed is not None else f"re{reynolds:g}"
    return f"a{alpha_deg:+06.1f}_{tail}"


def result_key(inputs: dict) -> str:
    """What a case's result depends on: its inputs but its start (``start_from``: an initial
    condition, discarded with the start-up, so a marched case and a plain one at the same angle
    are one case), as canonical JSON."""
    inp = json.loads(json.dumps(inputs, default=float))
    inp.pop("start_from", None)
    return json.dumps(_as_floats(inp), sort_keys=True)


def settled_record(spec: CaseSpec, record: dict | None) -> dict | None:
    """``record`` (a case folder's) when it is a settled result of ``spec`` — the same inputs
    but perhaps another start, its window as long as ``spec`` asks (or stopped when settled,
    when ``spec`` stops so) — else None."""
    if not record or record.get("status") != "ok" or "inputs" not in record \
            or "average" not in record:
        return None
    if result_key(record["inputs"]) != result_key(spec.inputs()):
        return None
    if record.get("end_time", 0) >= spec.flow.end_time or (
            spec.stop_when_settled and record.get("stopped_when_settled")):
        return record
    return None


def read_record(case_dir: Path) -> dict | None:
    """The case's record, or None when it has none (or an unreadable one)."""
    try:
        return json.loads((Path(case_dir) / CASE_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _write_record(case_dir: Path, record: dict) -> None:
    tmp = case_dir / (CASE_FILE + ".tmp")
    tmp.write_text(json.dumps(record, indent=1, default=_json_default) + "\n", encoding="utf-8")
    tmp.replace(case_dir / CASE_FILE)


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)


def run_case(spec: CaseSpec, case_dir: Path) -> dict:
    """Run (or skip, or resume) one case in ``case_dir`` and return its record."""
    case_dir = Path(case_dir)
    case_dir.mkdir(parents=True, exist_ok=True)
    digest = spec.digest()
    old = read_record(case_dir)
    if settled_record(spec, old) is not None:        # settled already (from any start)
        return {**old, "skipped": True}
    if old is not None and old.get("digest") != digest:
        raise CaseConflict(f"case folder {case_dir} holds a case of other inputs (digest "
                           f"{old.get('digest')} ≠ {digest}); use another --out")
    record = {"id": spec.id, "digest": digest, "inputs": spec.inputs(),
              "end_time": spec.flow.end_time, "discard": spec.discard,
              "status": "running", "message": "",
              "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "cpu_time_s": (old or {}).get("cpu_time_s", 0.0)}
    if spec.start_from is not None:       # where its fields came from (the digest has the rest),
        # relative to this case's folder: a record may be kept in a repository, and an absolute
        # path would name one machine's folders
        record["start_from_dir"] = os.path.relpath(Path(spec.start_from.case).absolute(),
                                                   Path(case_dir).absolute())
    try:
        env = foam.require_tools()
    except foam.FoamMissing as exc:
        record.update(status="OpenFOAM missing", message=str(exc))
        _write_record(case_dir, record)
        return record
    _write_record(case_dir, record)
    t0, cpu0 = time.perf_counter(), _child_cpu()
    try:
        foam.write_case(case_dir, spec.flow, spec.mesh.span)
        record.update(_prepare(spec, case_dir, env, old))
        _write_record(case_dir, record)            # a run killed from here keeps its mesh's stats
        if spec.start_from is not None and foam.latest_time(case_dir) == 0.0:
            from .start import map_start_fields

            map_start_fields(spec, case_dir, env)      # a fresh case: its 0/ from the source
        rc = 0
        if spec.stop_when_settled:
            rc, stopped = _run_until_settled(spec, case_dir, env)
            if stopped is not None:
                record.update(end_time=stopped, stopped_when_settled=True)
        elif foam.latest_time(case_dir) < spec.flow.end_time * (1 - 1e-9):
            rc = foam.run_solver(case_dir, env, spec.nice)
    except Exception as exc:          # a mesh or conversion failure: recorded, the others go on
        record.update(status="failed", message=f"{type(exc).__name__}: {exc}"[:2000])
        _finish(record, case_dir, t0, cpu0)
        return record
    record.update(foam.courant_and_dt(case_dir))
    hist = read_force_coeffs(case_dir)
    log_tail = _log_tail(case_dir)
    if rc != 0:
        fpe = "Floating point exception" in log_tail or "sigFpe" in log_tail
        record.update(status="diverged" if fpe else "failed",
                      message=f"{foam.SOLVER} exit {rc}: " + log_tail[-600:])
        _finish(record, case_dir, t0, cpu0)
        return record
    avg = average(hist, spec.discard, spec.min_periods, spec.drift_tol)
    record["average"] = avg.as_dict()
    record["y_plus_max"] = _y_plus_max(case_dir, spec)
    if hist.time.size and not all(map(math.isfinite, (hist.cd[-1], hist.cl[-1]))):
        record.update(status="diverged", message="non-finite force coefficients")
    elif avg.settled:
        record.update(status="ok", message="")
    else:
        record.update(status="not settled", message=avg.reason)
    _finish(record, case_dir, t0, cpu0)
    return record


def _run_until_settled(spec: CaseSpec, case_dir: Path, env: dict) -> tuple[int, float | None]:
    """Run the solver to :func:`.coeffs.first_check`, then from one field write to the next
    (each a restart from the latest time folder), applying :func:`.coeffs.stop_rule` at each
    (the schedule :func:`.coeffs.stop_time` replays); (exit code, the
    time it stopped at, or None when it ran to ``flow.end_time`` or failed). The controlDict
    is left with the full end time, so a re-run without the early stop extends the case."""
    from dataclasses import replace

    from .coeffs import first_check, stop_rule

    flow, wi = spec.flow, spec.flow.write_interval
    end = flow.end_time
    first = first_check(spec.discard, spec.min_periods, wi)
    try:
        t = foam.latest_time(case_dir)
        while True:
            if t >= first * (1 - 1e-9):
                avg = average(read_force_coeffs(case_dir), spec.discard, spec.min_periods,
                              spec.drift_tol)
                if stop_rule(avg)[0]:
                    return 0, t
            if t >= end * (1 - 1e-9):
                return 0, None
            nxt = min(end, max(first, (math.floor(t / wi + 1e-9) + 1) * wi))
            foam.write_control_dict(case_dir, replace(flow, end_time=nxt), spec.mesh.span)
            rc = foam.run_solver(case_dir, env, spec.nice)
            if rc != 0:
                return rc, None
            t_new = foam.latest_time(case_dir)
            if t_new <= t:
                raise RuntimeError(f"{foam.SOLVER} ran to {nxt:g} D/U but wrote no time "
                                   f"folder after {t:g}")
            t = t_new
    finally:
        foam.write_control_dict(case_dir, flow, spec.mesh.span)


def _prepare(spec: CaseSpec, case_dir: Path, env: dict, old: dict | None) -> dict:
    """Mesh and convert once (a resumed case keeps its mesh); the mesh statistics.

    A case with fields after 0 keeps its mesh even when its record has no statistics (a run
    killed before it wrote them): meshing it again under those fields would be wrong the moment
    the mesh came out different."""
    from .mesh import write_mesh

    owner = case_dir / "constant" / "polyMesh" / "owner"
    if owner.is_file() and old and old.get("mesh_stats"):
        return {"mesh_stats": old["mesh_stats"], "openfoam": old.get("openfoam")}
    if owner.is_file() and foam.latest_time(case_dir) > 0.0:
        return {"mesh_stats": {"cells": foam.mesh_cells(case_dir)},
                "openfoam": (old or {}).get("openfoam") or foam.foam_version(env)}
    msh = case_dir / "mesh.msh"
    stats = write_mesh(spec.profile, spec.mesh, spec.alpha_deg, msh)
    foam.convert_mesh(case_dir, msh, env)
    msh.unlink()
    return {"mesh_stats": stats, "openfoam": foam.foam_version(env)}


def _finish(record, case_dir, t0, cpu0):
    record["wall_time_s"] = round(time.perf_counter() - t0, 2)
    record["solver_cpu_s"] = foam.solver_cpu_from_log(case_dir)
    record["cpu_time_s"] = round(record.get("cpu_time_s", 0.0) + _child_cpu() - cpu0, 2)
    _write_record(case_dir, record)


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _log_tail(case_dir: Path) -> str:
    log = case_dir / f"log.{foam.SOLVER}"
    if not log.is_file():
        return ""
    with open(log, "rb") as fh:
        fh.seek(0, 2)
        fh.seek(max(0, fh.tell() - 4000))
        return fh.read().decode(errors="replace")


def _y_plus_max(case_dir: Path, spec: CaseSpec) -> float | None:
    """The largest first-cell y⁺ at the last write: (first_layer / 2) √|τ_w|max / ν, |τ_w|max
    bounded from the componentwise extremes ``wallShearStress`` writes (an upper estimate)."""
    root = case_dir / "postProcessing" / "wallShearStress"
    files = sorted(root.glob("*/wallShearStress*.dat"), key=lambda p: _as_float(p.parent.name))
    if not files:
        return None
    last = [ln for ln in files[-1].read_text(errors="replace").splitlines()
            if ln.strip() and not ln.startswith("#")]
    if not last:
        return None
    vecs = [v.split() for v in last[-1].replace(")", "(").split("(") if v.strip()
            and len(v.split()) == 3]
    if len(vecs) < 2:
        return None
    tau = math.sqrt(sum(max(abs(float(a)), abs(float(b))) ** 2 for a, b in zip(*vecs[-2:])))
    return round(0.5 * spec.mesh.first_layer * math.sqrt(tau) * spec.flow.reynolds, 4)


def _as_float(s):
    try:
        return float(s)
    except ValueError:
        return -1.0
