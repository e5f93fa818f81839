"""Cases of a study: the expansion of its axes (product or zip) × the seed ensemble, the digest
that decides whether a case folder already holds its completed run, and the checks of the
override paths against the base scenario (with the axis or `set` entry that gave them)."""

from __future__ import annotations

import hashlib
from typing import Iterable, Mapping

from ...cosim.variables import suggest
from .spec import _SCENARIO_TABLES, BASELINE_TABLES, Case, Study, _err, format_value

__all__ = ["expand_cases", "case_digest", "override_source", "check_override_paths"]


def _slug(text: str) -> str:
    return "".join(c if (c.isalnum() or c in "-._=#") else "_" for c in text)


def expand_cases(study: Study) -> list[Case]:
    """Every case of ``study``: points × seeds (point-major), then the baseline if any.

    Each case's overrides are ``[set]``, the axis values (× scale) and ``simulation.seed``; its
    title is the study's title (which states the fixed conditions) followed by the axis values
    and the seed. Points are numbered from 1.
    """
    cases: list[Case] = []
    for p, point in enumerate(study.points()):
        values = tuple((a.name, v) for a, v in zip(study.axes, point))
        for seed in study.seeds:
            ov = dict(study.set)
            for a, v in zip(study.axes, point):
                ov[a.parameter] = a.parameter_value(v)
            ov["simulation.seed"] = seed
            parts = []
            for a, v in zip(study.axes, point):
                unit = f" {a.unit}" if a.unit and not isinstance(v, list) else ""
                parts.append(f"{a.name} = {format_value(v)}{unit}")
            title = f"{study.title} — {', '.join(parts)}, seed {seed}"
            name_parts = [f"{a.name}={format_value(v)}" if not isinstance(v, list)
                          else f"{a.name}#{a.values.index(v) + 1}"
                          for a, v in zip(study.axes, point)]
            cid = _slug(f"p{p + 1:03d}_" + "_".join(name_parts) + f"_seed={seed}")
            cases.append(Case(cid, p + 1, values, seed, ov, title, study.scenario))
    if study.baseline is not None:
        ov = {k: v for k, v in study.set.items() if k.split(".")[0] in BASELINE_TABLES}
        cases.append(Case("baseline", None, (), None, ov, "", study.baseline))
    return cases


def case_digest(document_text: str, fmu_digests: Iterable[str]) -> str:
    """SHA-256 of a case: its scenario text (with the FMU paths removed by the caller) and the
    source digests of its FMUs, so a changed model re-runs the case."""
    h = hashlib.sha256(document_text.encode("utf-8"))
    for d in fmu_digests:
        h.update(b"\0" + str(d).encode("utf-8"))
    return h.hexdigest()


def override_source(study: Study, key: str | None) -> str | None:
    """The study key that set scenario key ``key`` (to name it in an error), if any."""
    if not key:
        return None
    for i, a in enumerate(study.axes):
        if key == a.parameter or key.startswith(a.parameter.split("[")[0]):
            return f"axes[{i}].parameter = {a.parameter!r}"
    for k in study.set:
        if key == k or key.startswith(k.split("[")[0]):
            return f"set.{k!r}" if not study.quick else f"set/quick.set {k!r}"
    return None


def check_override_paths(study: Study, doc: Mapping, keys: Iterable[str], what: str) -> None:
    """Each dotted override key reaches a table the base scenario ``doc`` has (instance names
    checked here with a suggestion; parameter names by the scenario's own checks)."""
    for key in keys:
        parts = key.split(".")
        src = override_source(study, key) or key
        if parts[0] not in _SCENARIO_TABLES:
            raise _err(f"{src}: `{parts[0]}` is not a table of a scenario"
                       f"{suggest(parts[0], _SCENARIO_TABLES)} (rule: a dotted scenario key "
                       f"such as `instances.wind.parameters.mean_speed`)", key)
        if parts[0] == "instances":
            insts = doc.get("instances", {})
            if len(parts) < 4 or parts[2] != "parameters":
                if not (len(parts) == 3 and parts[2] == "step_multiple"):
                    raise _err(f"{src}: `{key}` must be `instances.<name>.parameters.<variable>`",
                               key)
            if parts[1] not in insts:
                raise _err(f"{src}: {what} has no instance `{parts[1]}`"
                           f"{suggest(parts[1], insts)}; instances: {sorted(insts)}", key)
