"""The recorder's variables are read in the exchange's get after a slave's step (one get per
slave, type and step), and give the same record as a recorder that reads every slave itself.

Glossary
    h        communication step [s]
    stride   the recorder records after every stride-th step (and at t0)
    m        a slave's step multiple (decimation)
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from ocsim.cosim.algorithm import Connection, make_algorithm
from ocsim.cosim.algorithm.connections import Exchange
from ocsim.cosim.execution import Execution
from ocsim.cosim.observers import RecorderObserver
from ocsim.cosim.results import MemoryWriter
from fakes import FakePantograph, FakeWire

H = 0.001
STOP = 0.03


class ReadsItself(RecorderObserver):
    """The recorder as before: every record is its own get per slave and type."""

    def _prepare(self, execution):
        self._exchange = None
        self._reads = [(execution.slaves[inst].reader(type_, vrs), None, cols.tolist())
                       for inst, type_, vrs, cols in self._plan]


def _system():
    slaves = {"wire": FakeWire(n_supports=3), "pantograph": FakePantograph()}
    pairs = [("wire", "contact_z", "pantograph", "wire_z"),
             ("wire", "contact_vz", "pantograph", "wire_vz"),
             ("pantograph", "contact_force", "wire", "contact_force")]
    conns = [Connection(a, slaves[a].variables[x], b, slaves[b].variables[y])
             for a, x, b, y in pairs]
    signals = [("pantograph", slaves["pantograph"].variables[n])
               for n in ("head_z", "contact_force", "in_contact")]
    signals += [("wire", slaves["wire"].variables[n])
                for n in ("support_uplift[2]", "contact_z", "support_uplift[3]")]
    return slaves, conns, signals


def _run(recorder_cls, algorithm, stride, multiples):
    slaves, conns, signals = _system()
    gets = collections.Counter()
    for name, slave in slaves.items():
        def counting(type_, vrs, _orig=slave.get, _name=name):
            gets[_name, type_] += 1
            return _orig(type_, vrs)
        slave.get = counting
    writer = MemoryWriter(RecorderObserver.signal_list(signals))
    alg = make_algorithm(algorithm, H, order=["wire", "pantograph"], step_multiples=multiples)
    ex = Execution(slaves, conns, alg, stop_time=STOP,
                   observers=[recorder_cls(signals, writer, stride)])
    ex.run()
    return writer.results(), gets


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "iterative"])
@pytest.mark.parametrize("stride, multiples", [(1, {}), (2, {}), (3, {"wire": 2})])
def test_recorded_values_equal_those_of_own_reads(algorithm, stride, multiples):
    if algorithm == "iterative" and multiples:
        multiples = {"wire": 2, "pantograph": 2}     # a loop shares one step multiple
    merged, _ = _run(RecorderObserver, algorithm, stride, multiples)
    own, _ = _run(ReadsItself, algorithm, stride, multiples)
    assert merged.time.tolist() == own.time.tolist()
    assert len(merged.time) == round(STOP / H) // stride + 1
    for name in own.signals:
        assert merged[name].tolist() == own[name].tolist(), name
        assert merged[name].dtype == own[name].dtype, name


def test_one_get_per_slave_type_and_step():
    """Gauss–Seidel, every step recorded: the exchange's gets are the only ones after t0."""
    _, merged = _run(RecorderObserver, "gauss-seidel", 1, {})
    _, own = _run(ReadsItself, "gauss-seidel", 1, {})
    steps = round(STOP / H)
    # pantograph: Real (contact_force with head_z) in one get, Boolean in_contact its own
    # type; wire: Real (contact_z, contact_vz with the uplifts) in one get
    assert merged["pantograph", "Real"] == own["pantograph", "Real"] - steps
    assert merged["wire", "Real"] == own["wire", "Real"] - steps
    assert merged["pantograph", "Boolean"] == own["pantograph", "Boolean"] == steps + 1


def test_a_set_after_the_read_makes_the_recorder_read_itself():
    """A set may change a direct-feedthrough output (the pantograph's contact force): values
    read before it are not handed on."""
    slaves, conns, signals = _system()
    for s in slaves.values():
        s.instantiate()
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        s.exit_initialization_mode()
    ex = Exchange(slaves, conns)
    vr = np.array([slaves["pantograph"].variables["head_z"].vr], dtype=np.uint32)
    handle = ex.request_reads("pantograph", "Real", vr, stride=2)
    ex.begin_step(1)                        # not a multiple of 2: not read
    ex.refresh("pantograph")
    assert ex.requested_values(handle) is None
    ex.begin_step(2)
    ex.refresh("wire")
    ex.refresh("pantograph")
    assert ex.requested_values(handle).tolist() == [slaves["pantograph"]["head_z"]]
    ex.push("pantograph", ex.gather("pantograph"))
    assert ex.requested_values(handle) is None
