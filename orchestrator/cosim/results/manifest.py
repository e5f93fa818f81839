"""``manifest.json`` of a run folder.

:func:`write_manifest` records the scenario text, every FMU's GUID, model name, generation tool
and ocsim build options, the package versions, the seed, the status, the simulated and
wall-clock times, and the post-processing settings; a completed run's also the size and SHA-256
of its results file (``results_file``, :mod:`.integrity`). A folder written by ``ocsim salvage``
has status ``"salvaged"``, ``results_file`` of the new file and ``salvage``: the folder it came
from, its status then, the damaged file's size, the rows recovered and recorded, the last time
recovered and why no more.
"""

from __future__ import annotations

import datetime as _dt
import functools
import json
import platform
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .layout import RESULTS_VERSION

__all__ = ["write_manifest", "write_json", "package_versions", "utc_now", "partial_run_note"]


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages that decide ocsim's numbers (looked up once per
    process: the modules a process has imported do not change version under it, and each
    look-up scans the installed distributions, ~5 ms)."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("ocsim", "fmpy", "pythonfmu", "numpy", "scipy", "h5py", "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def utc_now() -> str:
    """The current time, UTC, ISO 8601 to the second (the manifest's time stamps)."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def partial_run_note(manifest: Mapping[str, Any]) -> str:
    """``""`` for a completed run; else what is partial about it, for messages and plot titles
    (status "running" in a folder no process writes to any more is a killed run)."""
    status = manifest.get("status")
    if status == "completed":
        return ""
    reached = manifest.get("sim_time_s") or 0.0
    total = (manifest.get("stop_time") or 0.0) - (manifest.get("start_time") or 0.0)
    if status == "running":
        why = "status \"running\": still running, or killed before it could say so"
    else:
        why = f"status \"{status}\""
    return f"partial run ({why}; {reached:.4g} of {total:.4g} s simulated)"


def write_manifest(path, scenario, *, status: str, sim_time_s: float, wall_time_s: float,
                   started: str | None = None, error: str | None = None,
                   extra: Mapping[str, Any] | None = None) -> Path:
    """Write ``manifest.json`` for a run of ``scenario`` (an ``ocsim.cosim.system.Scenario``).

    Written atomically (temporary file then rename) at the start and at the end of a run.
    """
    fmus = {}
    for key, spec in scenario.fmus.items():
        d = spec.description
        fmus[key] = {
            "kind": spec.kind,
            "path": str(spec.path),
            "guid": d.guid,
            "model_name": d.model_name,
            "generation_tool": d.generation_tool,
            "build_options": d.build_options,
            "counts_requested": spec.counts,
        }
    data = {
        "ocsim_results_version": RESULTS_VERSION,
        "title": scenario.title,
        "status": status,
        "error": error,
        "started": started or utc_now(),
        "scenario_path": str(scenario.path) if scenario.path else None,
        "scenario": scenario.text,
        "overrides": dict(getattr(scenario, "overrides", None) or {}),
        "seed": scenario.seed,
        "algorithm": scenario.algorithm,
        "algorithm_options": scenario.algorithm_options,
        "step_size": scenario.step_size,
        "output_interval": scenario.output_interval,
        "start_time": scenario.start_time,
        "stop_time": scenario.stop_time,
        "sim_time_s": sim_time_s,
        "wall_time_s": wall_time_s,
        "instances": {n: {"fmu": i.fmu, "step_multiple": i.step_multiple, "parameters": i.parameters}
                      for n, i in scenario.instances.items()},
        "fmus": fmus,
        "postprocess": scenario.postprocess,
        "versions": package_versions(),
    }
    if extra:
        data.update(extra)
    path = Path(path)
    return write_json(path, data)


def write_json(path, data) -> Path:
    """Write ``data`` as JSON to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_json_default), encoding="utf-8")
    tmp.replace(path)
    return path


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
