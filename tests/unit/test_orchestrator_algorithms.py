"""Master algorithms with fake slaves: coupling error order, rollback, decimation, integer time.

Glossary
--------
m_w, k_w, c_w   wire (catenary stand-in) mass [kg], stiffness [N/m], damping [N·s/m]
m_p, k_p, c_p   pantograph mass, stiffness, damping; F0 static uplift [N]
k_c             penalty contact stiffness [N/m];  F = k_c (y − z) contact force [N]
x = (z, ż, y, ẏ) monolithic state; x' = A x + b
h               communication step [s]; T end time [s]
"""

import numpy as np
import pytest
import scipy.linalg

from ocsim.cosim.algorithm import Connection, make_algorithm, time_grid
from ocsim.cosim.errors import CouplingError, ScenarioError, SimulationError
from fakes import FailingSlave, FakePantograph, FakeSource, FakeWire

P = dict(m_w=10.0, k_w=2000.0, c_w=5.0, m_p=8.0, k_p=100.0, c_p=20.0, F0=100.0, k_c=2.0e3)
T = 0.2


def connect(slaves, *pairs):
    out = []
    for src, tgt in pairs:
        s_inst, s_var = src.split(".")
        t_inst, t_var = tgt.split(".")
        out.append(Connection(s_inst, slaves[s_inst].variables[s_var],
                              t_inst, slaves[t_inst].variables[t_var]))
    return out


def start(algorithm, slaves, connections):
    algorithm.setup(slaves, connections)
    for s in slaves.values():
        s.instantiate()
        s.setup_experiment(algorithm.start_time)
        s.enter_initialization_mode()
    algorithm.initialize()
    return algorithm


def coupled(name, h, **options):
    slaves = {
        "wire": FakeWire(m=P["m_w"], k=P["k_w"], c=P["c_w"]),
        "pantograph": FakePantograph(m=P["m_p"], k=P["k_p"], c=P["c_p"], F0=P["F0"], kc=P["k_c"]),
    }
    conns = connect(slaves, ("wire.contact_z", "pantograph.wire_z"),
                    ("wire.contact_vz", "pantograph.wire_vz"),
                    ("pantograph.contact_force", "wire.contact_force"))
    return start(make_algorithm(name, h, **options), slaves, conns), slaves


def run_force(name, h, **options):
    alg, slaves = coupled(name, h, **options)
    force = [slaves["pantograph"]["contact_force"]]
    for _ in range(alg.steps_until(T)):
        alg.step()
        force.append(slaves["pantograph"]["contact_force"])
    return np.array(force), alg


def monolithic_A():
    m_w, k_w, c_w, m_p, k_p, c_p, F0, k_c = (P[k] for k in
                                              "m_w k_w c_w m_p k_p c_p F0 k_c".split())
    A = np.array([[0, 1, 0, 0],
                  [-(k_w + k_c) / m_w, -c_w / m_w, k_c / m_w, 0],
                  [0, 0, 0, 1],
                  [k_c / m_p, 0, -(k_p + k_c) / m_p, -c_p / m_p]])
    b = np.array([0, 0, 0, F0 / m_p])
    return A, b


def exact_force(h):
    """Closed form x(t) = exp(A t) x0 (+ forcing via the augmented matrix), x0 = 0."""
    A, b = monolithic_A()
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A, b
    E = scipy.linalg.expm(M * h)
    x, out = np.array([0, 0, 0, 0, 1.0]), []
    for _ in range(int(round(T / h)) + 1):
        out.append(P["k_c"] * (x[2] - x[0]))
        x = E @ x
    return np.array(out)


def trapezoidal_force(h):
    """Monolithic trapezoidal rule (I − hA/2) x₁ = (I + hA/2) x₀ + h b."""
    A, b = monolithic_A()
    I = np.eye(4)
    x, out = np.zeros(4), []
    for _ in range(int(round(T / h)) + 1):
        out.append(P["k_c"] * (x[2] - x[0]))
        x = np.linalg.solve(I - h / 2 * A, (I + h / 2 * A) @ x + h * b)
    return np.array(out)


STEPS = [1e-3, 5e-4, 2.5e-4]


@pytest.mark.parametrize("name", ["jacobi", "gauss-seidel"])
def test_explicit_coupling_is_first_order(name):
    errors = [np.max(np.abs(run_force(name, h)[0] - exact_force(h))) for h in STEPS]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # first order: halving h halves the error; ±0.15 covers the pre-asymptotic 2.04 seen at 1 ms
    assert ratios == pytest.approx([2.0, 2.0], abs=0.15)
    # and the error is not trivially small (the test could fail): > 0.1 N at 1 ms on ~155 N
    assert errors[0] > 0.1


