"""The EN 50317 summary of an overhead-line run and the seed's eq. 16 indices.

- :func:`summarize` / :func:`write_summary` (``ocsim run`` at the end, ``ocsim report``):
  EN 50317/50318 statistics of every pantograph's filtered contact force and, when the wire
  displacements are recorded, the seed's eq. 16 indices at mid-span.
- :func:`midspan_statistics`: mean, σ, min, quartiles and max of the lateral and vertical
  mid-span displacement of every evaluated span (``summary.json`` ``midspan_displacement``).
- :func:`midspan_series`: the contact-wire displacement at the middle of a span, from the
  catenary's exact mid-span monitors or the nearest recorded wind point.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..cosim.errors import OrchestratorError
from ..cosim.results import Results, open_results, results_file
from . import postprocess as pp

__all__ = ["summarize", "write_summary", "midspan_series", "displacements_along_line", "midspan_statistics", "DISPLACEMENT_KEYS"]


def summarize(results: Results, post: Mapping[str, Any], output_interval: float) -> dict:
    """Statistics of a run from its results and post-processing settings.

    Returns ``{"pantographs": {name: stats}, "filter": ..., "displacement_indices": ...}``
    where each ``stats`` has exactly the keys of :data:`ocsim.line.postprocess.STATISTICS_KEYS`
    (or ``{"error": text}`` when it cannot be computed, e.g. a run too short to reach the spans).
    ``displacement_indices`` (seed eq. 16, b_p, b_v, b_g) uses the contact wire at the middle of
    span ``midspan_span`` (:func:`midspan_series`: the catenary's ``midspan_cw_dy/dz[s]`` outputs
    if recorded, else the nearest recorded ``cw_dy/dz[i]`` point); ``exact_midspan`` says which.
    """
    fs = 1.0 / output_interval
    out: dict[str, Any] = {
        "filter": {"type": "Chebyshev type I low-pass, second-order sections, zero-phase",
                   "order": pp.FILTER_ORDER, "ripple_db": pp.FILTER_RIPPLE_DB,
                   "cutoff_hz": pp.FILTER_CUTOFF_HZ, "sample_rate_hz": fs},
        "pantographs": {},
    }
    cat = post.get("catenary")
    uplift = None
    if cat:
        try:
            uplift, _ = results.matrix(cat, "support_uplift")
        except KeyError:
            uplift = None
    for p in post.get("pantographs", []):
        try:
            if "span_length" not in post or "spans" not in post:
                raise OrchestratorError("`postprocess.span_length` and `postprocess.spans` are needed")
            force = np.asarray(results[f"{p}.contact_force"], dtype=float)
            filt = pp.filter_contact_force(force, fs)
            out["pantographs"][p] = pp.contact_statistics(
                filt, results[f"{p}.x"], post["spans"], post["span_length"], force_raw=force,
                uplift=uplift, first_support_x=post.get("first_support_x", 0.0))
        except (ValueError, KeyError, OrchestratorError) as exc:
            out["pantographs"][p] = {"error": str(exc)}
    if cat:
        try:
            out["displacement_indices"] = _midspan_indices(results, cat, post)
        except KeyError:
            pass
        displacement = midspan_statistics(results, cat, post)
        if displacement:
            out["midspan_displacement"] = displacement
        if f"{cat}.steady_arm_compressed" in results:
            out["steady_arm_compression"] = steady_arm_compression(results, cat)
    return out


def steady_arm_compression(results: Results, cat: str) -> dict:
    """The steady-arm compression flag (catenary ``registration = "steady_arm"``): a hinged
    arm cannot carry compression, the catenary warns (``steady_arm_compression``) and counts
    the arms in it (``steady_arm_compressed``). Returns {"flag": any arm ever compressed,
    "max_arms": the largest count, "first_time_s": the first recorded time with one (None),
    "share_of_time": the fraction of recorded samples with one}."""
    n = np.asarray(results[f"{cat}.steady_arm_compressed"], float)
    hit = np.flatnonzero(n > 0)
    return {"flag": bool(hit.size), "max_arms": int(n.max()) if n.size else 0,
            "first_time_s": float(results.time[hit[0]]) if hit.size else None,
            "share_of_time": float(hit.size / n.size) if n.size else 0.0}


#: keys of each component of :func:`midspan_statistics`, [m]
DISPLACEMENT_KEYS = ("mean", "std", "min", "q1", "median", "q3", "max")


def _component_statistics(x: np.ndarray) -> dict:
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    return {"mean": float(np.mean(x)), "std": float(np.std(x)), "min": float(np.min(x)),
            "q1": float(q1), "median": float(med), "q3": float(q3), "max": float(np.max(x))}


def midspan_statistics(results: Results, cat: str, post: Mapping[str, Any]) -> dict:
    """Statistics of the contact wire's displacement at the middle of every evaluated span
    (seed Figs. 7, 9, 10): {span (str): {"lateral": stats, "vertical": stats, "x", "signal",
    "exact_midspan"}}, each ``stats`` with the keys of :data:`DISPLACEMENT_KEYS` [m] (``std``
    population, ddof = 0; quartiles by linear interpolation), over the whole run. Spans whose
    mid-span is not recorded are left out (an empty dict when none is)."""
    out = {}
    for span in post.get("spans") or ():
        try:
            dy, dz, info = midspan_series(results, cat, {**post, "midspan_span": span})
        except KeyError:
            continue
        out[str(span)] = {"lateral": _component_statistics(dy),
                          "vertical": _component_statistics(dz), **info}
    return out


def midspan_series(results: Results, cat: str, post: Mapping[str, Any]):
    """Lateral and vertical contact-wire displacement [m] at the middle of span
    ``post["midspan_span"]``, and where it comes from.

    Uses the catenary outputs ``midspan_cw_dy[s]``/``midspan_cw_dz[s]`` when recorded (exactly at
    mid-span); else the recorded monitor point ``cw_dy[i]``/``cw_dz[i]`` (x_i = x0 + (i − 1)·L/P)
    nearest to the middle of the span. Raises KeyError when neither is recorded.

    Returns ``(dy, dz, info)`` with ``info`` = {"signal", "x", "exact_midspan"}.
    """
    span = int(post.get("midspan_span", 5))
    x0 = post.get("first_support_x", 0.0)
    L = post.get("span_length")
    x_mid = x0 + (span - 0.5) * L if L else None
    name_y, name_z = f"{cat}.midspan_cw_dy[{span}]", f"{cat}.midspan_cw_dz[{span}]"
    if name_y in results and name_z in results:
        return (np.asarray(results[name_y], float), np.asarray(results[name_z], float),
                {"signal": f"midspan_cw_d*[{span}]", "x": x_mid, "exact_midspan": True})
    if not (post.get("points_per_span") and L):
        raise KeyError("no mid-span signal")
    idx = results.indices(cat, "cw_dy")
    results.indices(cat, "cw_dz")
    x_pts = x0 + (np.asarray(idx) - 1) * L / int(post["points_per_span"])
    col = int(np.argmin(np.abs(x_pts - x_mid)))
    point = int(idx[col])   # only that point's two signals are read
    return (np.asarray(results[f"{cat}.cw_dy[{point}]"], float),
            np.asarray(results[f"{cat}.cw_dz[{point}]"], float),
            {"signal": f"cw_d*[{point}]", "point": point, "x": float(x_pts[col]),
             "exact_midspan": bool(abs(x_pts[col] - x_mid) < 1e-9 * L)})


def _midspan_indices(results: Results, cat: str, post: Mapping[str, Any]) -> dict:
    dy, dz, info = midspan_series(results, cat, post)
    # the monitors are displacements from the still-air equilibrium: that is the seed's x(0)
    # (its runs start in still air), also when the catenary starts in the wind equilibrium
    return {**pp.displacement_indices(results.time, dy, dz, reference=(0.0, 0.0)),
            "reference": "still-air equilibrium", **info}


def write_summary(run_dir) -> dict:
    """Compute :func:`summarize` for ``run_dir`` and write ``run_dir/summary.json``."""
    run_dir = Path(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    with open_results(results_file(run_dir)) as results:   # reads only the signals it uses
        summary = summarize(results, manifest.get("postprocess") or {}, manifest["output_interval"])
    summary["sim_time_s"] = manifest.get("sim_time_s")
    summary["wall_time_s"] = manifest.get("wall_time_s")
    summary["startup_wall_s"] = manifest.get("startup_wall_s")     # FMU loading, initialisation
    summary["stepping_wall_s"] = manifest.get("stepping_wall_s")   # the steps alone
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return summary


def displacements_along_line(results: Results, cat: str, post: Mapping[str, Any]):
    """Contact-wire displacements [m] at every recorded monitor point and, when recorded, the
    exact mid-span points, ordered by X: ``(x [m], dy, dz)`` with dy, dz of shape (n_t, n_x).
    Raises KeyError when the monitors are not recorded or the layout is unknown."""
    L, x0 = post.get("span_length"), post.get("first_support_x", 0.0)
    if not (post.get("points_per_span") and L):
        raise KeyError("no span length or points per span")
    dy, idx = results.matrix(cat, "cw_dy")
    dz, _ = results.matrix(cat, "cw_dz")
    xs = x0 + (np.asarray(idx) - 1) * L / int(post["points_per_span"])
    try:
        my, mid = results.matrix(cat, "midspan_cw_dy")
        mz, _ = results.matrix(cat, "midspan_cw_dz")
    except KeyError:
        return xs, dy, dz
    xs = np.concatenate([xs, x0 + (np.asarray(mid) - 0.5) * L])
    order = np.argsort(xs, kind="stable")
    return xs[order], np.hstack([dy, my])[:, order], np.hstack([dz, mz])[:, order]
