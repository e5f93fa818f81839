"""The tables of an ``ocsim aero`` run: one per speed (or Reynolds number) with the provenance
header the issue asks for, its plot, and C_D(0°) against the speed.

The header states: the profile and its source and confidence, the command, the OpenFOAM and
gmsh versions, the mesh (cells, first layer and the largest first-cell y⁺ measured), the domain
and its blockage, the time step and Courant number, the averaging window in shedding periods,
the Reynolds number, the convergence check and the cases left out (not settled, diverged,
failed) — nothing is written into a table from a case that did not settle.
"""
from __future__ import annotations

from pathlib import Path

from .table import plot_table, read_table, table_rows, write_cd_speed, write_table

__all__ = ["write_tables", "provenance"]

SIGNS = ("Convention: alpha = attack angle of the relative wind in the section plane, deg, "
         "positive when it blows upward; wind toward +y' (the catenary mirrors it for wind "
         "toward -y'); C_D along the wind, C_L along the wind turned +90 deg (seed eq. 15), "
         "C_M about the wire axis t = y' x z through the area centroid (per 1/2 rho U^2 D^2; "
         "unused by the catenary); coefficients per 1/2 rho U^2 D")


def _span(values):
    vals = [v for v in values if v is not None]
    if not vals:
        return "n/a"
    lo, hi = min(vals), max(vals)
    fmt = (lambda v: f"{int(v)}") if all(isinstance(v, int) for v in vals) else \
        (lambda v: f"{v:.3g}")
    return fmt(lo) if abs(hi - lo) <= 1e-12 * max(1.0, abs(hi)) else f"{fmt(lo)}-{fmt(hi)}"


def provenance(profile, spec, records, command, versions, earlier: int = 0) -> list:
    """The header lines (without '#') of one table (``spec``: any of its cases; ``earlier``:
    how many of ``records`` earlier runs into the same folder computed)."""
    m, f = spec.mesh, spec.flow
    ok = [r for r in records if r.get("status") == "ok"]
    cells = [r.get("mesh_stats", {}).get("cells") for r in records if r.get("mesh_stats")]
    yplus = [r.get("y_plus_max") for r in ok]
    avg = [r["average"] for r in ok]
    speed = f"{spec.speed:g} m/s, " if spec.speed is not None else ""
    model = "laminar" if f.turbulence == "laminar" else \
        (f"{f.turbulence} URANS, inflow intensity {f.intensity:g}, nu_t/nu {f.viscosity_ratio:g}")
    if f.turbulence == "kOmegaSSTLM":
        from .foam import transition_onset_re_theta

        model += (f" (Langtry-Menter gamma-Re_theta transition, inflow Re_theta "
                  f"{transition_onset_re_theta(f.intensity):.1f}, gamma 1)")
    return [
        f"Aerodynamic coefficients of {profile.name} against the attack angle, by 2D CFD "
        "(ocsim aero)",
        f"Profile: {profile.source}. Confidence: {profile.confidence}. Parameters: "
        f"{profile.params}. Reference length D = {profile.reference * 1e3:g} mm, area "
        f"{profile.area * 1e6:.4g} mm2",
        f"Command: {command}" + (
            f" (and {earlier} settled cases of earlier runs into this folder with the same "
            "profile, mesh and flow: their records in cases/<id>/case.json)" if earlier else ""),
        f"Solver: OpenFOAM {versions.get('openfoam')} pimpleFoam, {model}; gmsh "
        f"{versions.get('gmsh')}",
        f"Flow: {speed}Re = U D / nu = {f.reynolds:.4g}",
        f"Mesh: {_span(cells)} cells (2D, one cell thick), wall cell {m.wall_size:g} D, first "
        f"layer {m.first_layer:g} D (growth {m.growth:g}, boundary layer {m.bl_thickness:g} D), "
        f"largest first-cell y+ {_span(yplus)} (from the wall shear stress)",
        f"Domain: {m.upstream:g} D upstream, {m.downstream:g} D downstream, +-{m.half_height:g} "
        f"D sideways (slip), blockage D/(2 x {m.half_height:g} D) = {0.5 / m.half_height:.2%}",
        f"Time step: adjustable, Courant <= {f.max_courant:g} (last max {_span([r.get('courant_max') for r in ok])}), "
        f"dt {_span([r.get('dt') for r in ok])} D/U, {_span([r.get('steps') for r in ok])} steps, "
        f"end time {_end_times(f, ok)} D/U; {_pimple(f)}",
        _start(spec, records),
        f"Averaging: whole lift periods after {_discards(spec, ok)} D/U: {_span([a['periods'] for a in avg])} "
        f"periods over {_span([a['window'][1] - a['window'][0] for a in avg])} D/U (0 periods: a "
        f"steady flow, the window's second half); Strouhal {_span([a['strouhal'] for a in avg])}; "
        "se_* = standard error of the per-period means",
        f"Convergence check: >= {spec.min_periods} whole periods (x2 when irregular), drift "
        f"between the halves of the window <= {spec.drift_tol:g} x max(|C_D|, 0.1); mesh and "
        "time-step sensitivity: see docs/journal (not part of this check)",
        f"Cases: {len(ok)} of {len(records)} settled",
        SIGNS,
    ] + ([] if _mirror_symmetric(profile) else [
        "WARNING: this section is not symmetric about its vertical plane: the catenary's mirror "
        "for wind toward -y' does not hold for it (a table per wind side would be needed)"])


