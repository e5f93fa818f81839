"""Salvage of a truncated or damaged results file.

:func:`recoverable` says how many leading rows of a truncated or damaged file can be trusted
(every column's chunks up to there lie wholly within the file and pass their checksum; the file
is read as if padded with zeros to the end of allocation its superblock records, so the
surviving metadata opens), and :func:`salvage_results` writes those rows into a new, valid file
(``ocsim salvage``), the damaged one only read.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import re
from pathlib import Path

import numpy as np

from ..errors import OrchestratorError
from .layout import column_datasets

__all__ = ["Recovery", "recoverable", "salvage_results"]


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


def _recovery(f, real_size: int) -> tuple[Recovery, list]:
    columns = column_datasets(f)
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
    :class:`~ocsim.cosim.errors.OrchestratorError` when no row is recoverable."""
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