def test_gauss_seidel_halves_the_jacobi_error():
    h = 5e-4
    e_j = np.max(np.abs(run_force("jacobi", h)[0] - exact_force(h)))
    e_gs = np.max(np.abs(run_force("gauss-seidel", h)[0] - exact_force(h)))
    # GS uses one fresh input instead of two lagged ones: about half the error (0.49 measured)
    assert e_gs / e_j == pytest.approx(0.5, abs=0.05)


def test_iterative_reproduces_the_monolithic_solution():
    h = 5e-4
    force, alg = run_force("iterative", h, rtol=1e-10, atol=1e-12)
    # converged to rtol 1e-10 on ~155 N each step, 400 steps: 1e-6 N is 100× that accumulation
    assert np.max(np.abs(force - trapezoidal_force(h))) < 1e-6
    assert alg.counters["rollbacks"] > 0 and alg.counters["max_iterations_used"] >= 2


def test_iterative_error_is_second_order():
    errors = [np.max(np.abs(run_force("iterative", h, rtol=1e-11, atol=1e-12)[0] - exact_force(h)))
              for h in STEPS]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # trapezoidal rule: ratio 4 under halving (3.9999 measured); 0.1 is generous
    assert ratios == pytest.approx([4.0, 4.0], abs=0.1)


def test_iterative_not_converging_raises_coupling_error():
    alg, _ = coupled("iterative", 1e-3, rtol=1e-14, atol=1e-16, max_iterations=2)
    with pytest.raises(CouplingError) as info:
        alg.step()
    text = str(info.value)
    assert "not converged after 2 iterations" in text
    assert "pantograph." in text or "wire." in text
    assert info.value.time == 0.0


def test_iterative_with_relaxation_converges_to_same_answer():
    h = 5e-4
    f1, _ = run_force("iterative", h, rtol=1e-11, atol=1e-12)
    f2, alg = run_force("iterative", h, rtol=1e-11, atol=1e-12, relaxation=0.7, max_iterations=200)
    # same fixed point, different iteration path: agree to the convergence tolerance scale
    assert np.max(np.abs(f1 - f2)) < 1e-6
    assert alg.counters["max_iterations_used"] > 3


def test_rollback_restores_bit_identical_state():
    alg, slaves = coupled("gauss-seidel", 1e-3)
    for _ in range(10):
        alg.step()
    wire = slaves["wire"]
    state = wire.get_state()
    wire.set_real([wire.variables["contact_force"].vr], [123.0])
    wire.do_step(alg.time, 1e-3)
    first = wire.get_real([wire.variables["contact_z"].vr, wire.variables["contact_vz"].vr])
    wire.set_state(state)
    wire.set_real([wire.variables["contact_force"].vr], [123.0])
    wire.do_step(alg.time, 1e-3)
    second = wire.get_real([wire.variables["contact_z"].vr, wire.variables["contact_vz"].vr])
    assert np.array_equal(first, second)  # bit-identical, not approximately equal
    wire.set_state(state)
    wire.set_real([wire.variables["contact_force"].vr], [124.0])
    wire.do_step(alg.time, 1e-3)
    assert not np.array_equal(first, wire.get_real([wire.variables["contact_z"].vr]))


def test_initial_exchange_makes_inputs_consistent_at_t0():
    slaves = {"wire": FakeWire(z0=0.01), "pantograph": FakePantograph(y0=0.015)}
    conns = connect(slaves, ("wire.contact_z", "pantograph.wire_z"),
                    ("pantograph.contact_force", "wire.contact_force"))
    start(make_algorithm("jacobi", 1e-3), slaves, conns)
    w, p = slaves["wire"], slaves["pantograph"]
    assert p["wire_z"] == w["contact_z"] == 0.01
    assert w["contact_force"] == p["contact_force"]
    assert p["contact_force"] == pytest.approx(5.0e4 * (0.015 - 0.01))  # k_c (y0 − z0)
    assert all(s.calls[-1][0] != "enter_initialization_mode" for s in slaves.values())


def test_init_order_decides_exit_initialization_order():
    for init_order in (["wire", "pantograph"], ["pantograph", "wire"]):
        slaves = {"wire": FakeWire(), "pantograph": FakePantograph()}
        conns = connect(slaves, ("wire.contact_z", "pantograph.wire_z"),
                        ("pantograph.contact_force", "wire.contact_force"))
        seq = []
        for s in slaves.values():
            s.exit_initialization_mode = (lambda f, n: (lambda: (seq.append(n), f())[1]))(
                s.exit_initialization_mode, s.name)
        start(make_algorithm("gauss-seidel", 1e-3, order=["pantograph", "wire"],
                             init_order=init_order), slaves, conns)
        assert seq == init_order


