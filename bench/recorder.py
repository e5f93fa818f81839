"""Cost of the results recorder per row: ``HDF5Writer.append`` of a run's rows, then ``close``,
for several chunk sizes, with the writer's block writes (h5py's low-level ``set_extent`` and
hyperslab ``write``) and, for comparison, the same buffer written through h5py's high-level
``ds.resize`` and ``ds[a:b] = block``. Prints its figures; not a timed test.

    python bench/recorder.py [--reals 37] [--integers 1] [--rows 7800] [--chunks 256,1024,2048]
                             [--repeat 3]

The default record is the seed §6.1 case's (``scenarios/wind_pantograph_300.toml``: 37 Reals
and the Integer ``slack_droppers``), 7 800 rows (3.9 s at 0.5 ms). Each figure is the fastest
of ``--repeat`` runs (a shared machine); the files go to a temporary folder.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from ocsim.cosim.results import HDF5Writer, Signal  # noqa: E402


class HighLevelWriter(HDF5Writer):
    """:class:`HDF5Writer` with its numeric blocks written by h5py's high-level calls (the
    writes of the writer before the block writes)."""

    def _write_pending(self, count):
        time_ds = self._f["time"]
        n0 = time_ds.shape[0]
        n1 = n0 + count
        time_ds.resize((n1,))
        time_ds[n0:n1] = self._tbuf[:count]
        for ds, (dtype, buf, i) in zip(self._dsets, self._sources):
            ds.resize((n1,))
            if dtype is None:
                ds[n0:n1] = np.asarray(buf[i], dtype=object)
                buf[i] = []
            else:
                ds[n0:n1] = buf[i, :count]


def per_row(cls, folder: Path, signals, rows, chunk: int, repeat: int) -> float:
    """[µs] the fastest of ``repeat`` runs of appending ``rows`` and closing, per row."""
    best = float("inf")
    for k in range(repeat):
        w = cls(folder / f"{cls.__name__}_{chunk}_{k}.h5", signals, chunk_rows=chunk)
        t0 = time.perf_counter()
        for j, row in enumerate(rows):
            w.append(j * 5e-4, row)
        w.close()
        best = min(best, time.perf_counter() - t0)
    return best / len(rows) * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reals", type=int, default=37, help="Real signals per row")
    ap.add_argument("--integers", type=int, default=1, help="Integer signals per row")
    ap.add_argument("--rows", type=int, default=7800, help="rows per run")
    ap.add_argument("--chunks", default="256,1024,2048", help="chunk sizes [rows], comma-separated")
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure (the fastest counts)")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(1)
    signals = ([Signal("catenary", f"v[{i + 1}]") for i in range(a.reals)]
               + [Signal("catenary", f"n[{i + 1}]", "Integer") for i in range(a.integers)])
    rows = [rng.normal(size=a.reals).tolist() + [int(x) for x in rng.integers(0, 9, a.integers)]
            for _ in range(a.rows)]
    chunks = [int(c) for c in a.chunks.split(",")]
    print(f"{a.reals} Reals + {a.integers} Integers, {a.rows} rows, fastest of {a.repeat}; "
          "µs per row (append and close)")
    print(f"{'chunk rows':>10}  {'block writes':>12}  {'h5py high-level':>15}  {'ratio':>6}")
    with tempfile.TemporaryDirectory(prefix="ocsim_bench_recorder_") as tmp:
        for chunk in chunks:
            low = per_row(HDF5Writer, Path(tmp), signals, rows, chunk, a.repeat)
            high = per_row(HighLevelWriter, Path(tmp), signals, rows, chunk, a.repeat)
            print(f"{chunk:>10}  {low:>12.1f}  {high:>15.1f}  {high / low:>6.2f}")


if __name__ == "__main__":
    main()
