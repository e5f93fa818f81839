"""Execution with fake slaves: full scenario runs, failures, results files, two-phase parameters."""

import json
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from ocsim.line import postprocess as pp
from ocsim.cosim.algorithm import make_algorithm
from ocsim.cosim.errors import ScenarioError, SimulationError
from ocsim.cosim.execution import Execution
from ocsim.line.run import run_scenario
from ocsim.cosim.results import MemoryWriter, export_csv, read_results
from ocsim.cosim.observers import RecorderObserver
from ocsim.line.scenario import parse_scenario
from fakes import FakeSource, FakeSlave, FailingSlave

from test_orchestrator_scenario import BASE, FAKES, fake_describe


def fake_factory(scenario, name, work_dir):
    kind = scenario.kind_of(name)
    return FAKES[kind](name)


def scenario(text=BASE):
    return parse_scenario(textwrap.dedent(text), describe=fake_describe)


def test_run_scenario_writes_results_manifest_summary(tmp_path):
    sc = scenario()
    res = run_scenario(sc, tmp_path, slave_factory=fake_factory, progress=False)
    assert res.steps == 500 and res.sim_time_s == 0.5
    r = read_results(tmp_path / "results.h5")
    # recorded every 2 steps from t0, times are t0 + k·h exactly (integer counting)
    assert np.array_equal(r.time, np.arange(251) * 2 * 0.001)
    assert r.time[-1] == 0.5
    x = r["pantograph1.x"]
    assert x[-1] == pytest.approx(80.0 * 0.5, rel=1e-12)
    # the wind slave steps every 5th step: its value changes only every 5 steps (10 ms)
    w = r["wind.value"]
    assert np.all(np.diff(w[:-1:5]) != 0) and np.all(w[1::5][:-1] == w[2::5][: len(w[1::5]) - 1])
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["status"] == "completed" and m["seed"] == 3 and m["sim_time_s"] == 0.5
    assert m["wall_time_s"] > 0 and m["scenario"] == textwrap.dedent(BASE)
    # the stepping's own wall time (the benches' cost per step) is part of the run's
    assert 0 < m["stepping_wall_s"] < m["wall_time_s"]
    assert m["fmus"]["catenary"]["guid"] == "{guid-catenary}"
    assert m["fmus"]["catenary"]["build_options"]["counts"] == {"spans": 3}
    assert {"numpy", "scipy", "fmpy", "h5py"} <= set(m["versions"])
    s = json.loads((tmp_path / "summary.json").read_text())
    stats = s["pantographs"]["pantograph1"]
    assert tuple(stats) == pp.STATISTICS_KEYS
    # the summary is exactly the post-processing of the recorded signals
    filt = pp.filter_contact_force(r["pantograph1.contact_force"], 500.0)
    uplift, _ = r.matrix("catenary", "support_uplift")
    again = pp.contact_statistics(filt, x, [2, 3], 10.0, force_raw=r["pantograph1.contact_force"],
                                  uplift=uplift)
    # (newer pytest's approx refuses the list in `spans_evaluated`: compare it apart)
    assert stats["spans_evaluated"] == again["spans_evaluated"]
    numbers = [k for k in again if k != "spans_evaluated"]
    assert {k: stats[k] for k in numbers} == pytest.approx({k: again[k] for k in numbers})
    assert stats["spans_evaluated"] == [2, 3]


def test_csv_format_and_export(tmp_path):
    sc = scenario(BASE.replace("[record]", '[record]\nformat = "csv"'))
    run_scenario(sc, tmp_path / "csv", slave_factory=fake_factory, progress=False)
    run_scenario(scenario(), tmp_path / "h5", slave_factory=fake_factory, progress=False)
    export_csv(tmp_path / "h5" / "results.h5", tmp_path / "export.csv")
    a = read_results(tmp_path / "csv" / "results.csv")
    b = read_results(tmp_path / "export.csv")
    assert list(a.signals) == list(b.signals)
    for k in a.signals:
        assert np.array_equal(a[k], b[k])  # repr() of floats round-trips exactly


FAILING = BASE.replace("[fmus.wind]", "[fmus.wind]\n[fmus.failing]").replace(
    "[instances.wind]", "[instances.breaker]\nfmu = \"failing\"\nparameters = { fail_at = 0.2 }\n"
                        "[instances.wind]").replace('order = ["wind",', 'order = ["breaker", "wind",')