def test_gauss_seidel_order_is_followed():
    orders = {}
    for order in (["wire", "pantograph"], ["pantograph", "wire"]):
        alg, slaves = coupled("gauss-seidel", 1e-3, order=order)
        seq = []
        for s in slaves.values():
            s.do_step = (lambda f, n: (lambda t, h: (seq.append(n), f(t, h))[1]))(s.do_step, s.name)
        for _ in range(10):
            alg.step()
        assert seq == order * 10
        orders[tuple(order)] = slaves["wire"]["contact_z"]
    # pantograph first: the wire sees F at t_{k+1} and runs one step ahead of wire-first order
    assert orders[("wire", "pantograph")] < orders[("pantograph", "wire")]


def test_decimation_steps_the_slow_slave_every_nth_step():
    h, m = 0.01, 4
    slaves = {"wind": FakeSource(amplitude=2.0, frequency=3.0), "sink": FailingSlave(fail_at=np.inf)}
    conns = connect(slaves, ("wind.value", "sink.u"))
    alg = start(make_algorithm("jacobi", h, step_multiples={"wind": m}), slaves, conns)
    seen = []
    for _ in range(12):
        alg.step()
        seen.append(slaves["sink"]["y"])
    wind_steps = [c for c in slaves["wind"].calls if c[0] == "do_step"]
    assert [c[1] for c in wind_steps] == [0.0, 4 * h, 8 * h]
    assert all(c[2] == m * h for c in wind_steps)
    assert len([c for c in slaves["sink"].calls if c[0] == "do_step"]) == 12
    # the sink's input is held between wind steps: the wind's value at t = 4h, 8h, 12h
    expected = [2.0 * np.sin(2 * np.pi * 3.0 * j * m * h) for j in (1, 2, 3)]
    assert seen[0] == 0.0  # step 0 of the sink sees the wind at t0
    assert seen[1:5] == [expected[0]] * 4
    assert seen[5:9] == [expected[1]] * 4


def test_integer_time_reaches_stop_exactly():
    h, n = 0.1, 1000
    slaves = {"wind": FakeSource()}
    alg = start(make_algorithm("gauss-seidel", h), slaves, [])
    assert alg.steps_until(100.0) == n
    times = [alg.step() for _ in range(n)]
    assert times[-1] == 100.0
    assert np.array_equal(times, time_grid(0.0, h, n)[1:])
    accumulated = 0.0
    for _ in range(n):
        accumulated += h
    assert accumulated != 100.0  # the reason for integer counting: the sum drifts
    assert [c[1] for c in slaves["wind"].calls if c[0] == "do_step"][-1] == 999 * h


def test_stop_time_must_be_a_whole_number_of_steps():
    alg = make_algorithm("jacobi", 0.3)
    with pytest.raises(ScenarioError, match="must be a whole number"):
        alg.steps_until(1.0)


def test_failures_of_all_slaves_in_a_step_are_collected():
    slaves = {"a": FailingSlave("a", fail_at=0.05, message="dropper 3 slack"),
              "b": FailingSlave("b", fail_at=0.05, message="negative tension"),
              "ok": FakeSource("ok")}
    alg = start(make_algorithm("jacobi", 0.01), slaves, [])
    for _ in range(5):
        alg.step()
    with pytest.raises(SimulationError) as info:
        alg.step()
    err = info.value
    assert [f.instance for f in err.failures] == ["a", "b"]
    text = str(err)
    for piece in ("`a`", "`b`", "fmi2DoStep", "t = 0.05 s", "dropper 3 slack", "negative tension",
                  "returned fmi2Error"):
        assert piece in text


def test_unknown_algorithm_suggests():
    with pytest.raises(ScenarioError, match="did you mean `gauss-seidel`"):
        make_algorithm("gauss_seidel", 1e-3)


def test_iterative_needs_state_support():
    slaves = {"wire": FakeWire(), "pantograph": FakePantograph()}
    slaves["wire"].can_get_and_set_state = False
    conns = connect(slaves, ("wire.contact_z", "pantograph.wire_z"),
                    ("pantograph.contact_force", "wire.contact_force"))
    with pytest.raises(ScenarioError, match="canGetAndSetFMUstate"):
        make_algorithm("iterative", 1e-3).setup(slaves, conns)
