"""A case started from another case's latest fields (``ocsim aero --start-from DIR``): a cost cut.

A fresh case starts from a uniform inflow and spends its first ≈ 30 D/U growing the wake and
the shedding, all of it discarded. Started from a settled neighbour's fields it is shedding from
the first step, and a shorter ``--discard`` may do (measured, never assumed: the journal).

Which neighbour is valid (the mesh depends on the profile, the mesh spec and the angle only: it
is non-dimensional, D = U = 1):

- **the same angle at another speed** — the same mesh, cell for cell: the fields are copied
  exactly (``mapFields -consistent -mapMethod mapNearest``: each cell takes the value of the
  source cell at its centre, itself; v1912's default ``interpolate`` would blend in its
  neighbours); only the Reynolds number and the
  inflow's ω (= k/(ν·ratio)) differ, and the boundary conditions are rewritten from the new
  case's own templates after the mapping, so nothing of the source's inflow survives but its
  interior field, the initial condition;
- **a neighbouring angle** — another mesh (the section is turned, not the wind): the fields are
  interpolated (``mapFields -consistent``: the same patches and domain, cells in the other
  section's place take their nearest neighbour's values). An approximate initial condition —
  valid as one (any start is, the start-up being discarded), not an exact restart;
- **another mesh level at the same angle** (mesh sequencing: a fine case from a medium one) —
  interpolated in the same way, the same kind of approximate initial condition;
- **turning the inflow instead of the section** (one mesh for every angle) — not valid with
  this domain: its sides are slip walls parallel to x and its wake refinement lies along +x, so
  a wind at α ≠ 0 would cross the sides and leave the refined wake; it would need a round
  far-field with an inlet-outlet boundary all round. Not offered.

The source is recorded in the case's record and digest (:meth:`StartFrom.identity`: its id,
digest, time and whether the mesh is the same), not its folder's path.
"""
from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from . import foam

__all__ = ["StartFrom", "find_start", "map_start_fields", "replace_boundary_field"]


@dataclass(frozen=True)
class StartFrom:
    """The source of a case's initial fields.

    case : its folder; case_id, digest : its record's; alpha_deg : [deg], speed : [m/s] or
    None; time : [D/U] the source time mapped; same_mesh : the source's mesh is the target's
    """

    case: str
    case_id: str
    digest: str
    alpha_deg: float
    speed: float | None
    time: float
    same_mesh: bool

    def identity(self) -> dict:
        """What enters the target's inputs and digest (not the folder: it may move)."""
        return {"case": self.case_id, "digest": self.digest, "time": self.time,
                "same_mesh": self.same_mesh}


def _case_dirs(root: Path) -> list:
    root = Path(root)
    if (root / "case.json").is_file():
        return [root]
    return sorted(d for d in (root / "cases").glob("*") if (d / "case.json").is_file())


def find_start(root, profile, mesh, alpha_deg: float, speed, exclude_digest: str) -> StartFrom:
    """The source for a case at ``alpha_deg``, ``speed`` on ``mesh`` among the cases under
    ``root`` (an ``ocsim aero`` output folder or one case folder): of the same profile, with a
    time folder after 0, not the case itself; ranked the same mesh spec first, then the
    nearest angle, then the nearest speed (so the same angle at another speed on the same
    mesh, the exact copy, wins when it is there). ValueError naming ``--start-from`` when none
    fits."""
    from .case import read_record

    cands = []
    for d in _case_dirs(root):
        rec = read_record(d) or {}
        inp = rec.get("inputs") or {}
        if rec.get("digest") == exclude_digest or inp.get("profile") != profile.name \
                or inp.get("profile_params") != _plain(profile.params):
            continue
        t = foam.latest_time(d)
        if t <= 0.0:
            continue
        a = float(inp.get("alpha_deg", 0.0))
        u = inp.get("speed_m_s")
        other_mesh = inp.get("mesh") != _plain(mesh.as_dict())
        cands.append((other_mesh, abs(a - alpha_deg), abs((u or 0.0) - (speed or 0.0)), str(d),
                      rec, a, u, t))
    if not cands:
        raise ValueError(f"`--start-from` {root}: no case of profile {profile.name} with a time "
                         "folder after 0 (the target itself excluded)")
    other_mesh, da, _, d, rec, a, u, t = min(cands, key=lambda c: c[:4])
    return StartFrom(d, rec.get("id", Path(d).name), rec["digest"], a, u, t,
                     same_mesh=not other_mesh and da < 1e-9)


