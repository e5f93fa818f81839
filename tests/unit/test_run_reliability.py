"""Run folders, interrupts and damaged results: what a user gets when things go wrong.

- a run folder already holding a run is refused without --overwrite; with it, nothing of the
  old run stays; an --out that is a file is bad input (exit 2);
- Ctrl-C / SIGTERM between steps: the run stops at a step boundary, the manifest says
  "interrupted" with the time reached, the results so far are readable and equal to the same
  prefix of an uninterrupted run; the CLI exits 130 naming the interrupt;
- a truncated results.h5: `ocsim report` and `export-csv` exit 2 saying so;
- `ocsim report` of a partial run says so (and stamps the plots);
- work folders of killed runs are removed by the next run;
- without a terminal, progress is a log line at an interval;
- an FMU that refuses a parameter in initialisation: one message, exit 2.
"""
import io
import json
import os
import signal
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fakes import LINE_FAKES, LINE_FAKES_TOML, FakePantograph, describe_line_fakes
from ocsim.cli import EXIT_BAD_INPUT, main
from ocsim.cosim.interrupt import RunInterrupted
from ocsim.cosim.observers import Observer, ProgressObserver
from ocsim.cosim.results import partial_run_note, read_results
from ocsim.cosim.work_dirs import WORK_PREFIX, make_work_dir
from ocsim.line.run import run_scenario
from ocsim.line.scenario import parse_scenario

REPO = Path(__file__).resolve().parents[2]
EN300 = REPO / "scenarios" / "en50318_2002_300.toml"
FAKES = LINE_FAKES
_describe = describe_line_fakes

TEXT = LINE_FAKES_TOML + textwrap.dedent("""
    [instances.pantograph1.parameters]
    speed = 50.0
    [postprocess]
    span_length = 5.0
    spans = [1]
    """)



def _factory(scenario, name, work):
    return FAKES[scenario.instances[name].fmu]() if name == "catenary" else \
        FakePantograph(name, speed=50.0)


class SendSignal(Observer):
    """Sends ``signum`` to this process after step ``k``."""

    def __init__(self, k, signum):
        self.k, self.signum = k, signum

    def step_complete(self, execution, k, t):
        if k == self.k:
            os.kill(os.getpid(), self.signum)


