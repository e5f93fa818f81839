"""Results of a run: streaming HDF5 (or CSV) time series, CSV export, and the manifest.

HDF5 layout (``results.h5``, readable with h5py, HDFView, MATLAB ``h5read``, pandas)::

    /time                          float64 (n,)   [s] communication times t0 + k·h recorded
    /signals/<instance>/<variable> (n,)           one dataset per recorded variable; Real as
                                                  float64, Integer int32, Boolean bool, String str
    attributes of /                 signal_names (``instance.variable`` in column order),
                                    units (from the description's leading "[unit]"), scenario
                                    title, step_size, output_interval, ocsim_results_version

Rows are buffered and written every ``chunk_rows`` rows, then the file is flushed
(``H5Fflush``), so the file on disk is consistent after every chunk. A hard crash of the process
(e.g. a segfault inside an FMU call, which happens between two writes) leaves every flushed row
readable with any HDF5 tool and loses at most the rows still buffered (< ``chunk_rows``); the
default file format (not ``libver="latest"``/SWMR) is used on purpose, because a file left open
for writing in the latest format is refused by ordinary readers until ``h5clear`` is run. A crash
in the middle of a chunk write can still damage the file. On a
:class:`~orchestrator.cosim.errors.SimulationError` the writer is closed normally and nothing is lost.
Every chunk of a numeric column carries a Fletcher-32 checksum (HDF5's filter; readers verify
it transparently; HDF5 allows no filter on String columns), so a damaged chunk fails to read
instead of giving wrong numbers.

Damaged files: :func:`recoverable` says how many leading rows of a truncated or damaged file
can be trusted (every column's chunks up to there lie wholly within the file and pass their
checksum; the file is read as if padded with zeros to the end of allocation its superblock
records, so the surviving metadata opens), and :func:`salvage_results` writes those rows into a
new, valid file (``ocsim salvage``), the damaged one only read. :func:`open_results` reads a
column only when it is accessed (post-processing of a long run: ``write_summary``).

``manifest.json`` (:func:`write_manifest`) records the scenario text, every FMU's GUID, model name,
generation tool and ocsim build options, the package versions, the seed, the status, the
simulated and wall-clock times, and the post-processing settings; a completed run's also the
size and SHA-256 of its results file (``results_file``). A folder written by ``ocsim salvage``
has status ``"salvaged"``, ``results_file`` of the new file and ``salvage``: the folder it came
from, its status then, the damaged file's size, the rows recovered and recorded, the last time
recovered and why no more.
"""

from __future__ import annotations

import collections.abc
import contextlib
import csv
import dataclasses
import datetime as _dt
import io
import json
import os
import platform
import re
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import OrchestratorError

__all__ = [
    "Signal",
    "HDF5Writer",
    "CSVWriter",
    "MemoryWriter",
    "Results",
    "read_results",
    "open_results",
    "Recovery",
    "recoverable",
    "salvage_results",
    "export_csv",
    "write_manifest",
    "package_versions",
    "RESULTS_VERSION",
]

RESULTS_VERSION = 1
_UNIT = re.compile(r"^\s*\[([^\]]*)\]")


@dataclasses.dataclass(frozen=True)
class Signal:
    """One recorded column: ``instance.variable``, its FMI type and unit."""

    instance: str
    variable: str
    type: str = "Real"
    unit: str = ""

    @property
    def name(self) -> str:
        return f"{self.instance}.{self.variable}"

    @classmethod
    def of(cls, instance: str, variable) -> "Signal":
        m = _UNIT.match(variable.description or "")
        return cls(instance, variable.name, variable.base_type, m.group(1) if m else "")


_NP_TYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


def _h5_dtype(type_: str):
    import h5py

    return h5py.string_dtype("utf-8") if type_ == "String" else _NP_TYPES[type_]


