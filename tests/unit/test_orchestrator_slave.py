"""The FMPy adapter on a tiny pythonfmu probe FMU built into a temporary folder, and fakes.

The probe (module ``ocsim_orch_probe``, a name no other FMU uses -- FMI-NOTES point 1) has
parameters gain (tunable), fail_at, fail_in_init, label; inputs u[1..3]; outputs y[i] = gain·u[i]
updated at each step, count (Integer) and active (Boolean). It fails a step at t ≥ fail_at
(logs an error, returns False) and logs an error in exit_initialization_mode when
fail_in_init is set (returning normally, as pythonfmu hooks do).
"""

import logging
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from ocsim.cosim.algorithm import Connection, make_algorithm
from ocsim.cosim.errors import SimulationError
from ocsim.cosim.execution import Execution
from ocsim.cosim.observers import RecorderObserver
from ocsim.cosim.results import MemoryWriter
from ocsim.cosim.fmu_file import describe_fmu
from ocsim.line.scenario import parse_scenario
from fakes import FakeSource
from ocsim.cosim.fmpy_slave import FMPySlave

PROBE = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status


class OcsimOrchProbe(Fmi2Slave):
    """Probe FMU for the orchestrator tests: y[i] = gain * u[i] at each step."""

    author = "ocsim"
    description = "orchestrator test probe"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain = 2.0
        self.fail_at = 1.0e9
        self.fail_in_init = False
        self.label = "probe"
        self.u = [0.0, 0.0, 0.0]
        self.y = [0.0, 0.0, 0.0]
        self.count = 0
        self.active = False
        P, F, T = Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Variability.tunable
        self.register_variable(Real("gain", causality=P, variability=T, description="[-] gain"))
        self.register_variable(Real("fail_at", causality=P, variability=F, description="[s] fail"))
        self.register_variable(Boolean("fail_in_init", causality=P, variability=F,
                                       description="[-] fail in init"))
        self.register_variable(String("label", causality=P, variability=F, description="[-] label"))
        for i in range(3):
            self.register_variable(Real(f"u[{i + 1}]", causality=Fmi2Causality.input,
                                        getter=(lambda i=i: self.u[i]),
                                        setter=(lambda v, i=i: self.u.__setitem__(i, v)),
                                        description=f"[m] input {i + 1}"))
            self.register_variable(Real(f"y[{i + 1}]", causality=Fmi2Causality.output,
                                        getter=(lambda i=i: self.y[i]),
                                        setter=(lambda v, i=i: self.y.__setitem__(i, v)),
                                        initial=Fmi2Initial.exact, description=f"[m] output {i + 1}"))
        self.register_variable(Integer("count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="[-] steps"))
        self.register_variable(Boolean("active", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="[-] stepped"))

    def exit_initialization_mode(self):
        self.log("probe initialised", Fmi2Status.ok)
        if self.fail_in_init:
            self.log("initialisation failed: `fail_in_init` is set", Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at:
            self.log(f"probe failing at t = {current_time}", Fmi2Status.error)
            return False
        self.log(f"step t = {current_time}", Fmi2Status.ok)
        self.y = [self.gain * v for v in self.u]
        self.count += 1
        self.active = True
        return True
'''


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    src = tmp_path_factory.mktemp("probe_src") / "ocsim_orch_probe.py"
    src.write_text(PROBE)
    dest = tmp_path_factory.mktemp("probe_fmu")
    proc = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(src), "-d", str(dest),
                           "--no-external-tool", "--handle-state"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return dest / "OcsimOrchProbe.fmu"


def started(path, name, **params):
    s = FMPySlave(path, name)
    s.instantiate()
    s.setup_experiment(0.0)
    for k, v in params.items():
        s.set(s.variables[k].base_type, [s.variables[k].vr], [v])
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s


def vrs(s, names):
    return np.array([s.variables[n].vr for n in names], dtype=np.uint32)


def test_vectorised_get_set_of_every_type(probe_fmu):
    s = started(probe_fmu, "probe_a", gain=3.0, label="hello")
    calls = []
    real_call = s._call
    s._call = lambda fn, *a: (calls.append(fn), real_call(fn, *a))[1]
    u, y = vrs(s, ["u[1]", "u[2]", "u[3]"]), vrs(s, ["y[1]", "y[2]", "y[3]"])
    s.set_real(u, [1.0, 2.0, 3.0])
    s.do_step(0.0, 0.1)
    assert s.get_real(y).tolist() == [3.0, 6.0, 9.0]
    assert calls == ["fmi2SetReal", "fmi2DoStep", "fmi2GetReal"]  # one call per vector
    assert s.get_integer(vrs(s, ["count"])).tolist() == [1]
    assert s.get_boolean(vrs(s, ["active"])).tolist() == [True]
    assert s.get_string(vrs(s, ["label"])) == ["hello"]
    s.terminate()
    s.free()


def test_prepared_reads_and_writes_equal_get_and_set(probe_fmu):
    """Slave.reader / Slave.writer (the exchange's and recorder's calls): the same values as
    get/set, a new array at every read. (A failing prepared call raises as a failing
    fmi2DoStep does: test_failed_step_raises_with_instance_call_time_and_messages steps on
    the prepared path from the second step; a bad value reference is fmi2Fatal in pythonfmu,
    which leaves the instance unfreeable: not tested in this process.)"""
    s = started(probe_fmu, "probe_rw", gain=3.0)
    u, y = vrs(s, ["u[1]", "u[2]", "u[3]"]), vrs(s, ["y[1]", "y[2]", "y[3]"])
    write, read = s.writer("Real", u), s.reader("Real", y)
    count, active = s.reader("Integer", vrs(s, ["count"])), s.reader("Boolean", vrs(s, ["active"]))
    for k, values in enumerate(([1.0, 2.0, 3.0], [0.5, -1.0, 4.0], [7.0, 8.0, 9.0])):
        write(np.array(values))
        s.do_step(0.1 * k, 0.1)
        first = read()
        assert first.tolist() == s.get_real(y).tolist() == [3.0 * v for v in values]
        assert read() is not first and first.dtype == np.float64
        assert count().tolist() == s.get_integer(vrs(s, ["count"])).tolist() == [k + 1]
        got = active()
        assert got.dtype == bool and got.tolist() == [True]
    assert s.reader("String", vrs(s, ["label"]))() == ["probe"]
    s.terminate()
    s.free()


def test_prepared_calls_keep_the_interpreter_lock(probe_fmu):
    """The prepared calls (and fmi2DoStep from the second step on) call the FMU's functions
    through PYFUNCTYPE prototypes: the interpreter lock is not handed to the pythonfmu FMU and
    back at every call. The same address and signature as FMPy's CDLL functions."""
    import ctypes

    s = started(probe_fmu, "probe_gil", gain=2.0)
    u, y = vrs(s, ["u[1]", "u[2]", "u[3]"]), vrs(s, ["y[1]", "y[2]", "y[3]"])
    write, read = s.writer("Real", u), s.reader("Real", y)
    for k in range(3):
        write(np.array([1.0, 2.0, 3.0]) * (k + 1))
        s.do_step(0.1 * k, 0.1)
        assert read().tolist() == [2.0 * v * (k + 1) for v in (1.0, 2.0, 3.0)]
    for name in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"):
        raw, cdll = s._raw_function(name), s._fmu._functions[name]
        assert raw._flags_ & ctypes._FUNCFLAG_PYTHONAPI and not cdll._flags_ & ctypes._FUNCFLAG_PYTHONAPI
        assert ctypes.cast(raw, ctypes.c_void_p).value == ctypes.cast(cdll, ctypes.c_void_p).value
        assert list(raw.argtypes) == list(cdll.argtypes) and raw.restype == cdll.restype
    s.terminate()
    s.free()


def test_fmu_messages_go_to_logging_per_instance(probe_fmu, caplog):
    with caplog.at_level(logging.INFO, logger="ocsim.fmu"):
        s = started(probe_fmu, "probe_log")
        s.do_step(0.0, 0.1)
    records = [r for r in caplog.records if r.name == "ocsim.fmu.probe_log"]
    assert [r.getMessage() for r in records] == ["[OK] logAll: probe initialised",
                                                 "[OK] logAll: step t = 0.0"]
    assert s.last_log_lines[-1] == "[OK] logAll: step t = 0.0"
    s.terminate()
    s.free()


def test_failed_step_raises_with_instance_call_time_and_messages(probe_fmu):
    s = started(probe_fmu, "probe_fail", fail_at=0.2)
    s.do_step(0.0, 0.1)
    s.do_step(0.1, 0.1)
    with pytest.raises(SimulationError) as info:
        s.do_step(0.2, 0.1)
    e = info.value
    assert (e.instance, e.function, e.time) == ("probe_fail", "fmi2DoStep", 0.2)
    assert e.status == 2  # pythonfmu reports a False do_step as fmi2Discard
    text = str(e)
    assert any("step t = 0.1" in line for line in e.log_lines)   # the history is kept
    for piece in ("`probe_fail`", "fmi2DoStep", "t = 0.2 s", "returned fmi2Discard",
                  ": probe failing at t = 0.2"):
        assert piece in text
    s.terminate()
    s.free()


def test_error_logged_in_exit_initialization_is_a_failure(probe_fmu):
    s = FMPySlave(probe_fmu, "probe_init")
    s.instantiate()
    s.setup_experiment(0.0)
    s.set_boolean(vrs(s, ["fail_in_init"]), [True])
    s.enter_initialization_mode()
    with pytest.raises(SimulationError, match=r"fmi2ExitInitializationMode failed in "
                                              r"initialisation \(the FMU logged an error\): "
                                              r"initialisation failed: `fail_in_init` is set$"):
        s.exit_initialization_mode()
    s.free()


def test_state_rollback_is_bit_identical(probe_fmu):
    s = started(probe_fmu, "probe_state")
    u, y = vrs(s, ["u[1]", "u[2]", "u[3]"]), vrs(s, ["y[1]", "y[2]", "y[3]"])
    s.set_real(u, [0.1, 0.2, 0.3])
    s.do_step(0.0, 0.1)
    state = s.get_state()
    s.set_real(u, [1 / 3, 2 / 7, 3 / 11])
    s.do_step(0.1, 0.1)
    first = s.get_real(y)
    s.set_state(state)
    assert s.get_integer(vrs(s, ["count"])).tolist() == [1]
    s.set_real(u, [1 / 3, 2 / 7, 3 / 11])
    s.do_step(0.1, 0.1)
    assert np.array_equal(first, s.get_real(y))
    s.free_state(state)
    s.terminate()
    s.free()


def test_probe_in_an_execution_and_a_scenario(probe_fmu, tmp_path):
    desc = describe_fmu(probe_fmu)
    assert desc.guid and desc.can_get_and_set_state and "u[3]" in desc.variables
    sc = parse_scenario(textwrap.dedent(f"""
        [simulation]
        stop_time = 1.0
        step_size = 0.1
        [fmus.probe]
        path = "{probe_fmu}"
        [instances.p1]
        fmu = "probe"
        parameters = {{ gain = 4.0 }}
        [instances.p2]
        fmu = "probe"
        [[connections]]
        from = "p1.y[*]"
        to = "p2.u[*]"
        [record]
        signals = ["p*.y[1]", "p1.count"]
    """))
    slaves = {n: FMPySlave(probe_fmu, n) for n in sc.instances}
    src = FakeSource("src", amplitude=1.0, frequency=0.25)
    slaves["src"] = src
    conns = sc.connections + [Connection("src", src.variables["value"], "p1", sc.variables("p1")["u[1]"])]
    writer = MemoryWriter(RecorderObserver.signal_list(sc.record))
    ex = Execution(slaves, conns, make_algorithm("gauss-seidel", 0.1, order=["src", "p1", "p2"]),
                   stop_time=1.0, parameters={n: i.parameters for n, i in sc.instances.items()},
                   observers=[RecorderObserver(sc.record, writer)])
    ex.run()
    r = writer.results()
    assert r.time.tolist() == [0.1 * k for k in range(11)]
    # Gauss–Seidel src → p1 → p2: within a step each sees the other's value at t_{k+1}
    expected = 4.0 * np.sin(2 * np.pi * 0.25 * r.time[1:])
    assert r["p1.y[1]"][1:] == pytest.approx(expected, rel=1e-14)  # same arithmetic, rounding only
    assert r["p2.y[1]"].tolist() == (2.0 * r["p1.y[1]"]).tolist()  # default gain 2, exact
    assert r["p1.count"].tolist() == list(range(11))