@pytest.fixture
def sigint():
    """``sigint(handler)`` sets SIGINT's disposition for the test (a test sets the one it tests:
    pytest started as a background job of a script inherits SIG_IGN); restored afterwards."""
    before = signal.getsignal(signal.SIGINT)
    yield lambda handler: signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGINT, before)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_stops_at_a_step_boundary_and_keeps_an_exact_prefix(tmp_path, signum,
                                                                         sigint):
    sigint(signal.default_int_handler)      # as Python sets it when started from a terminal
    full = run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path / "full",
                        slave_factory=_factory, progress=False)
    assert full.steps == 200
    with pytest.raises(RunInterrupted) as info:
        run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path / "cut",
                     slave_factory=_factory, progress=False,
                     extra_observers=[SendSignal(73, signum)])
    assert info.value.exit_code == 128 + signum
    assert info.value.time == pytest.approx(0.073, abs=1e-15)  # the step it arrived in
    manifest = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert manifest["sim_time_s"] == pytest.approx(0.073, abs=1e-15)
    assert "interrupted by" in manifest["error"]
    a, b = read_results(tmp_path / "full" / "results.h5"), read_results(tmp_path / "cut" / "results.h5")
    n = b.time.size
    assert n == 74  # t0 and the 73 steps done
    assert np.array_equal(b.time, a.time[:n])
    for name in a.signals:
        assert np.array_equal(b[name], a[name][:n]), name
    assert partial_run_note(manifest).startswith('partial run (status "interrupted"; 0.073 of 0.2')
    # the handlers are restored: a signal now is the default behaviour again
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_run_started_with_sigint_ignored_keeps_ignoring_it_and_stops_on_sigterm(tmp_path,
                                                                                  sigint):
    """A background job of a shell without job control starts with SIGINT ignored: the run
    keeps ignoring it (as the shell intends) and still stops at a step boundary on SIGTERM."""
    sigint(signal.SIG_IGN)
    done = run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path / "ignored",
                        slave_factory=_factory, progress=False,
                        extra_observers=[SendSignal(73, signal.SIGINT)])
    assert done.steps == 200
    assert json.loads((tmp_path / "ignored" / "manifest.json").read_text())["status"] == \
        "completed"
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    with pytest.raises(RunInterrupted) as info:
        run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path / "term",
                     slave_factory=_factory, progress=False,
                     extra_observers=[SendSignal(73, signal.SIGTERM)])
    assert info.value.exit_code == 128 + signal.SIGTERM
    assert info.value.time == pytest.approx(0.073, abs=1e-15)
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_an_existing_run_folder_is_refused_without_overwrite(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "manifest.json").write_text(json.dumps({"title": "old", "status": "completed",
                                                   "started": "2026-01-01T00:00:00+00:00"}))
    (run / "plots").mkdir()
    (run / "plots" / "old.png").write_bytes(b"png")
    assert main(["run", str(EN300), "--out", str(run), "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert 'already holds a run of "old" (status completed' in err and "--overwrite" in err
    assert (run / "plots" / "old.png").exists()   # nothing touched


def test_overwrite_removes_every_artefact_of_the_old_run(tmp_path):
    from ocsim.commands import RUN_ARTEFACTS, prepare_run_dir

    run = tmp_path / "run"
    (run / "plots").mkdir(parents=True)
    for name in RUN_ARTEFACTS[:-1]:
        (run / name).write_text("old")
    (run / "plots" / "old.png").write_bytes(b"png")
    (run / "notes.txt").write_text("the user's own file")
    prepare_run_dir(run, overwrite=True)
    assert sorted(p.name for p in run.iterdir()) == ["notes.txt"]


def test_out_that_is_a_file_or_below_a_file_is_bad_input(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["run", str(EN300), "--out", str(f), "--quiet"]) == EXIT_BAD_INPUT
    assert f"`--out` = `{f}` is a file" in capsys.readouterr().err
    assert main(["run", str(EN300), "--out", str(f / "sub"), "--quiet"]) == EXIT_BAD_INPUT
    assert "cannot write the run folder" in capsys.readouterr().err


def test_report_and_export_of_a_truncated_results_file_exit_2(tmp_path, capsys):
    """An interrupted run (no checksum in its manifest) whose file was cut short afterwards:
    the reader says what is wrong (a completed run's file is caught by its checksum, below)."""
    with pytest.raises(RunInterrupted):
        run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path, slave_factory=_factory,
                     progress=False, extra_observers=[SendSignal(150, signal.SIGINT)])
    h5 = tmp_path / "results.h5"
    data = h5.read_bytes()
    h5.write_bytes(data[: len(data) // 3])
    for argv in (["report", str(tmp_path)], ["export-csv", str(tmp_path)]):
        assert main(argv) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "cannot be read as ocsim results" in err and "truncated or corrupt" in err, err


def test_report_of_a_partial_run_says_so(tmp_path, capsys):
    with pytest.raises(RunInterrupted):
        run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path, slave_factory=_factory,
                     progress=False, extra_observers=[SendSignal(120, signal.SIGINT)])
    assert main(["report", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert 'note: partial run (status "interrupted"; 0.12 of 0.2 s simulated)' in captured.err
    assert "plots written" in captured.out


def test_work_folders_of_dead_runs_are_removed(tmp_path):
    root = Path(tempfile.gettempdir())
    dead = root / f"{WORK_PREFIX}2147480000_test"       # no such process (above pid_max)
    dead.mkdir(exist_ok=True)
    mine = root / f"{WORK_PREFIX}{os.getpid()}_test"   # a live process: kept
    mine.mkdir(exist_ok=True)
    new = make_work_dir()
    try:
        assert not dead.exists() and mine.exists()
        assert new.name.startswith(f"{WORK_PREFIX}{os.getpid()}_")
    finally:
        for d in (mine, new):
            d.rmdir()


def test_progress_without_a_terminal_is_a_log_line_at_an_interval():
    stream = io.StringIO()            # not a terminal
    obs = ProgressObserver(1000, stream=stream, log_interval=0.0, update_every=100)
    obs.simulation_initialized(None)
    for k in range(1, 1001):
        obs.step_complete(None, k, k * 0.001)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10           # one per 100 steps when the interval is 0 s
    assert lines[4].startswith("ocsim: step 500 of 1000 (50 %), t = 0.5 s")
    quiet = io.StringIO()
    obs = ProgressObserver(1000, stream=quiet, log_interval=3600.0)
    obs.simulation_initialized(None)
    for k in range(1, 1001):
        obs.step_complete(None, k, k * 0.001)
    assert quiet.getvalue() == ""     # none within the interval


#: a tiny run long enough to be interrupted while it steps: 20 s at 5 m/s stays on the 2-span
#: (120 m) line (a pantograph that would leave it is refused at load)
LONG_RUN = {"simulation.stop_time": "20.0", "instances.pantograph1.parameters.speed": "5.0"}


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("reliability_fmus")


def test_ctrl_c_of_ocsim_run_exits_130_naming_the_interrupt(fmu_dir, tmp_path):
    """A real `ocsim run` process, Ctrl-C while it steps: exit 130, one line naming the
    interrupt and the time reached, manifest "interrupted", results readable. The run starts
    with SIGINT at its default, as from a terminal, whatever this test process inherited."""
    import subprocess
    import sys
    import time

    from test_cli_run import tiny

    out = tmp_path / "run"
    argv = [sys.executable, "-m", "ocsim.cli", "run", str(EN300), "--out", str(out),
            "--quiet", *tiny(fmu_dir, **LONG_RUN)]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                        signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while not (out / "results.h5").exists():   # built, initialised, stepping
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "ocsim run: interrupted by Ctrl-C (SIGINT) at t = " in stderr
    assert "fmi2DoStep" not in stderr and "Traceback" not in stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and 0 < manifest["sim_time_s"] < 20.0
    assert read_results(out / "results.h5").time[-1] <= manifest["sim_time_s"] + 1e-12


def test_a_parameter_the_fmu_refuses_is_one_message_and_exit_2(fmu_dir, tmp_path, capsys):
    """The catenary refuses a negative tension when its model is built (at the first output
    read in initialisation): one message naming the instance, the call and the FMU's words."""
    from test_cli_run import tiny

    argv = ["run", str(EN300), "--out", str(tmp_path), "--quiet",
            *tiny(fmu_dir, **{"instances.catenary.parameters.contact_tension": "-5.0"})]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("`contact_tension` must be positive, got -5.0 N") == 1, err
    assert "instance `catenary`: fmi2GetReal failed in initialisation (the FMU logged an " \
           "error)" in err
    assert "nothing was simulated" in err


def test_a_run_whose_results_would_not_fit_on_the_disk_is_refused_before_writing(tmp_path,
                                                                                 monkeypatch):
    import shutil
    from collections import namedtuple

    from ocsim.cosim.errors import ScenarioError
    from ocsim.cosim.execution import results_size

    sc = parse_scenario(TEXT, describe=_describe, overrides={"simulation.stop_time": 1000.0})
    need = results_size(sc)
    assert need == (1_000_000 + 1) * (len(sc.record) + 1) * 8   # rows × columns × 8 bytes
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**12, 10**12 - need + 1, need - 1))
    with pytest.raises(ScenarioError, match=r"would take about 0.0\d+ GB .* has 0.0\d+ GB free"):
        run_scenario(sc, tmp_path / "run", slave_factory=_factory, progress=False)
    assert not (tmp_path / "run" / "manifest.json").exists()   # refused before anything


def test_a_sigkilled_run_keeps_a_readable_exact_prefix_and_is_reported_partial(fmu_dir, tmp_path,
                                                                              capsys):
    """kill -9 at a (seeded) random moment while stepping: every row flushed to results.h5
    stays readable and bit-identical to the same rows of a run that was not killed; the
    manifest stays "running"; `ocsim report` says the run is partial; the next run removes the
    work folder the killed one left behind."""
    import random
    import subprocess
    import sys
    import time

    from test_cli_run import tiny

    delay = random.Random(12).uniform(0.0, 2.0)
    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "ocsim.cli", "run", str(EN300), "--out", str(out),
            "--quiet", *tiny(fmu_dir, **LONG_RUN)]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    results = out / "results.h5"
    while not results.exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    # the random moment is taken after the first chunk has reached the file, not after a fixed
    # time: on a loaded machine a fixed delay could end before any row was flushed (seen at
    # load 9). The file grows at each flush: the layout's at creation (which this loop may or
    # may not have seen: the file exists before it), then one per chunk; two growths observed
    # mean at least one chunk written
    size, growths = results.stat().st_size, 0
    while growths < 2:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
        now = results.stat().st_size
        growths, size = growths + (now > size), now
    time.sleep(delay)
    proc.kill()
    proc.wait(timeout=60)
    leftover = list(Path(tempfile.gettempdir()).glob(f"{WORK_PREFIX}{proc.pid}_*"))
    assert leftover, "the killed run left its work folder (it could not clean up)"
    cut = read_results(out / "results.h5")
    assert cut.time.size > 1
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    # the same scenario, not killed, to the last flushed time: the same rows bit for bit
    ref_dir = tmp_path / "reference"
    assert main(["run", str(EN300), "--out", str(ref_dir), "--quiet",
                 *tiny(fmu_dir, **{**LONG_RUN,
                                     "simulation.stop_time": repr(float(cut.time[-1]))})]) == 0
    assert not any(p.exists() for p in leftover)   # removed by the next run
    ref = read_results(ref_dir / "results.h5")
    assert np.array_equal(ref.time, cut.time)
    for name in ref.signals:
        assert np.array_equal(ref[name], cut[name]), name
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    assert 'partial run (status "running": still running, or killed' in capsys.readouterr().err


def test_a_results_file_changed_after_the_run_is_recognised(tmp_path, capsys):
    run_scenario(parse_scenario(TEXT, describe=_describe), tmp_path, slave_factory=_factory,
                 progress=False)
    recorded = json.loads((tmp_path / "manifest.json").read_text())["results_file"]
    assert recorded["name"] == "results.h5" and len(recorded["sha256"]) == 64
    assert main(["export-csv", str(tmp_path)]) == 0          # intact: fine
    capsys.readouterr()
    h5 = tmp_path / "results.h5"
    data = bytearray(h5.read_bytes())
    data[-1] ^= 0xFF                                          # one bit pattern changed
    h5.write_bytes(bytes(data))
    assert main(["report", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "is not the file the run wrote" in capsys.readouterr().err


def test_same_scenario_and_seed_are_bit_identical_across_processes(tmp_path):
    """The seed's wind-only case (2 s of it), once in this process after other runs and once in
    a fresh interpreter told to use other BLAS thread counts: the same results bit for bit (the
    stochastic wind is seeded, a run pins BLAS to one thread, nothing in the process leaks into
    a run; without the pin the two differed at 1e-13, seen in the full suite)."""
    import subprocess
    import sys

    scenario = REPO / "scenarios" / "wind_only.toml"
    common = ["--quiet", "--set", "simulation.stop_time=2.0", "--set", "simulation.seed=7"]
    assert main(["run", str(scenario), "--out", str(tmp_path / "here"), *common]) == 0
    proc = subprocess.run([sys.executable, "-m", "ocsim.cli", "run", str(scenario),
                           "--out", str(tmp_path / "fresh"), *common], cwd=REPO,
                          capture_output=True, text=True, timeout=900,
                          env={**os.environ, "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2",
                               "MKL_NUM_THREADS": "2"})
    assert proc.returncode == 0, proc.stderr
    a, b = read_results(tmp_path / "here" / "results.h5"), read_results(tmp_path / "fresh" / "results.h5")
    assert list(a.signals) == list(b.signals) and np.array_equal(a.time, b.time)
    for name in a.signals:
        assert np.array_equal(a[name], b[name]), name
    assert np.std(a["wind.wind_vy[28]"]) > 0   # a real stochastic wind, not a constant