def test_failing_slave_stops_with_clear_error_and_keeps_results(tmp_path):
    sc = scenario(FAILING)
    with pytest.raises(SimulationError) as info:
        run_scenario(sc, tmp_path, slave_factory=fake_factory, progress=False)
    err = info.value
    text = str(err)
    assert (err.instance, err.function, err.time) == ("breaker", "fmi2DoStep", 0.2)
    assert text.count("wire tension became negative") == 1   # the FMU's message, once
    assert any("step from t = 0.199 s" in line for line in err.log_lines)  # the history is kept
    for piece in ("instance `breaker`", "fmi2DoStep", "t = 0.2 s", "returned fmi2Error",
                  "wire tension became negative at t = 0.2 s"):
        assert piece in text
    # the file written so far is complete and readable: rows t = 0 … 0.2 (every 2 ms); the step
    # starting at 0.2 failed
    r = read_results(tmp_path / "results.h5")
    assert r.time[-1] == 0.2 and r.time.size == 101
    assert r["pantograph1.x"].size == 101
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["status"] == "failed" and "fmi2DoStep" in m["error"]
    assert m["sim_time_s"] == pytest.approx(0.2, abs=1e-12)
    assert not (tmp_path / "summary.json").exists()


def test_failure_frees_every_slave():
    slaves = {"a": FakeSource("a"), "b": FailingSlave("b", fail_at=0.01)}
    ex = Execution(slaves, [], make_algorithm("jacobi", 0.01), stop_time=1.0)
    with pytest.raises(SimulationError):
        ex.run()
    for s in slaves.values():
        assert s.calls[-1] == ("free",)


def test_error_logged_in_initialisation_is_a_failure():
    slaves = {"b": FailingSlave("b", fail_in_init=True, message="dropper length negative")}
    ex = Execution(slaves, [], make_algorithm("jacobi", 0.01), stop_time=1.0)
    with pytest.raises(SimulationError) as info:
        ex.run()
    # one message: instance, call, when, how, and the FMU's own words, once
    assert str(info.value) == ("Simulation failed: instance `b`: fmi2ExitInitializationMode failed "
                               "in initialisation (the FMU logged an error): dropper length "
                               "negative")


class Picky(FakeSlave):
    """A local variable (not settable in any phase) and an FMU that ignores `gain`."""

    def __init__(self, name="picky"):
        super().__init__(name)
        self._declare("gain", "parameter", start=1.0)
        self._declare("hidden", "local", start=0.0)

    def set_real(self, vrs, values):
        keep = [(v, x) for v, x in zip(vrs, values) if v != self.variables["gain"].vr]
        super().set_real([v for v, _ in keep], [x for _, x in keep])


def test_parameter_that_cannot_be_set_is_reported():
    ex = Execution({"p": Picky("p")}, [], make_algorithm("jacobi", 0.1), stop_time=1.0,
                   parameters={"p": {"hidden": 2.0}})
    with pytest.raises(ScenarioError, match=r"`p.hidden` could not be set in either FMI phase "
                                            r"\(causality `local`"):
        ex.run()


def test_parameter_ignored_by_the_fmu_is_reported():
    ex = Execution({"p": Picky("p")}, [], make_algorithm("jacobi", 0.1), stop_time=1.0,
                   parameters={"p": {"gain": 2.0}})
    with pytest.raises(ScenarioError, match=r"`p.gain` was set to 2.0 but the FMU reports 1.0"):
        ex.run()


def test_parameters_set_in_the_right_phase():
    src = FakeSource("w")
    ex = Execution({"w": src}, [], make_algorithm("jacobi", 0.1), stop_time=0.2,
                   parameters={"w": {"amplitude": 3.0, "seed": 7, "label": "gusty"}})
    ex.run()
    phases = [c[0] for c in src.calls]
    # parameters (initial exact) are set before enterInitializationMode (FMI phase 1)
    assert phases.index("set_real") < phases.index("enter_initialization_mode")
    assert (src["amplitude"], src["seed"], src["label"]) == (3.0, 7, "gusty")


def test_recorder_uses_one_get_per_type_per_slave():
    src = FakeSource("w")
    gets = []
    orig = src.get

    def counting_get(type_, vrs):
        gets.append((type_, len(vrs)))
        return orig(type_, vrs)

    src.get = counting_get
    sigs = [("w", src.variables["value"]), ("w", src.variables["steps"]), ("w", src.variables["amplitude"])]
    writer = MemoryWriter(RecorderObserver.signal_list(sigs))
    ex = Execution({"w": src}, [], make_algorithm("jacobi", 0.1), stop_time=0.3,
                   observers=[RecorderObserver(sigs, writer)])
    ex.run()
    assert gets.count(("Real", 2)) == 4 and gets.count(("Integer", 1)) == 4  # t0 + 3 steps
    res = writer.results()
    assert res["w.steps"].tolist() == [0, 1, 2, 3]


