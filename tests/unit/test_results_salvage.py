"""Salvage of a truncated or damaged results file (ocsim.cosim.results.salvage_results,
`ocsim salvage`), and what `ocsim report` / `export-csv` say about such a file.

Glossary: L = length [bytes] a copy of a results file is cut to; c = rows per chunk (256,
`record.chunk_rows` of :data:`TEXT`);
R(L) = the rows a cut at L must leave recoverable: the smallest, over the columns (time and
every signal) of the intact file, of the rows whose chunks all end at or before L.
"""
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from ocsim.cli import EXIT_BAD_INPUT, main
from ocsim.cosim.results import read_results, recoverable, salvage_results
from ocsim.line.run import run_scenario
from ocsim.line.scenario import parse_scenario
from test_run_reliability import TEXT as _RUN_TEXT, _describe, _factory

#: the runs of these tests: c = 256 rows per chunk (the default is 1024), so that a short
#: run has many chunks to cut between
TEXT = _RUN_TEXT + "[record]\nchunk_rows = 256\n"

#: 2001 rows of 0.001 s: eight chunks of c = 256, the last one partial
STOP = 2.0


def _run(out: Path, text: str = TEXT, stop: float = STOP) -> Path:
    run_scenario(parse_scenario(text, describe=_describe, overrides={"simulation.stop_time": stop}),
                 out, slave_factory=_factory, progress=False)
    return out


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("intact") / "run")


def _expected_rows(h5: Path, cut: int) -> int:
    """R(L) from the intact file's chunk table (module glossary)."""
    with h5py.File(h5, "r") as f:
        names = json.loads(f.attrs["signal_names"])
        dsets = [f["time"]] + [f["signals"][n.split(".", 1)[0]][n.split(".", 1)[1]] for n in names]
        rows = []
        for ds in dsets:
            ends = sorted((ds.id.get_chunk_info(i).chunk_offset[0],
                           ds.id.get_chunk_info(i).byte_offset + ds.id.get_chunk_info(i).size)
                          for i in range(ds.id.get_num_chunks()))
            good = 0
            for start, end in ends:
                if end > cut:
                    break
                good = min(ds.shape[0], start + ds.chunks[0])
            rows.append(good)
    return min(rows)


def _assert_prefix(salvaged: Path, reference, rows: int) -> None:
    got = read_results(salvaged)
    assert got.time.size == rows
    assert np.array_equal(got.time, reference.time[:rows])
    assert list(got.signals) == list(reference.signals)
    for name in reference.signals:
        assert np.array_equal(got[name], reference[name][:rows]), name
    assert got.units == reference.units


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_cuts_at_random_lengths_recover_every_intact_row_bit_for_bit(intact, tmp_path):
    """40 seeded random cut lengths, plus 0 and the whole file: the count reported is R(L),
    and the salvaged file holds exactly those rows, equal bit for bit to the intact file's."""
    h5 = intact / "results.h5"
    data = h5.read_bytes()
    reference = read_results(h5)
    n = reference.time.size
    assert n == 2001
    cuts = sorted(random.Random(7).sample(range(1, len(data)), 40)) + [0, len(data)]
    seen = set()
    for k, cut in enumerate(cuts):
        src = tmp_path / f"cut{k}.h5"
        src.write_bytes(data[:cut])
        rec = recoverable(src)
        expected = _expected_rows(h5, cut)
        assert rec.rows == expected, (cut, rec)
        seen.add(rec.rows)
        if rec.rows == 0:
            with pytest.raises(Exception, match="no row can be recovered"):
                salvage_results(src, tmp_path / f"s{k}.h5")
            assert not (tmp_path / f"s{k}.h5").exists()
            continue
        assert rec.recorded == n and rec.last_time == reference.time[rec.rows - 1]
        before = _sha(src)
        assert salvage_results(src, tmp_path / f"s{k}.h5").rows == rec.rows
        assert _sha(src) == before, "the damaged file must be left untouched"
        _assert_prefix(tmp_path / f"s{k}.h5", reference, rec.rows)
    assert n in seen and 0 in seen and len(seen) >= 5, seen   # the cuts spanned the file


def test_a_damaged_chunk_stops_the_salvage_before_it(intact, tmp_path):
    """A byte changed inside a data chunk (the file's length unchanged): the chunk's
    Fletcher-32 checksum fails, the rows before that chunk are recovered bit for bit."""
    h5 = intact / "results.h5"
    with h5py.File(h5, "r") as f:
        ds = f["signals/pantograph1/contact_force"]
        info = ds.id.get_chunk_info(3)
        assert ds.fletcher32
    data = bytearray(h5.read_bytes())
    data[info.byte_offset + 17] ^= 0x40
    src = tmp_path / "damaged.h5"
    src.write_bytes(bytes(data))
    rec = recoverable(src)
    assert rec.rows == info.chunk_offset[0] == 3 * 256
    assert "pantograph1.contact_force" in rec.reason
    salvage_results(src, tmp_path / "s.h5")
    _assert_prefix(tmp_path / "s.h5", read_results(h5), rec.rows)


