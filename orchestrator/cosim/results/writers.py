"""Streaming writers of a run's results (HDF5, CSV, memory) and the CSV export of an HDF5 file.

Rows are buffered and written every ``chunk_rows`` rows, then the file is flushed
(``H5Fflush``), so the file on disk is consistent after every chunk. A hard crash of the process
(e.g. a segfault inside an FMU call, which happens between two writes) leaves every flushed row
readable with any HDF5 tool and loses at most the rows still buffered (< ``chunk_rows``); the
default file format (not ``libver="latest"``/SWMR) is used on purpose, because a file left open
for writing in the latest format is refused by ordinary readers until ``h5clear`` is run. A crash
in the middle of a chunk write can still damage the file (:mod:`.salvage` recovers its leading
rows). On a :class:`~ocsim.cosim.errors.SimulationError` the writer is closed normally and
nothing is lost. Every chunk of a numeric column carries a Fletcher-32 checksum (HDF5's filter;
readers verify it transparently; HDF5 allows no filter on String columns), so a damaged chunk
fails to read instead of giving wrong numbers. The layout of the files: :mod:`.layout`.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .layout import NP_TYPES, RESULTS_VERSION, Signal, csv_value, h5_dtype
from .reading import LazySignals, Results, open_results

__all__ = ["HDF5Writer", "CSVWriter", "MemoryWriter", "export_csv", "metadata_cache_bytes",
           "METADATA_CACHE_PER_DATASET", "METADATA_CACHE_MIN_BYTES"]


class _BufferedWriter:
    """Rows buffered ``chunk_rows`` at a time, then written and synced: the buffer is lists of
    the rows (:meth:`_store`, :meth:`_write_pending`), or what a subclass keeps instead."""

    def __init__(self, signals: Sequence[Signal], chunk_rows: int):
        if chunk_rows < 1:
            raise ValueError(f"`chunk_rows` must be ≥ 1, got {chunk_rows}")
        self.signals = list(signals)
        self.chunk_rows = int(chunk_rows)
        self._times: list[float] = []
        self._rows: list[list[Any]] = []
        self._pending = 0                 # rows buffered, not yet written
        self.rows_written = 0
        self.closed = False

    def append(self, t: float, row: Sequence[Any]) -> None:
        """Add one row (values in the order of ``signals``)."""
        if self.closed:
            raise ValueError("writer is closed")
        if len(row) != len(self.signals):
            raise ValueError(f"row has {len(row)} values for {len(self.signals)} signals")
        self._store(self._pending, float(t), row)
        self._pending += 1
        if self._pending >= self.chunk_rows:
            self.flush()

    def flush(self) -> None:
        if self._pending:
            self._write_pending(self._pending)
            self.rows_written += self._pending
            self._pending = 0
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

    def _store(self, k: int, t: float, row: Sequence[Any]) -> None:
        """Buffer row ``k`` of the pending chunk."""
        self._times.append(t)
        self._rows.append(list(row))

    def _write_pending(self, count: int) -> None:
        """Write the ``count`` buffered rows and empty the buffer."""
        self._write(self._times, self._rows)
        self._times, self._rows = [], []

    def _write(self, times, rows): ...

    def _sync(self): ...

    def _close(self): ...


#: rows per HDF5 chunk and write (:class:`HDF5Writer`'s default): 1024 rows of 0.5 ms steps are
#: 0.5 s simulated, the most a hard crash can lose. Measured with a standalone writer of 37
#: Reals and an Integer (the seed §6.1 case's record), µs per row with the block writes of
#: :func:`_append_block`: 8.1 at 256 rows, 6.3 at 1024, 5.4 at 2048 (17.1 at 256 before them)
HDF5_CHUNK_ROWS = 1024


class HDF5Writer(_BufferedWriter):
    """Streaming HDF5 writer (see the module docstring).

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
                 chunk_rows: int = HDF5_CHUNK_ROWS):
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
                                  maxshape=(None,), dtype=h5_dtype(s.type), chunks=(self.chunk_rows,),
                                  fletcher32=s.type != "String")   # HDF5: no filters on vlen
            ds.attrs["unit"] = s.unit
            ds.attrs["type"] = s.type
            ds.attrs["description"] = s.description
            self._dsets.append(ds)
        f.attrs["signal_names"] = json.dumps([s.name for s in self.signals])
        f.attrs["units"] = json.dumps([s.unit for s in self.signals])
        f.attrs["types"] = json.dumps([s.type for s in self.signals])
        f.attrs["ocsim_results_version"] = RESULTS_VERSION
        for k, v in (attrs or {}).items():
            f.attrs[k] = v if isinstance(v, (int, float, str, np.number)) else json.dumps(v)
        f.flush()
        self._tbuf = np.empty(self.chunk_rows)
        self._groups = self._columns()
        #: each signal's (type, buffer, row in it), in signal order
        self._sources = [None] * len(self.signals)
        for dtype, cols, buf, _ in self._groups:
            for i, c in enumerate(cols):
                self._sources[c] = (dtype, buf, i)

    def _columns(self) -> list:
        """The row buffer, by column type: (numpy type, or None for the Strings; the columns of
        that type; their buffer, an array (columns, ``chunk_rows``) or a list per String
        column; whether they are all the columns), the Strings last (a value that does not
        convert, e.g. an Integer out of range, raises before any list took the row: the row is
        not kept, the rows before it are). The values of a row go into it as the step gives
        them, Python numbers: the same bits as converting each column's list of the chunk at
        the write (the buffer before), without a Python list per row kept until then."""
        groups: dict = {}
        for c, s in enumerate(self.signals):
            groups.setdefault(None if s.type == "String" else NP_TYPES[s.type], []).append(c)
        return [(dtype, cols,
                 [[] for _ in cols] if dtype is None
                 else np.empty((len(cols), self.chunk_rows), dtype=dtype),
                 len(cols) == len(self.signals))
                for dtype, cols in sorted(groups.items(), key=lambda g: g[0] is None)]

    def _store(self, k, t, row):
        self._tbuf[k] = t
        for dtype, cols, buf, whole in self._groups:
            if dtype is None:
                for lst, c in zip(buf, cols):
                    lst.append(row[c])
            elif whole:
                buf[:, k] = row
            else:
                buf[:, k] = [row[c] for c in cols]

    def _write_pending(self, count):
        time_ds = self._f["time"]
        n0 = time_ds.shape[0]
        n1 = n0 + count
        _append_block(time_ds, n0, self._tbuf[:count])
        for ds, (dtype, buf, i) in zip(self._dsets, self._sources):   # in signal order
            if dtype is None:
                ds.resize((n1,))
                ds[n0:n1] = np.asarray(buf[i], dtype=object)
                buf[i] = []
            else:
                _append_block(ds, n0, buf[i, :count])

    def _sync(self):
        self._f.flush()

    def _close(self):
        self._f.close()