CRASH = """
import sys, os
import numpy as np
from ocsim.cosim.results import HDF5Writer, Signal
w = HDF5Writer(sys.argv[1], [Signal("a", "x"), Signal("a", "n", "Integer"), Signal("a", "s", "String")],
               chunk_rows=10)
for k in range(35):
    w.append(0.1 * k, [float(k), k, f"s{k}"])
os._exit(3)   # hard crash: no close, no flush of the last 5 buffered rows
"""


def test_hdf5_survives_a_hard_crash(tmp_path):
    path = tmp_path / "crash.h5"
    proc = subprocess.run([sys.executable, "-c", CRASH, str(path)], capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    r = read_results(path)
    # 3 chunks of 10 rows were flushed before the crash; the 5 buffered rows are lost
    assert r.time.size == 30 and r["a.x"].tolist() == [float(k) for k in range(30)]
    assert r["a.s"][-1] == "s29" and r["a.n"][-1] == 29
    with h5py.File(path, "r") as f:  # also readable with plain h5py
        assert f["signals/a/x"].shape == (30,)


def test_hdf5_writer_keeps_no_written_chunks_in_memory(tmp_path):
    """The writer opens its file without a chunk cache: with h5py's default of 1 MiB per
    dataset every written chunk stayed in memory, and a run's RSS grew with its results (up
    to 1 MiB per signal; bench/long_run.py measured it). The rows still read back."""
    from ocsim.cosim.results import HDF5Writer, Signal

    path = tmp_path / "r.h5"
    w = HDF5Writer(path, [Signal("a", "x"), Signal("a", "s", "String")], chunk_rows=4)
    for k in range(10):
        w.append(0.1 * k, [float(k), f"s{k}"])
    for ds in (w._f["time"], w._dsets[0], w._dsets[1]):
        nslots, nbytes, w0 = ds.id.get_access_plist().get_chunk_cache()
        assert nbytes == 0, (ds.name, nbytes)
    w.close()
    r = read_results(path)
    assert r["a.x"].tolist() == [float(k) for k in range(10)] and r["a.s"][-1] == "s9"


def test_hdf5_writer_keeps_every_type_across_chunks_and_refuses_a_bad_row(tmp_path):
    """The writer's buffer by column type (Reals, Integers and Booleans in arrays, Strings in
    lists) gives back what was appended, in signal order, across chunk boundaries and the
    last partial chunk; an Integer out of int32's range is refused at its append (numpy's
    OverflowError), the rows before it kept and the writer usable."""
    from ocsim.cosim.results import HDF5Writer, Signal

    signals = [Signal("a", "n", "Integer"), Signal("a", "x"), Signal("a", "s", "String"),
               Signal("a", "b", "Boolean"), Signal("a", "y")]
    rows = [[k - 3, 0.1 * k, f"s{k}", k % 3 == 0, -float(k) / 7.0]
            for k in range(11)]
    path = tmp_path / "types.h5"
    w = HDF5Writer(path, signals, chunk_rows=4)
    for k, row in enumerate(rows[:6]):
        w.append(0.5 * k, row)
    with pytest.raises(OverflowError):
        w.append(99.0, [2 ** 40, 1.0, "bad", True, 1.0])
    for k, row in enumerate(rows[6:], start=6):
        w.append(0.5 * k, row)
    assert w.rows_written == 8                # two whole chunks written, 3 rows buffered
    w.close()
    r = read_results(path)
    assert r.time.tolist() == [0.5 * k for k in range(11)]
    for c, name in enumerate(["a.n", "a.x", "a.s", "a.b", "a.y"]):
        assert r[name].tolist() == [row[c] for row in rows], name
    assert r["a.n"].dtype == np.int32 and r["a.b"].dtype == np.bool_


def test_iterative_scenario_and_progress_bar(tmp_path, capsys):
    text = BASE.replace('algorithm = "gauss-seidel"', 'algorithm = "iterative"').replace(
        "[fmus.catenary]", "[algorithm_options]\nrtol = 1e-10\natol = 1e-12\n\n[fmus.catenary]")
    res = run_scenario(scenario(text), tmp_path, slave_factory=fake_factory, progress=True)
    assert res.counters["rollbacks"] >= 500  # at least one restore per step of the wire–pantograph loop
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["algorithm"] == "iterative" and m["algorithm_options"] == {"rtol": 1e-10, "atol": 1e-12}
    assert m["counters"]["max_iterations_used"] >= 2
    assert "500/500" in capsys.readouterr().err  # the tqdm bar reached the last step