def test_report_export_and_salvage_of_a_cut_run_through_the_cli(intact, tmp_path, capsys):
    """A completed run whose results.h5 was cut: report and export-csv exit 2 saying how many
    rows are recoverable; `ocsim salvage` writes a new run folder (the old one untouched)
    that report and export-csv accept, marked partial."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(intact, run)
    h5 = run / "results.h5"
    data = h5.read_bytes()
    cut = len(data) * 3 // 4
    h5.write_bytes(data[:cut])
    rows = _expected_rows(intact / "results.h5", cut)
    assert 0 < rows < 2001
    for argv in (["report", str(run)], ["export-csv", str(run)]):
        assert main(argv) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "is not the file the run wrote" in err
        assert f"{rows} rows of the 2001 it records are recoverable" in err, err
        assert f"`ocsim salvage {run}`" in err and "Traceback" not in err
    before = {p.name: _sha(p) for p in run.iterdir() if p.is_file()}
    assert main(["salvage", str(run)]) == 0
    out = capsys.readouterr().out
    new = run.with_name("run.salvaged")
    assert f"{rows} of 2001 rows recovered" in out and str(new) in out
    assert before == {p.name: _sha(p) for p in run.iterdir() if p.is_file()}
    manifest = json.loads((new / "manifest.json").read_text())
    reference = read_results(intact / "results.h5")
    assert manifest["status"] == "salvaged"
    assert manifest["salvage"]["rows"] == rows and manifest["salvage"]["status_before"] == "completed"
    assert manifest["sim_time_s"] == pytest.approx(reference.time[rows - 1], abs=1e-12)
    _assert_prefix(new / "results.h5", reference, rows)
    assert main(["export-csv", str(new)]) == 0
    csv_rows = (new / "results.csv").read_text().splitlines()
    assert len(csv_rows) == rows + 1
    capsys.readouterr()
    assert main(["report", str(new)]) == 0
    assert 'partial run (status "salvaged"' in capsys.readouterr().err
    # a second salvage into the same, now full, folder is refused; nothing there is replaced
    assert main(["salvage", str(run)]) == EXIT_BAD_INPUT
    assert "exists and is not empty" in capsys.readouterr().err


def test_nothing_recoverable_is_exit_2_and_leaves_no_folder(intact, tmp_path, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(intact, run)
    (run / "results.h5").write_bytes((run / "results.h5").read_bytes()[:3000])
    assert main(["salvage", str(run), "--out", str(tmp_path / "new")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "no row can be recovered" in err and "Traceback" not in err
    assert not (tmp_path / "new").exists()


def test_a_cut_csv_keeps_its_complete_lines(tmp_path):
    text = TEXT + 'format = "csv"\n'
    run = _run(tmp_path / "run", text, stop=0.3)
    src = run / "results.csv"
    data = src.read_bytes()
    lines = data.splitlines(keepends=True)
    cut = len(b"".join(lines[:120])) + len(lines[120]) // 2    # header + 119 rows + half a line
    src.write_bytes(data[:cut])
    rec = recoverable(src)
    assert rec.rows == 119
    salvage_results(src, tmp_path / "s.csv")
    assert (tmp_path / "s.csv").read_bytes() == b"".join(lines[:120])


#: run in a subprocess: the fakes' scenario for 20 s, slowed so that it can be killed while
#: it writes; argv: out folder
SLOW_RUN = r"""
import sys, time
sys.path[:0] = sys.argv[2:]
from ocsim.cosim.observers import Observer
from ocsim.line.run import run_scenario
from ocsim.line.scenario import parse_scenario
from test_results_salvage import TEXT, _describe, _factory

class Slow(Observer):
    def step_complete(self, execution, k, t):
        if k % 64 == 0:
            time.sleep(0.002)

sc = parse_scenario(TEXT, describe=_describe, overrides={"simulation.stop_time": 20.0})
run_scenario(sc, sys.argv[1], slave_factory=_factory, progress=False, extra_observers=[Slow()])
"""


def test_a_sigkilled_run_cut_anywhere_salvages_an_exact_prefix(tmp_path):
    """kill -9 of a run at a seeded random moment, then copies of its results file cut at
    random lengths: every salvage is bit-identical to the same rows of a run not killed."""
    here = Path(__file__).resolve().parent
    paths = [str(here), str(here.parent)]
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", SLOW_RUN, str(out), *paths],
                            stderr=subprocess.PIPE, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    deadline = time.monotonic() + 120
    while not (out / "results.h5").exists() or (out / "results.h5").stat().st_size < 60_000:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    time.sleep(random.Random(3).uniform(0.2, 1.0))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    killed = (out / "results.h5").read_bytes()
    whole = recoverable(out / "results.h5")
    assert whole.rows > 256, whole
    reference = read_results(_run(tmp_path / "reference", stop=20.0) / "results.h5")
    rng = random.Random(11)
    for k, cut in enumerate([len(killed)] + sorted(rng.sample(range(1, len(killed)), 12))):
        src = tmp_path / f"cut{k}.h5"
        src.write_bytes(killed[:cut])
        rec = recoverable(src)
        assert rec.rows <= whole.rows
        if rec.rows:
            salvage_results(src, tmp_path / f"s{k}.h5")
            _assert_prefix(tmp_path / f"s{k}.h5", reference, rec.rows)
