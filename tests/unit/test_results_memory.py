"""Post-processing a long run without holding its whole record in memory.

Glossary: n = rows (100 000), m = recorded signals (65, of which the summary uses 5), a column
= n × 8 bytes (0.8 MB); the record = (m + 1) columns (53 MB).
"""
import json
import tracemalloc

import numpy as np
import pytest

from ocsim.cosim.results import (HDF5Writer, Signal, export_csv, metadata_cache_bytes,
                                        open_results, read_results)
from ocsim.line.summary import summarize, write_summary

N = 100_000
DT = 0.001
USED = ["pantograph1.contact_force", "pantograph1.x", "catenary.support_uplift[1]",
        "catenary.support_uplift[2]", "catenary.support_uplift[3]"]
UNUSED = [f"catenary.other[{i}]" for i in range(1, 61)]
POST = {"pantographs": ["pantograph1"], "catenary": "catenary", "span_length": 50.0,
        "spans": [1, 2]}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("long")
    names = USED + UNUSED
    signals = [Signal(*n.split(".", 1), unit="N") for n in names]
    rng = np.random.default_rng(1)
    t = np.arange(N) * DT
    data = rng.normal(size=(N, len(names)))
    data[:, 0] += 120.0                 # contact force [N]
    data[:, 1] = 10.0 + 80.0 * t        # x [m]: through spans 1 and 2 at 80 m/s
    with HDF5Writer(d / "results.h5", signals, chunk_rows=256) as w:
        for k in range(N):
            w.append(t[k], data[k])
    (d / "manifest.json").write_text(json.dumps({"output_interval": DT, "postprocess": POST}))
    return d


def test_the_summary_reads_only_the_signals_it_uses(run):
    """write_summary's traced peak stays below 12 columns (it filters one force, holds x and
    three uplifts), the record being 66: with the whole record read it was above 66; and the
    summary is the one computed from the whole record."""
    column = N * 8
    tracemalloc.start()
    try:
        summary = write_summary(run)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 12 * column, f"{peak / column:.1f} columns"
    whole = summarize(read_results(run / "results.h5"), POST, DT)
    assert json.loads(json.dumps(whole)) == {k: v for k, v in summary.items()
                                             if k not in ("sim_time_s", "wall_time_s",
                                                          "startup_wall_s", "stepping_wall_s")}
    assert "error" not in summary["pantographs"]["pantograph1"], summary


def test_lazy_results_read_a_column_only_when_asked(run):
    with open_results(run / "results.h5") as res:
        assert list(res.signals) == USED + UNUSED and "pantograph1.x" in res
        assert "pantograph1.y" not in res
        with pytest.raises(KeyError, match="did you mean"):
            res["pantograph1.xx"]
        full = read_results(run / "results.h5")
        assert np.array_equal(res["catenary.other[7]"], full["catenary.other[7]"])
        assert res.indices("catenary", "support_uplift") == [1, 2, 3]


def test_export_csv_streams_in_blocks(run, tmp_path):
    """The CSV of two signals: the same text as from the whole record, with a traced peak of
    a few blocks, not of the record."""
    out = tmp_path / "two.csv"
    tracemalloc.start()
    try:
        export_csv(run / "results.h5", out, ["pantograph1.x", "catenary.other[3]"], block_rows=4096)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2 * N * 8, f"{peak / (N * 8):.1f} columns"
    full = read_results(run / "results.h5")
    lines = out.read_text().splitlines()
    assert lines[0] == "time,pantograph1.x,catenary.other[3]" and len(lines) == N + 1
    k = 54_321
    assert lines[k + 1] == (f"{float(full.time[k])!r},{float(full['pantograph1.x'][k])!r},"
                            f"{float(full['catenary.other[3]'][k])!r}")


def test_the_writer_bounds_hdf5s_metadata_cache(tmp_path):
    """The writer caps HDF5's metadata cache (its default adapts up to 32 MB and grew a run's
    RSS by ~22 MB before flattening): after 300 chunks of 40 columns the cache is within the
    cap, and the rows read back."""
    signals = [Signal("a", f"x[{i}]") for i in range(40)]
    row = list(np.arange(40.0))
    cap = metadata_cache_bytes(41)
    assert cap == 256 << 10 and metadata_cache_bytes(1000) == 2000 << 10
    with HDF5Writer(tmp_path / "r.h5", signals, chunk_rows=16) as w:
        for k in range(300 * 16):
            w.append(k * DT, row)
        cfg = w._f.id.get_mdc_config()
        max_size, _, current, _ = w._f.id.get_mdc_size()
        assert cfg.max_size == cap and max_size <= cap
        assert current <= cap
    res = read_results(tmp_path / "r.h5")
    assert res.time.size == 4800 and np.array_equal(res["a.x[39]"], np.full(4800, 39.0))


#: in a fresh process: the wind-only layout (137 datasets) written chunk by chunk; glibc's heap in
#: use (``mallinfo2``) after 25 and after 200 chunks per dataset, in MB; prints one JSON line
HEAP_GROWTH = r"""
import ctypes, json, sys
import numpy as np
from ocsim.cosim.results import HDF5Writer, Signal

class Mallinfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Mallinfo2
def in_use():
    m = libc.mallinfo2()
    return (m.uordblks + m.hblkhd) / 1e6

rows, used = 16, {}
row = list(np.arange(136.0))
w = HDF5Writer(sys.argv[1], [Signal("wind", f"v[{i}]") for i in range(136)], chunk_rows=rows)
for k in range(200 * rows):
    w.append(k * 0.02, row)
    if (k + 1) % rows == 0 and (k + 1) // rows in (25, 200):
        used[(k + 1) // rows] = in_use()
w.close()
print(json.dumps(used))
"""


def test_the_writers_c_heap_stays_bounded_while_a_long_run_is_written(tmp_path):
    """The memory HDF5 holds for an open results file (its metadata cache, counted at the
    entries' size on disk, holds about 7 times that in memory) grows by less than 3 MB from
    25 to 200 chunks per dataset of the wind-only layout (137 datasets); with the cache capped
    at 2 MiB, as before, it grew by about 7 MB (bench/long_run.py's early growth)."""
    import json
    import os
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", HEAP_GROWTH, str(tmp_path / "r.h5")],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    used = json.loads(proc.stdout.strip().splitlines()[-1])
    assert used["200"] - used["25"] < 3.0, used