def _end_times(flow, ok) -> str:
    """The window's end: the end time, or the span of the early stops (--stop-when-settled)."""
    early = [r.get("end_time") for r in ok if r.get("stopped_when_settled")]
    if not early:
        return f"{flow.end_time:g}"
    return (f"{_span(early)} ({len(early)} of {len(ok)} cases stopped when settled by the "
            f"early-stop rule, orchestrator/aero/coeffs.py STOP_RULE; the longest window "
            f"{flow.end_time:g})")


def _pimple(flow) -> str:
    """The PIMPLE setting of the header (foam.pimple_dict)."""
    from .foam import MOMENTUM_RELAXATION

    n = flow.outer_correctors
    if n == 1:
        return "PIMPLE 1 outer iteration, 2 pressure correctors per step (the plain run)"
    return (f"PIMPLE {n} outer iterations per step (a cost cut), 2 pressure correctors each, "
            f"momentum relaxed {MOMENTUM_RELAXATION:g} but in the last iteration")


def _discards(spec, records) -> str:
    """The start-up discarded: the spec's, or the span of the cases' own (a marched case
    discards less than its seed)."""
    return _span([r.get("discard", spec.discard) for r in records] or [spec.discard])


def _start(spec, records) -> str:
    """The header line on the cases' initial fields."""
    src = [r.get("inputs", {}).get("start_from") for r in records]
    if not any(src):
        return "Initial fields: uniform inflow (no --start-from)"
    same = sum(1 for s in src if s and s.get("same_mesh"))
    return (f"Initial fields: {sum(1 for s in src if s)} of {len(src)} cases started from another "
            f"case's latest fields (--start-from or --march; {same} on the same mesh, "
            f"copied, the others interpolated from another angle or mesh level), start-up "
            f"discarded {_discards(spec, records)} D/U")


def _mirror_symmetric(profile, tol=1e-6) -> bool:
    """The section equals its mirror image y' -> -y' (to ``tol`` × its width)."""
    import numpy as np

    p = profile.polygon()
    m = p * np.array([-1.0, 1.0])
    d = np.min(np.linalg.norm(m[:, None, :] - p[None, :, :], axis=2), axis=1)
    return bool(d.max() <= tol * profile.extent[0] + 1e-12) or _dense_check(profile, tol)