def _append_block(ds, n0: int, block: np.ndarray) -> None:
    """Grow the 1-D dataset ``ds`` from ``n0`` rows to ``n0 + block.size`` and write the
    contiguous ``block`` (of the dataset's type) into the new rows, through h5py's low-level
    calls: the same data as ``ds.resize``, ``ds[n0:n1] = block`` without the high-level
    selection and type checks (measured 32 µs against 75 µs per 256-row write)."""
    from h5py import h5s

    n = block.size
    ds.id.set_extent((n0 + n,))
    file_space = ds.id.get_space()
    file_space.select_hyperslab((n0,), (n,))
    ds.id.write(h5s.create_simple((n,)), file_space, block)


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
            self._csv.writerow([repr(t)] + [csv_value(v) for v in row])

    def _sync(self):
        self._fh.flush()

    def _close(self):
        self._fh.close()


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
                       {s.name: np.asarray(self.columns[s.name], dtype=NP_TYPES.get(s.type))
                        for s in self.signals},
                       {s.name: s.unit for s in self.signals}, {})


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
        lazy = isinstance(res.signals, LazySignals)
        with open(csv_path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["time"] + names)
            for a in range(0, res.time.size, block_rows):
                b = min(res.time.size, a + block_rows)
                cols = [res.signals.rows(n, a, b) if lazy else res.signals[n][a:b] for n in names]
                for i, t in enumerate(res.time[a:b]):
                    w.writerow([repr(float(t))] + [csv_value(c[i]) for c in cols])
    return csv_path
