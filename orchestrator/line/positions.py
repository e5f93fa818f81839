"""Where along the line each element of a recorded vector variable is: the ``x`` coordinate
[m] of the Dataset of a run (:meth:`ocsim.Run.to_xarray`).

The layouts are the FMUs' own (fmus/catenary/README.md §7, fmus/wind/README.md), with
X0 the first support, L the span length, P wind points per span, S spans, W = S·P + 1 points
per wire:

=============================================  ==========================================
variable (instance of kind)                    X of element i [m]
=============================================  ==========================================
``cw_dy``, ``cw_dz``, ``mw_dy``, ``mw_dz``      X0 + (i − 1)·L/P, i = 1…W (catenary)
``wind_vx``, ``wind_vy``, ``wind_vz``           X0 + ((i − 1) mod W)·L/P, i = 1…2W: 1…W on
                                               the contact wire, W+1…2W on the messenger
                                               (the wind's outputs, the catenary's inputs)
``midspan_cw_dy``, ``midspan_cw_dz``            X0 + (i − ½)·L, i = 1…S (catenary)
``support_uplift``                             X0 + (i − 1)·L, i = 1…S+1 (catenary)
=============================================  ==========================================

The other vectors (a pantograph's ``contact_*[k]``, moving; the droppers, whose positions
are catenary parameters) have their index only. The geometry comes from the run's
post-processing settings (``manifest.json`` → ``postprocess``: ``span_length``,
``first_support_x``, ``points_per_span``, ``n_spans``, ``catenary``).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["position_coordinates", "WIRE_POINTS", "WIND_POINTS", "MIDSPANS", "SUPPORTS"]

WIRE_POINTS = ("cw_dy", "cw_dz", "mw_dy", "mw_dz")
WIND_POINTS = ("wind_vx", "wind_vy", "wind_vz")
MIDSPANS = ("midspan_cw_dy", "midspan_cw_dz")
SUPPORTS = ("support_uplift",)


def _kinds(manifest: Mapping[str, Any]) -> dict[str, str]:
    """instance → FMU kind, from the manifest."""
    fmus = manifest.get("fmus") or {}
    return {name: (fmus.get(i.get("fmu")) or {}).get("kind", "")
            for name, i in (manifest.get("instances") or {}).items()}


def position_coordinates(manifest: Mapping[str, Any]) -> Callable:
    """The ``coordinates`` hook of :func:`ocsim.cosim.results.dataset.results_dataset` for
    a run of ``manifest``: ``base`` (``instance.variable``), recorded indices → ``{"<base>_x":
    (dim, X [m], attrs)}`` for the variables of the module docstring's table, else ``{}``."""
    from ..cosim.results.dataset import index_dim

    post = manifest.get("postprocess") or {}
    kinds = _kinds(manifest)
    L = post.get("span_length")
    P = post.get("points_per_span")
    S = post.get("n_spans")
    x0 = float(post.get("first_support_x") or 0.0)

    def coords(base: str, indices: list[int]) -> dict:
        inst, var = base.split(".", 1)
        kind = kinds.get(inst, "")
        if L is None or kind not in ("catenary", "wind"):
            return {}
        i = np.asarray(indices, dtype=np.int64)
        if var in WIRE_POINTS and kind == "catenary" and P:
            x, how = x0 + (i - 1) * L / P, "(i-1)*span_length/P"
        elif var in WIND_POINTS and P and S:
            W = S * P + 1
            x, how = x0 + ((i - 1) % W) * L / P, f"((i-1) mod {W})*span_length/P"
        elif var in MIDSPANS and kind == "catenary":
            x, how = x0 + (i - 0.5) * L, "(i-1/2)*span_length"
        elif var in SUPPORTS and kind == "catenary":
            x, how = x0 + (i - 1) * L, "(i-1)*span_length"
        else:
            return {}
        return {f"{base}_x": (index_dim(base), x.astype(float),
                              {"units": "m", "long_name": f"position along the line of {base}[i]",
                               "description": f"[m] X = first_support_x + {how}, span_length "
                                              f"{L:g} m" + (f", P = {P}" if P else "")})}

    return coords