def _plain(x):
    """As it reads back from a record (JSON: tuples become lists)."""
    return json.loads(json.dumps(x, default=float))


def replace_boundary_field(text: str, template: str) -> str:
    """``text`` (an ASCII field file) with its ``boundaryField`` block replaced by that of
    ``template`` (the case's own field template): the interior field kept, the boundary
    conditions the target's."""
    pat = re.compile(r"^boundaryField\s*$", re.M)
    m, mt = pat.search(text), pat.search(template)
    if m is None or mt is None:
        raise ValueError("a field file without a `boundaryField` line")
    return text[:m.start()] + template[mt.start():]


def _source_view(src_dir: Path, time_name: str, case_dir: Path, fields: list) -> Path:
    """A folder beside the target (``case_dir/.start-source``) that shows mapFields the source
    case with only ``fields`` in its time folder ``time_name`` (links to the source's files).

    mapFields ``-consistent`` maps every field of the source's time folder. A field the target
    does not have yet (the old-time ``U_0``, ``k_0``…, ``wallShearStress``) it creates by
    another code path than the one that maps into the target's own fields, and that path once
    stopped with a floating-point exception while writing ``U_0`` (exit −8, from α = −2.5° to
    −5° on the contact wire's 29 k-cell mesh; the cause inside v1912 was not found, and the
    same source onto another mesh for −5° mapped). The fields the target starts from are in
    its ``0`` folder already, so nothing is created: where the target's cells do not overlap
    the source's (a turned section), they keep their uniform inflow values."""
    view = Path(case_dir) / ".start-source"
    shutil.rmtree(view, ignore_errors=True)
    (view / time_name).mkdir(parents=True)
    src_dir = Path(src_dir).resolve()
    for name in ("constant", "system"):
        (view / name).symlink_to(src_dir / name, target_is_directory=True)
    if (src_dir / time_name / "uniform").is_dir():
        (view / time_name / "uniform").symlink_to(src_dir / time_name / "uniform",
                                                  target_is_directory=True)
    for name in fields:
        if (src_dir / time_name / name).is_file():
            (view / time_name / name).symlink_to(src_dir / time_name / name)
    return view


def map_start_fields(spec, case_dir: Path, env: dict) -> None:
    """Map the source's fields at its recorded time into ``case_dir/0`` (``mapFields
    -consistent``, written in ASCII), then restore the target's boundary conditions and drop
    what the target does not start from (old-time fields ``*_0``: the first step is then an
    Euler step, as from a uniform start; post-processing fields): only the target's own fields
    are shown to mapFields (:func:`_source_view`)."""
    src: StartFrom = spec.start_from
    src_dir = Path(src.case)
    if not (src_dir / f"{src.time:g}").is_dir():
        raise RuntimeError(f"the start case {src_dir} has no time folder {src.time:g} any more "
                           "(it was run on); choose the start again")
    case_dir = Path(case_dir)
    files = foam.case_files(spec.flow, spec.mesh.span)
    ctl = case_dir / "system" / "controlDict"
    ctl.write_text(files["system/controlDict"].replace("writeFormat     binary",
                                                       "writeFormat     ascii"))
    view = _source_view(src_dir, f"{src.time:g}", case_dir,
                        [rel[2:] for rel in files if rel.startswith("0/")])
    try:
        method = ["-mapMethod", "mapNearest"] if src.same_mesh else []   # a copy, or interpolate
        foam._run(["mapFields", str(view.resolve()), "-consistent", "-sourceTime",
                   f"{src.time:g}", *method, "-case", str(case_dir.resolve())],
                  case_dir / "log.mapFields", env, spec.nice)
    finally:
        ctl.write_text(files["system/controlDict"])
        shutil.rmtree(view, ignore_errors=True)
    for rel, template in files.items():
        if rel.startswith("0/"):
            path = case_dir / rel
            path.write_text(replace_boundary_field(path.read_text(errors="replace"), template))
    for path in (case_dir / "0").iterdir():    # mapped extras: old-time U_0, wallShearStress…
        if path.is_file() and f"0/{path.name}" not in files:
            path.unlink()
