"""Peak memory of the summary (``write_summary``) of a run folder, e.g. a long run's.

    OPENBLAS_NUM_THREADS=1 python bench/summary_memory.py RUN [--hour-from SHORT_RUN]

Prints the RSS before, the peak RSS (``ru_maxrss``) and the tracemalloc peak around
``ocsim.line.summary.write_summary(RUN)`` and its wall time. ``--hour-from`` first makes
RUN a 1-hour results file in the layout of ``bench/long_run.py``'s (180 001 rows at 0.02 s, the
same signals, chunks and checksums) by tiling the rows of the short run SHORT_RUN (e.g. 20 s
of ``scenarios/wind_only.toml``), with SHORT_RUN's manifest set to 3600 s.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import tracemalloc
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.soak import rss_mb  # noqa: E402

HOUR_ROWS = 180_001


def make_hour(short: Path, run: Path) -> None:
    import h5py
    import numpy as np

    run.mkdir(parents=True, exist_ok=True)
    with h5py.File(short / "results.h5", "r") as f, \
            h5py.File(run / "results.h5", "w", rdcc_nbytes=0) as g:
        for k, v in f.attrs.items():
            g.attrs[k] = v
        names = ["time"] + ["signals/" + n.replace(".", "/", 1)
                            for n in json.loads(f.attrs["signal_names"])]
        dt = float(f.attrs["output_interval"])
        for name in names:
            ds = f[name]
            out = g.create_dataset(name, shape=(HOUR_ROWS,), maxshape=(None,), dtype=ds.dtype,
                                   chunks=ds.chunks, fletcher32=True)
            for k, v in ds.attrs.items():
                out.attrs[k] = v
            out[:] = np.arange(HOUR_ROWS) * dt if name == "time" else np.resize(ds[:], HOUR_ROWS)
    manifest = json.loads((short / "manifest.json").read_text())
    manifest.update(stop_time=3600.0, sim_time_s=3600.0)
    manifest.pop("results_file", None)
    (run / "manifest.json").write_text(json.dumps(manifest, indent=2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--hour-from", type=Path, metavar="SHORT_RUN")
    args = ap.parse_args(argv)
    if args.hour_from:
        make_hour(args.hour_from, args.run)
    import h5py  # noqa: F401  -- imported before the baseline, as in a run's process
    import scipy.signal  # noqa: F401

    from ocsim.line.summary import write_summary

    base = rss_mb()
    tracemalloc.start()
    t0 = time.perf_counter()
    write_summary(args.run)
    wall = time.perf_counter() - t0
    _, traced = tracemalloc.get_traced_memory()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    size = (args.run / "results.h5").stat().st_size / 1e6
    print(f"results.h5 {size:.1f} MB: RSS before {base:.1f} MB, peak RSS {peak:.1f} MB, "
          f"tracemalloc peak {traced / 1e6:.1f} MB, {wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
