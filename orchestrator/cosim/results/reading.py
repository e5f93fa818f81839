"""Reading a run's results: :func:`read_results` (every column), :func:`open_results` (a column
read only when it is accessed: post-processing of a long run, ``write_summary``), and
:func:`results_file` (which file of a run folder holds them). A file that cannot be read says
how many rows :mod:`.salvage` can recover from it.
"""

from __future__ import annotations

import collections.abc
import contextlib
import csv
import dataclasses
import json
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import OrchestratorError
from .layout import column, dataset, read_header
from .salvage import recoverable

__all__ = ["Results", "LazySignals", "read_results", "open_results", "results_file"]


@dataclasses.dataclass
class Results:
    """Recorded time series: ``time`` [s] and ``signals`` (``instance.variable`` → array)."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    attrs: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            from ..variables import suggest

            raise KeyError(f"no recorded signal `{name}`{suggest(name, self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    def indices(self, instance: str, base: str) -> list[int]:
        """The recorded i of ``instance.base[i]``, ascending (no value is read)."""
        pat = re.compile(re.escape(f"{instance}.{base}") + r"\[(\d+)\]$")
        found = sorted(int(m.group(1)) for k in self.signals if (m := pat.match(k)))
        if not found:
            raise KeyError(f"no recorded signal `{instance}.{base}[i]`")
        return found

    def matrix(self, instance: str, base: str) -> tuple[np.ndarray, list[int]]:
        """Stack ``instance.base[i]`` for every recorded i: (array (n_t, n_i), indices)."""
        found = self.indices(instance, base)
        return np.column_stack([self.signals[f"{instance}.{base}[{i}]"] for i in found]), found


class LazySignals(collections.abc.Mapping):
    """``instance.variable`` → its column, read from the open HDF5 file at each access and
    not kept (so the memory in use is that of the columns a caller holds, never the whole
    record); names and membership come from the file's attributes without reading data."""

    def __init__(self, f, names: Sequence[str], n: int):
        self._f, self._names, self._n = f, list(names), n
        self._set = set(self._names)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows(name, 0, self._n)

    def rows(self, name: str, start: int, stop: int) -> np.ndarray:
        """Rows ``start:stop`` of the column ``name``."""
        if name not in self._set:
            raise KeyError(name)
        return column(dataset(self._f, name), start, stop)

    def __contains__(self, name) -> bool:
        return name in self._set

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


@contextlib.contextmanager
def open_results(path):
    """Results of ``path`` whose signals are read when they are accessed, one column at a
    time (``results.h5``; a CSV file is read whole), for as long as the ``with`` block lasts:
    post-processing that needs a few signals of a long run reads only those. Errors as
    :func:`read_results`."""
    import h5py

    path = Path(path)
    if path.suffix == ".csv":
        yield read_results(path)
        return
    try:
        f = h5py.File(path, "r")
        names, units, time, attrs = read_header(f)
    except (OSError, KeyError, ValueError, json.JSONDecodeError):
        read_results(path)   # raises the reader's error, with what is recoverable
        raise
    with f:
        yield Results(time, LazySignals(f, names, time.size), units, attrs)


def read_results(path) -> Results:
    """Read ``results.h5`` or ``results.csv``; a file that cannot be read (truncated, corrupt,
    not ocsim's) raises :class:`~ocsim.cosim.errors.OrchestratorError` saying so and
    how many rows :func:`salvage_results` can recover from it."""
    path = Path(path)
    try:
        return _read_results(path)
    except (OSError, KeyError, ValueError, IndexError, json.JSONDecodeError) as exc:
        size = path.stat().st_size if path.exists() else 0
        raise OrchestratorError(
            f"`{path}` ({size} bytes) cannot be read as ocsim results: {type(exc).__name__}: "
            f"{exc}. The file is truncated or corrupt (a run killed while the file was being "
            f"written, a copy cut short); {recoverable(path).sentence(path)}") from None


def _read_results(path: Path) -> Results:
    if path.suffix == ".csv":
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        header, body = rows[0], rows[1:]
        data = np.array(body, dtype=float) if body else np.empty((0, len(header)))
        return Results(data[:, 0], {h: data[:, i] for i, h in enumerate(header) if i > 0},
                       {h: "" for h in header[1:]}, {})
    import h5py

    with h5py.File(path, "r") as f:
        names, units, time, attrs = read_header(f)
        signals = {name: column(dataset(f, name), 0, time.size) for name in names}
    return Results(time, signals, units, attrs)


def results_file(run_dir) -> Path:
    """The results file of a run folder: ``results.h5``, else ``results.csv``."""
    run_dir = Path(run_dir)
    for name in ("results.h5", "results.csv"):
        if (run_dir / name).exists():
            return run_dir / name
    raise OrchestratorError(f"no results.h5 or results.csv in `{run_dir}`")
