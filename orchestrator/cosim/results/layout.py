"""The layout of ocsim's results files, shared by their writers, readers and salvage.

HDF5 (``results.h5``, readable with h5py, HDFView, MATLAB ``h5read``, pandas)::

    /time                          float64 (n,)   [s] communication times t0 + k·h recorded
    /signals/<instance>/<variable> (n,)           one dataset per recorded variable; Real as
                                                  float64, Integer int32, Boolean bool, String
                                                  str; attributes unit, type, description (the
                                                  FMU's, "[unit] ..."; files of before it: none)
    attributes of /                 signal_names (``instance.variable`` in column order),
                                    units (from the description's leading "[unit]"), scenario
                                    title, step_size, output_interval, ocsim_results_version

CSV (``results.csv``): header ``time,<instance.variable>...``, one line per recorded time,
floats as ``repr`` (exact), booleans as 0/1.
"""

from __future__ import annotations

import dataclasses
import json
import re
from typing import Any

import numpy as np

__all__ = ["RESULTS_VERSION", "Signal", "NP_TYPES", "h5_dtype", "csv_value", "dataset", "column",
           "read_header", "column_datasets"]

RESULTS_VERSION = 1
_UNIT = re.compile(r"^\s*\[([^\]]*)\]")


@dataclasses.dataclass(frozen=True)
class Signal:
    """One recorded column: ``instance.variable``, its FMI type, unit and the FMU's
    description of the variable (stored as the dataset's ``description`` attribute)."""

    instance: str
    variable: str
    type: str = "Real"
    unit: str = ""
    description: str = ""

    @property
    def name(self) -> str:
        return f"{self.instance}.{self.variable}"

    @classmethod
    def of(cls, instance: str, variable) -> "Signal":
        m = _UNIT.match(variable.description or "")
        return cls(instance, variable.name, variable.base_type, m.group(1) if m else "",
                   variable.description or "")


NP_TYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


def h5_dtype(type_: str):
    import h5py

    return h5py.string_dtype("utf-8") if type_ == "String" else NP_TYPES[type_]


def csv_value(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


def column(ds, start: int, stop: int) -> np.ndarray:
    a = ds[start:stop]
    if ds.attrs.get("type") == "String":
        a = np.array([x.decode() if isinstance(x, bytes) else x for x in a], dtype=object)
    return a


def dataset(f, name: str):
    """The dataset of the signal ``instance.variable`` in the open results file ``f``."""
    inst, var = name.split(".", 1)
    return f["signals"][inst][var]


def read_header(f) -> tuple[list[str], dict[str, str], np.ndarray, dict]:
    """(signal names in column order, their units, the time column, the file's attributes)
    of the open results file ``f``."""
    names = json.loads(f.attrs["signal_names"])
    units = json.loads(f.attrs["units"])
    attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
    return names, dict(zip(names, units)), f["time"][:], attrs


def column_datasets(f) -> list[tuple[str, Any]]:
    """(name, dataset) of ``time`` and every recorded signal, in column order."""
    return [("time", f["time"])] + [(name, dataset(f, name))
                                    for name in json.loads(f.attrs["signal_names"])]