class _BufferedWriter:
    def __init__(self, signals: Sequence[Signal], chunk_rows: int):
        if chunk_rows < 1:
            raise ValueError(f"`chunk_rows` must be ≥ 1, got {chunk_rows}")
        self.signals = list(signals)
        self.chunk_rows = int(chunk_rows)
        self._times: list[float] = []
        self._rows: list[list[Any]] = []
        self.rows_written = 0
        self.closed = False

    def append(self, t: float, row: Sequence[Any]) -> None:
        """Add one row (values in the order of ``signals``)."""
        if self.closed:
            raise ValueError("writer is closed")
        if len(row) != len(self.signals):
            raise ValueError(f"row has {len(row)} values for {len(self.signals)} signals")
        self._times.append(float(t))
        self._rows.append(list(row))
        if len(self._rows) >= self.chunk_rows:
            self.flush()

    def flush(self) -> None:
        if self._rows:
            self._write(self._times, self._rows)
            self.rows_written += len(self._rows)
            self._times, self._rows = [], []
        self._sync()

    def close(self) -> None:
        if not self.closed:
            try:
                self.flush()
            finally:
                self.closed = True
                self._close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _write(self, times, rows): ...

    def _sync(self): ...

    def _close(self): ...


class HDF5Writer(_BufferedWriter):
    """Streaming HDF5 writer (see module docstring).

    Parameters
    ----------
    path : path-like
    signals : sequence of Signal
    attrs : mapping, optional
        Extra root attributes (numbers, strings; others stored as JSON text).
    chunk_rows : int
        Rows buffered between writes (and HDF5 chunk size).
    """

    def __init__(self, path, signals: Sequence[Signal], attrs: Mapping[str, Any] | None = None,
                 chunk_rows: int = 256):
        import h5py

        super().__init__(signals, chunk_rows)
        self.path = Path(path)
        # no chunk cache (rdcc_nbytes=0): every write is whole chunks at chunk boundaries
        # (the last excepted) and nothing is read back, so a cache only keeps the written
        # chunks in memory: with h5py's default (1 MiB per dataset) the RSS of a run grew by
        # the size of its results up to 1 MiB per recorded signal (+24 MB in the first 300 s
        # of an hour of wind only, 136 signals; bench/long_run.py). HDF5's metadata cache
        # (the chunk indexes) stays, bounded (metadata_cache_bytes).
        self._f = h5py.File(self.path, "w", rdcc_nbytes=0)
        f = self._f
        _bound_metadata_cache(f, metadata_cache_bytes(len(self.signals) + 1))
        # every chunk carries a Fletcher-32 checksum: a damaged chunk fails to read instead of
        # giving wrong numbers, and salvage_results stops before it
        f.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64,
                         chunks=(self.chunk_rows,), fletcher32=True)
        f["time"].attrs["unit"] = "s"
        self._dsets = []
        for s in self.signals:
            ds = f.create_dataset(f"signals/{s.instance}/{s.variable}", shape=(0,),
                                  maxshape=(None,), dtype=_h5_dtype(s.type), chunks=(self.chunk_rows,),
                                  fletcher32=s.type != "String")   # HDF5: no filters on vlen
            ds.attrs["unit"] = s.unit
            ds.attrs["type"] = s.type
            self._dsets.append(ds)
        f.attrs["signal_names"] = json.dumps([s.name for s in self.signals])
        f.attrs["units"] = json.dumps([s.unit for s in self.signals])
        f.attrs["types"] = json.dumps([s.type for s in self.signals])
        f.attrs["ocsim_results_version"] = RESULTS_VERSION
        for k, v in (attrs or {}).items():
            f.attrs[k] = v if isinstance(v, (int, float, str, np.number)) else json.dumps(v)
        f.flush()

    def _write(self, times, rows):
        n0 = self._f["time"].shape[0]
        n1 = n0 + len(times)
        self._f["time"].resize((n1,))
        self._f["time"][n0:n1] = np.asarray(times)
        cols = list(zip(*rows))
        for ds, s, col in zip(self._dsets, self.signals, cols):
            ds.resize((n1,))
            ds[n0:n1] = np.asarray(col, dtype=object if s.type == "String" else _NP_TYPES[s.type])

    def _sync(self):
        self._f.flush()

    def _close(self):
        self._f.close()


#: [bytes] HDF5's metadata cache (object headers, chunk B-tree nodes) while a results file is
#: written: this much per dataset, at least :data:`METADATA_CACHE_MIN_BYTES`
METADATA_CACHE_PER_DATASET = 2 << 10
METADATA_CACHE_MIN_BYTES = 256 << 10