def _dense_check(profile, tol) -> bool:
    """Mirror check against the boundary's segments (vertices need not mirror onto vertices)."""
    import numpy as np

    p = profile.polygon()
    a, b = p, np.roll(p, -1, axis=0)
    m = p * np.array([-1.0, 1.0])
    ab = b - a
    t = np.clip(np.einsum("ijk,jk->ij", m[:, None, :] - a[None], ab) / np.einsum("jk,jk->j", ab, ab),
                0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(near - m[:, None, :], axis=2).min(axis=1)
    return bool(d.max() <= max(tol * profile.extent[0], 1e-9))


def _round_rows(profile, rows: list) -> tuple:
    """A round section computed at 0° alone: its row written at −90, 0 and +90° (the
    coefficients of a circle do not depend on the angle; C_L and C_M are 0 by its symmetry,
    the computed ones, the averaging's error, named in the header). (rows, header lines)."""
    if not getattr(profile, "round_section", False) or [r[0] for r in rows] != [0.0]:
        return rows, []
    a, cd, cl, cm, se_cd, se_cl, se_cm, st, periods = rows[0]
    note = [f"Round section: computed at 0 deg only and written at -90, 0, +90 deg (a circle's "
            f"coefficients do not depend on the angle); C_L and C_M set to 0 by its symmetry "
            f"(computed C_L {cl:+.4g} +- {se_cl or 0:.2g}, C_M {cm:+.4g})"]
    return [[x, cd, 0.0, 0.0, se_cd, se_cl, se_cm, st, periods] for x in (-90.0, 0.0, 90.0)], note


def _table_key(inputs: dict, across_speeds: bool = False) -> str:
    """What the cases of one table share: the result's inputs (:func:`.case.result_key`: not
    the start, so a marched case belongs to its seed's table) but the angle;
    ``across_speeds``: but the speed as well (C_D(0°)(U))."""
    import json

    from .case import result_key

    inp = json.loads(result_key(inputs))
    inp.pop("alpha_deg", None)
    if across_speeds:
        inp.pop("speed_m_s", None)
        inp.get("flow", {}).pop("reynolds", None)
    return json.dumps(inp, sort_keys=True)


def _earlier_records(out: Path, ids: set) -> list:
    """The settled cases under ``out/cases`` that this run did not plan (earlier runs into the
    same folder: a sweep computed piece by piece)."""
    from .case import read_record

    recs = [read_record(d) for d in sorted((Path(out) / "cases").glob("*"))]
    return [r for r in recs if r and r.get("id") not in ids and r.get("status") == "ok"
            and "inputs" in r and "average" in r]


def write_tables(out: Path, profile, specs, records, command: str, env: dict) -> list:
    """Write the tables, plots and C_D(0°)(U) of the run; the paths written. A table holds the
    run's settled cases and those of earlier runs into ``out`` with the same profile, mesh and
    flow (so a sweep may be computed in pieces, and re-running a few angles does not shrink
    it)."""
    import gmsh

    from . import foam

    versions = {"openfoam": foam.foam_version(env), "gmsh": gmsh.__version__}
    groups: dict = {}
    for s, r in zip(specs, records):
        key = s.speed if s.speed is not None else ("re", s.flow.reynolds)
        groups.setdefault(key, []).append((s, r))
    earlier = _earlier_records(out, {s.id for s in specs})
    written, cd0 = [], {}
    for key, items in groups.items():
        spec = items[0][0]
        mine = _table_key(spec.inputs())
        extra = [r for r in earlier if _table_key(r["inputs"]) == mine]
        recs = [r for _, r in items] + extra
        rows, skipped = table_rows([r for r in recs if "inputs" in r])
        tag = f"u{key:g}" if not isinstance(key, tuple) else f"re{key[1]:g}"
        if not rows:
            continue
        path = Path(out) / f"{profile.name}_{tag}.csv"
        head = provenance(profile, spec, recs, command, versions, len(extra))
        rows, note = _round_rows(profile, rows)
        write_table(path, rows, head + note, skipped)
        plot_table(path.with_suffix(".png"), read_table(path),
                   f"{profile.name}, {tag}: C_D, C_L, C_M (±2 s.e.) and Den Hartog H")
        written += [path, path.with_suffix(".png")]
        zero = [r for r in rows if r[0] == 0.0]
        if zero and not isinstance(key, tuple):
            cd0[key] = zero[0][1]
    if cd0:       # α = 0 at other speeds from earlier runs into the folder
        s0 = next(s for s in specs if s.speed is not None) if any(
            s.speed is not None for s in specs) else None
        if s0 is not None:
            mine = _table_key(s0.inputs(), across_speeds=True)
            for r in earlier:
                u = r["inputs"].get("speed_m_s")
                if u is not None and u not in cd0 and r["inputs"].get("alpha_deg") == 0.0 \
                        and _table_key(r["inputs"], across_speeds=True) == mine:
                    cd0[u] = r["average"]["cd"]
    if len(cd0) >= 2:
        path = Path(out) / f"{profile.name}_cd_speed.csv"
        speeds = sorted(cd0)
        write_cd_speed(path, speeds, [cd0[u] for u in speeds],
                       [f"Drag coefficient of {profile.name} at 0 deg against the wind speed, "
                        "from the tables beside this file and the settled alpha = 0 cases of "
                        "this folder (ocsim aero)", f"Command: {command}"])
        written.append(path)
    return written
