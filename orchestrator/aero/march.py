"""``ocsim aero --march``: the angles of a sweep run outward from seed angles, each started from
its settled neighbour's latest fields (the cost cut the issue names: "each angle started from
its neighbour's solution").

A case started from a uniform inflow spends its first ≈ 20 D/U growing the wake and the
shedding, all of it discarded; started from the developed flow around the section a few degrees
away, it is shedding from its first step and a shorter start-up (``--march-discard``) is
discarded. The fields are interpolated (:mod:`.start`: the section is turned, so the mesh is
another one); the start is a valid initial condition, not an exact restart, and the settle
check's drift between the halves of the window is the guard that its memory has faded.
Measured against a plain run at one angle in docs/journal/2026-12-25-aero-march.md.

The plan (:func:`march_plan`), from the sorted angles of the first speed:

- the seed angles run as plain cases (or resume, or are skipped when settled already); by
  default the one seed is the angle nearest 0 (the lower of two as near);
- every other angle starts from its neighbour on the side of the nearest seed (the lower seed
  of two as near), so the sweep grows outward from each seed, one chain per side: with one
  seed in the middle two cases run at a time, and more seeds give more chains for more workers;
- at every other speed an angle starts from the same angle at the first speed: the same mesh,
  its fields copied cell for cell.

A case waits until its source has finished (:func:`.command.run_all`) and then discards
``--march-discard``; when the source did not settle (or failed), the case is not run and is
named with the reason (:func:`not_run_record`), and so are the cases that would have started
from it. A case settled already (from any start: the start is not part of the result,
:func:`.case.settled_record`) does not wait: it is skipped and releases its neighbours at once.
A source that settled in an earlier run but whose folder keeps only its record (a sweep's
folder pruned to its records and carried to another machine) gives no fields: its neighbour
then starts plain, from the uniform inflow, with the plain ``--discard``.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

__all__ = ["march_plan", "start_after", "not_run_record"]


def march_plan(specs, seeds=None) -> dict:
    """{case id: the id of the case it starts from} for the non-seed cases of ``specs`` (the
    cases of one profile and mesh at one or more speeds). ``seeds``: [deg] angles among the
    first speed's, or empty/None for the angle nearest 0. ValueError for a seed that is not one
    of the angles."""
    if not specs:
        return {}
    first = specs[0].speed if specs[0].speed is not None else specs[0].flow.reynolds

    def key(s):
        return s.speed if s.speed is not None else s.flow.reynolds

    lead = {s.alpha_deg: s.id for s in specs if key(s) == first}
    angles = sorted(lead)
    seeds = [round(float(a), 6) for a in (seeds or [])]
    for a in seeds:
        if a not in lead:
            raise ValueError(f"`--march` seed {a:g} deg is not one of the `--angles` "
                             f"({', '.join(f'{x:g}' for x in angles)})")
    if not seeds:
        seeds = [min(angles, key=lambda a: (abs(a), a))]
    sources = {}
    for i, a in enumerate(angles):
        if a in seeds:
            continue
        nearest = min(seeds, key=lambda s: (abs(s - a), s))
        sources[lead[a]] = lead[angles[i - 1] if nearest < a else angles[i + 1]]
    for s in specs:
        if key(s) != first:
            sources[s.id] = lead[s.alpha_deg]
    return sources


def start_after(spec, source_record: dict, source_dir: Path, discard: float | None = None):
    """``spec`` started from its finished source's latest fields (:func:`.start.find_start` on
    the source's folder) with ``discard`` [D/U] (``--march-discard``; None: the spec's own);
    ``spec`` itself, a plain start, when the source settled but its folder keeps no fields
    (a folder pruned to its records, as a sweep kept in a repository is: the start is an
    initial condition, not part of the result); ``{"message": …}`` when the source did not
    settle or its fields cannot be read."""
    from . import foam
    from .start import find_start

    status = source_record.get("status")
    if status != "ok":
        return {"message": f"its start case {source_record.get('id')} did not settle "
                           f"({status}); run it again, or this case without --march"}
    if foam.latest_time(Path(source_dir)) <= 0.0:
        return spec
    try:
        start = find_start(source_dir, spec.profile, spec.mesh, spec.alpha_deg, spec.speed,
                           spec.digest())
    except ValueError as exc:
        return {"message": f"its start case {source_record.get('id')}: {exc}"}
    return replace(spec, start_from=start,
                   discard=spec.discard if discard is None else discard)


def not_run_record(spec, message: str) -> dict:
    """The record of a case held back by its source (not written: it has no folder yet)."""
    return {"id": spec.id, "digest": spec.digest(), "inputs": spec.inputs(),
            "status": "not run", "message": message}