def metadata_cache_bytes(datasets: int) -> int:
    """[bytes] the cap of HDF5's metadata cache for a results file of ``datasets`` datasets.

    HDF5's default cache adapts its size to the metadata in use, up to 32 MB, and what it
    counts is the entries' size on disk: the same entries take about 7 times as much memory
    (glibc ``mallinfo2``, a standalone writer of the wind-only layout: 137 datasets of 256-row
    chunks). Writing every dataset's next chunk touches each dataset's object header and its
    B-tree's root and last leaf, about 1 kB of cache per dataset; the cache is sized for that
    twice over. Measured with that writer (600 chunks per dataset): a 2 MiB cap (before)
    held 1.05 MB counted, and the C heap in use grew by 7.2 MB over the first 250 chunks;
    256 KiB (1.9 kB per dataset): 0.26 MB and +1.4 MB, flat from 150 chunks on, 8.7 s
    against 8.2 s; 128 KiB: +0.8 MB but 12.3 s (entries evicted and read again).
    ``bench/long_run.py --stop-time 900`` (wind only): RSS +12.7 MB with 2 MiB, +4.7 MB
    with 256 KiB, 84 s and 77 s of wall time."""
    return max(METADATA_CACHE_MIN_BYTES, METADATA_CACHE_PER_DATASET * datasets)


def _bound_metadata_cache(f, max_bytes: int) -> None:
    """Cap the metadata cache of the open file ``f`` at ``max_bytes``
    (:func:`metadata_cache_bytes`): every write goes to the last B-tree leaf of each dataset,
    so a small cache holds what is used."""
    cfg = f.id.get_mdc_config()
    cfg.set_initial_size = True
    cfg.initial_size = max_bytes // 2
    cfg.min_size = max_bytes // 4
    cfg.max_size = max_bytes
    f.id.set_mdc_config(cfg)


class CSVWriter(_BufferedWriter):
    """Streaming CSV writer: header ``time,<instance.variable>...``, flushed every chunk."""

    def __init__(self, path, signals: Sequence[Signal], attrs=None, chunk_rows: int = 256):
        super().__init__(signals, chunk_rows)
        self.path = Path(path)
        self._fh = open(self.path, "w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._fh)
        self._csv.writerow(["time"] + [s.name for s in self.signals])
        self._fh.flush()

    def _write(self, times, rows):
        for t, row in zip(times, rows):
            self._csv.writerow([repr(t)] + [_csv_value(v) for v in row])

    def _sync(self):
        self._fh.flush()

    def _close(self):
        self._fh.close()


def _csv_value(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


class MemoryWriter(_BufferedWriter):
    """Keeps everything in memory (tests, small runs): ``times`` and ``columns``."""

    def __init__(self, signals: Sequence[Signal], attrs=None, chunk_rows: int = 1):
        super().__init__(signals, chunk_rows)
        self.times: list[float] = []
        self.columns: dict[str, list] = {s.name: [] for s in self.signals}

    def _write(self, times, rows):
        self.times.extend(times)
        for s, col in zip(self.signals, zip(*rows)):
            self.columns[s.name].extend(col)

    def results(self) -> "Results":
        return Results(np.asarray(self.times),
                       {s.name: np.asarray(self.columns[s.name], dtype=_NP_TYPES.get(s.type))
                        for s in self.signals},
                       {s.name: s.unit for s in self.signals}, {})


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
            from .variables import suggest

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


class _LazySignals(collections.abc.Mapping):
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
        return _column(_dataset(self._f, name), start, stop)

    def __contains__(self, name) -> bool:
        return name in self._set

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def _column(ds, start: int, stop: int) -> np.ndarray:
    a = ds[start:stop]
    if ds.attrs.get("type") == "String":
        a = np.array([x.decode() if isinstance(x, bytes) else x for x in a], dtype=object)
    return a


def _dataset(f, name: str):
    """The dataset of the signal ``instance.variable`` in the open results file ``f``."""
    inst, var = name.split(".", 1)
    return f["signals"][inst][var]


def _header(f) -> tuple[list[str], dict[str, str], np.ndarray, dict]:
    """(signal names in column order, their units, the time column, the file's attributes)
    of the open results file ``f``."""
    names = json.loads(f.attrs["signal_names"])
    units = json.loads(f.attrs["units"])
    attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
    return names, dict(zip(names, units)), f["time"][:], attrs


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
        names, units, time, attrs = _header(f)
    except (OSError, KeyError, ValueError, json.JSONDecodeError):
        read_results(path)   # raises the reader's error, with what is recoverable
        raise
    with f:
        yield Results(time, _LazySignals(f, names, time.size), units, attrs)


def read_results(path) -> Results:
    """Read ``results.h5`` or ``results.csv``; a file that cannot be read (truncated, corrupt,
    not ocsim's) raises :class:`~orchestrator.cosim.errors.OrchestratorError` saying so and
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
        names, units, time, attrs = _header(f)
        signals = {name: _column(_dataset(f, name), 0, time.size) for name in names}
    return Results(time, signals, units, attrs)


# ---------------------------------------------------------------------------------------------
# salvage of a truncated or damaged results.h5
# ---------------------------------------------------------------------------------------------


class _ZeroPadded(io.RawIOBase):
    """A file read-only, as if it were ``size`` bytes long: zeros past its real end. HDF5
    refuses a file shorter than the end of allocation its superblock records; read through
    this, the metadata that survived is readable, and what lies past the cut reads as zeros
    (never trusted: :func:`recoverable` keeps only chunks wholly before ``real_size``)."""

    def __init__(self, path: Path, size: int):
        super().__init__()
        self._fh = open(path, "rb")
        self.real_size = os.fstat(self._fh.fileno()).st_size
        self.size = max(int(size), self.real_size)
        self._pos = 0

    def readable(self):
        return True

    def seekable(self):
        return True

    def seek(self, offset, whence=io.SEEK_SET):
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self._pos, io.SEEK_END: self.size}[whence]
        self._pos = base + offset
        return self._pos

    def tell(self):
        return self._pos

    def readinto(self, buffer):
        view = memoryview(buffer).cast("B")
        want = min(len(view), max(0, self.size - self._pos))
        got = 0
        if self._pos < self.real_size:
            self._fh.seek(self._pos)
            got = self._fh.readinto(view[:min(want, self.real_size - self._pos)]) or 0
        view[got:want] = bytes(want - got)
        self._pos += want
        return want

    def close(self):
        self._fh.close()
        super().close()


@dataclasses.dataclass
class Recovery:
    """What can be recovered from a results file: the first ``rows`` rows (every column's
    chunks up to there lie wholly in the file and read), of ``recorded`` rows the file says it
    holds (``None`` when that is unreadable too); ``last_time`` [s] of the last recoverable
    row; ``reason`` why no more."""

    rows: int
    recorded: int | None
    last_time: float | None
    reason: str = ""

    def sentence(self, path) -> str:
        path = Path(path)
        if self.rows == 0:
            return (f"no row can be recovered from it ({self.reason}): re-run the scenario")
        of = f" of the {self.recorded} it records" if self.recorded is not None else ""
        return (f"{self.rows} rows{of} are recoverable (t up to {self.last_time:.6g} s): "
                f"`ocsim salvage {path.parent}` writes them into a new run folder, leaving this "
                "one untouched")


def _open_padded(path: Path):
    """h5py.File of ``path`` read through :class:`_ZeroPadded` (to the end of allocation the
    superblock records when the file is shorter), and the file's real size."""
    import h5py

    size = path.stat().st_size
    for _ in range(2):
        raw = _ZeroPadded(path, size)
        try:
            return h5py.File(raw, "r"), raw
        except OSError as exc:
            raw.close()
            # HDF5: "truncated file: eof = …, sblock->base_addr = …, stored_eof = N"
            m = re.search(r"stored_eof = (\d+)", str(exc))
            if m is None or int(m.group(1)) <= size:
                raise
            size = int(m.group(1))
    raise OSError(f"`{path}` cannot be opened even padded to {size} bytes")


def _intact_rows(ds, real_size: int) -> int:
    """Leading rows of the 1-D chunked dataset ``ds`` whose chunks all lie wholly within the
    first ``real_size`` bytes of the file (chunks in order, none missing), capped by its shape."""
    n = ds.shape[0]
    if n == 0:
        return 0
    c = ds.chunks[0]
    spans = {}

    def visit(info):
        spans[info.chunk_offset[0]] = (info.byte_offset, info.size)

    ds.id.chunk_iter(visit)
    rows = 0
    while rows < n:
        span = spans.get(rows)
        if span is None or span[0] is None or span[0] + span[1] > real_size:
            break
        rows += c
    return min(rows, n)


def _readable_rows(ds, rows: int, block_chunks: int = 64) -> int:
    """The first ``rows`` rows of ``ds`` up to the first chunk that does not read (its
    Fletcher-32 checksum fails, or a filter does): read in blocks of ``block_chunks`` chunks,
    chunk by chunk within a block that fails."""
    c = ds.chunks[0]
    step = c * block_chunks
    for a in range(0, rows, step):
        b = min(rows, a + step)
        try:
            ds[a:b]
        except OSError:
            for a1 in range(a, b, c):
                try:
                    ds[a1:min(b, a1 + c)]
                except OSError:
                    return a1
    return rows


def _columns(f) -> list[tuple[str, Any]]:
    """(name, dataset) of ``time`` and every recorded signal, in column order."""
    return [("time", f["time"])] + [(name, _dataset(f, name))
                                    for name in json.loads(f.attrs["signal_names"])]


def _recovery(f, real_size: int) -> tuple[Recovery, list]:
    columns = _columns(f)
    recorded = columns[0][1].shape[0]
    rows, reason = recorded, ""
    for name, ds in columns:
        try:
            good = _readable_rows(ds, _intact_rows(ds, real_size))
        except (OSError, RuntimeError, ValueError) as exc:
            good, why = 0, f"`{name}`: {exc}"
        else:
            why = (f"the chunk of `{name}` after its first {good} rows is cut off, missing or "
                   "fails its checksum")
        if good < rows:
            rows, reason = good, why
    last = float(columns[0][1][rows - 1]) if rows else None
    return Recovery(rows, recorded, last, reason), columns


def recoverable(path) -> Recovery:
    """How many leading rows of the results file ``path`` can be recovered (never raises)."""
    path = Path(path)
    if path.suffix == ".csv":
        return _csv_recovery(path)[0]
    try:
        f, raw = _open_padded(path)
    except (OSError, ValueError) as exc:
        return Recovery(0, None, None, f"not readable as HDF5: {exc}")
    try:
        with f:
            return _recovery(f, raw.real_size)[0]
    except (OSError, KeyError, ValueError, RuntimeError, json.JSONDecodeError) as exc:
        return Recovery(0, None, None, f"its layout is unreadable: {type(exc).__name__}: {exc}")
    finally:
        raw.close()


def _csv_recovery(path: Path) -> tuple[Recovery, list[str]]:
    """Complete lines of a CSV results file: the header's number of fields, all numbers, and
    the line's newline written."""
    lines, rows, reason = [], 0, ""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = fh.readline()
            if not header.endswith("\n"):
                return Recovery(0, None, None, "the header line is incomplete"), []
            width = len(next(csv.reader([header])))
            lines.append(header)
            for line in fh:
                fields = next(csv.reader([line]), [])
                try:
                    ok = line.endswith("\n") and len(fields) == width and all(
                        np.isfinite(float(x)) or x.strip().lower() in ("nan", "inf", "-inf")
                        for x in fields)
                except ValueError:
                    ok = False
                if not ok:
                    reason = f"line {rows + 2} is incomplete or not numbers"
                    break
                lines.append(line)
                rows += 1
    except (OSError, UnicodeDecodeError) as exc:
        return Recovery(0, None, None, str(exc)), []
    last = float(next(csv.reader([lines[-1]]))[0]) if rows else None
    return Recovery(rows, None, last, reason), lines


def salvage_results(src, dst) -> Recovery:
    """Write the recoverable leading rows of the results file ``src`` (see
    :func:`recoverable`) as a new, complete results file ``dst`` (same format, layout, units
    and attributes; the rows bit-identical); ``src`` is only read. Raises
    :class:`~orchestrator.cosim.errors.OrchestratorError` when no row is recoverable."""
    src, dst = Path(src), Path(dst)
    if src.suffix == ".csv":
        rec, lines = _csv_recovery(src)
        if rec.rows == 0:
            raise OrchestratorError(f"`{src}`: {rec.sentence(src)}")
        _write_new(dst, lambda tmp: tmp.write_text("".join(lines), encoding="utf-8"))
        return rec
    import h5py

    try:
        f, raw = _open_padded(src)
    except (OSError, ValueError) as exc:
        raise OrchestratorError(f"`{src}` is not readable as HDF5 ({exc}): no row can be "
                                "recovered") from None
    try:
        with f:
            rec, columns = _recovery(f, raw.real_size)
            if rec.rows == 0:
                raise OrchestratorError(f"`{src}`: {rec.sentence(src)}")

            def write(tmp: Path) -> None:
                with h5py.File(tmp, "w", rdcc_nbytes=0) as out:
                    for key, value in f.attrs.items():
                        out.attrs[key] = value
                    for name, ds in columns:
                        new = out.create_dataset(ds.name, shape=(rec.rows,), maxshape=(None,),
                                                 dtype=ds.dtype, chunks=ds.chunks,
                                                 fletcher32=ds.fletcher32)
                        for key, value in ds.attrs.items():
                            new.attrs[key] = value
                        step = ds.chunks[0] * 64
                        for a in range(0, rec.rows, step):
                            b = min(rec.rows, a + step)
                            new[a:b] = ds[a:b]

            _write_new(dst, write)
    except (KeyError, RuntimeError, json.JSONDecodeError) as exc:
        raise OrchestratorError(f"`{src}`: its layout is unreadable ({exc}): no row can be "
                                "recovered") from None
    finally:
        raw.close()
    return rec


def _write_new(dst: Path, write) -> None:
    """``write(tmp)`` into a temporary file beside ``dst``, then rename: ``dst`` is never seen
    half written, and an existing ``dst`` is refused (nothing on disk is replaced)."""
    if dst.exists():
        raise OrchestratorError(f"`{dst}` exists already; salvage writes only new files")
    tmp = dst.with_name(f".{dst.name}.part")
    try:
        write(tmp)
        tmp.replace(dst)
    finally:
        if tmp.exists():
            tmp.unlink()


def export_csv(h5_path, csv_path, signals: Iterable[str] | None = None,
               block_rows: int = 16384) -> Path:
    """Write the HDF5 results (all or the given signals) as CSV: ``time,<signal>...``, read
    ``block_rows`` rows at a time (the memory used does not grow with the run's length)."""
    csv_path = Path(csv_path)
    with open_results(h5_path) as res:
        names = list(res.signals) if signals is None else list(signals)
        for n in names:
            if n not in res:
                res[n]  # raises KeyError with a suggestion
        lazy = isinstance(res.signals, _LazySignals)
        with open(csv_path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["time"] + names)
            for a in range(0, res.time.size, block_rows):
                b = min(res.time.size, a + block_rows)
                cols = [res.signals.rows(n, a, b) if lazy else res.signals[n][a:b] for n in names]
                for i, t in enumerate(res.time[a:b]):
                    w.writerow([repr(float(t))] + [_csv_value(c[i]) for c in cols])
    return csv_path


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages that decide ocsim's numbers."""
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


def results_file(run_dir) -> Path:
    """The results file of a run folder: ``results.h5``, else ``results.csv``."""
    run_dir = Path(run_dir)
    for name in ("results.h5", "results.csv"):
        if (run_dir / name).exists():
            return run_dir / name
    raise OrchestratorError(f"no results.h5 or results.csv in `{run_dir}`")


def results_integrity(path) -> dict:
    """What the manifest of a completed run records of its results file: name, size [bytes]
    and SHA-256, so that a file changed or damaged afterwards is recognised."""
    import hashlib

    path = Path(path)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return {"name": path.name, "bytes": path.stat().st_size, "sha256": h.hexdigest()}


def check_integrity(run_dir) -> str:
    """``""`` when the results file of ``run_dir`` is the one its manifest recorded (or the
    manifest records none: a run that did not complete, or an older ocsim); else what differs."""
    run_dir = Path(run_dir)
    recorded = json.loads((run_dir / "manifest.json").read_text()).get("results_file")
    if not recorded:
        return ""
    path = run_dir / recorded["name"]
    if not path.exists():
        return f"`{path}` is missing (the manifest records a completed run)"
    now = results_integrity(path)
    if now != recorded:
        return (f"`{path}` is not the file the run wrote ({now['bytes']} bytes, the manifest "
                f"records {recorded['bytes']}; SHA-256 differs): changed or damaged since")
    return ""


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
    """Write ``manifest.json`` for a run of ``scenario`` (an ``orchestrator.cosim.system.Scenario``).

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
