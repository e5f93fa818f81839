"""Fake slaves for tests of the master without FMUs (pure Python, same contract and failure
behaviour as :class:`ocsim.cosim.fmpy_slave.FMPySlave`): linear "wire" and "pantograph"
oscillators integrated with the trapezoidal rule (see :class:`FakeWire`), a time-signal source,
and a slave that fails at a chosen time."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from ocsim.cosim.errors import OrchestratorError, SimulationError, status_label
from ocsim.cosim.slave import ERROR, OK, LogBook, Slave
from ocsim.cosim.variables import Variable

class FakeSlave(Slave):
    """Pure-Python slave with the same contract and failure behaviour as :class:`FMPySlave`.

    Subclasses declare variables with :meth:`_declare` in ``__init__`` and override
    :meth:`_on_exit_initialization`, :meth:`_on_inputs_changed` (direct feedthrough) and
    :meth:`_step`. Values live in ``self.values`` (vr → value); any additional internal state
    must live in ``self.internal`` (a dict) so that :meth:`get_state` captures it.
    ``calls`` records the lifecycle calls for tests: ``("do_step", t, h)``, ...
    """

    can_get_and_set_state = True

    def __init__(self, name: str):
        self.name = name
        self.variables: dict[str, Variable] = {}
        self.values: dict[int, Any] = {}
        self.internal: dict[str, Any] = {}
        self.calls: list[tuple] = []
        self._log = LogBook(name)
        self._mode = "created"
        self._time: float | None = None

    # declaration helpers
    def _declare(self, name, causality, type_="Real", start=None, variability=None):
        if variability is None:
            variability = {"parameter": "fixed"}.get(causality, "continuous" if type_ == "Real" else "discrete")
        vr = len(self.variables)
        var = Variable(name, vr, causality, type_, variability, start=start)
        self.variables[name] = var
        self.values[vr] = start if start is not None else {"Real": 0.0, "Integer": 0,
                                                            "Boolean": False, "String": ""}[type_]
        return var

    def __getitem__(self, name):
        return self.values[self.variables[name].vr]

    def __setitem__(self, name, value):
        self.values[self.variables[name].vr] = value

    def log(self, status: int, message: str, category: str = "") -> None:
        """Log as an FMU would (routed to ``ocsim.fmu.<name>``)."""
        self._log.add(status, category or f"logStatus{status_label(status).capitalize()}", message)

    @property
    def last_log_lines(self):
        return tuple(self._log.lines)

    def _require(self, function, *modes):
        if self._mode not in modes:
            raise OrchestratorError(
                f"{function} called on fake slave `{self.name}` in mode `{self._mode}`, "
                f"allowed in {modes}"
            )

    # lifecycle
    def instantiate(self):
        self._require("instantiate", "created")
        self.calls.append(("instantiate",))
        self._mode = "instantiated"

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._require("setup_experiment", "instantiated")
        self.calls.append(("setup_experiment", start_time, stop_time))
        self.internal["start_time"] = start_time

    def enter_initialization_mode(self):
        self._require("enter_initialization_mode", "instantiated")
        self.calls.append(("enter_initialization_mode",))
        self._mode = "initialization"

    def exit_initialization_mode(self):
        self._require("exit_initialization_mode", "initialization")
        self.calls.append(("exit_initialization_mode",))
        try:
            self._on_exit_initialization()
        except Exception as exc:  # as a pythonfmu slave does: log and fail
            self.log(ERROR, f"{type(exc).__name__}: {exc}")
            self._mode = "error"
            raise SimulationError(self.name, "fmi2ExitInitializationMode", ERROR, None,
                                  self.last_log_lines) from exc
        self._mode = "step"

    def do_step(self, t, h):
        self._require("do_step", "step")
        self.calls.append(("do_step", t, h))
        self._time = t
        try:
            ok = self._step(t, h)
        except Exception as exc:  # noqa: BLE001 -- model error becomes a failed step
            self.log(ERROR, f"{type(exc).__name__}: {exc}")
            ok = False
        if not ok:
            self._mode = "error"
            raise SimulationError(self.name, "fmi2DoStep", ERROR, t, self.last_log_lines)
        return OK

    def terminate(self):
        self.calls.append(("terminate",))
        if self._mode in ("step", "initialization"):
            self._mode = "terminated"

    def free(self):
        self.calls.append(("free",))
        self._mode = "freed"

    # values
    def _get(self, vrs, dtype):
        self._require("get", "instantiated", "initialization", "step", "error", "terminated")
        return np.array([self.values[int(v)] for v in np.asarray(vrs).ravel()], dtype=dtype)

    def _set(self, vrs, values):
        self._require("set", "instantiated", "initialization", "step")
        vrs = np.asarray(vrs).ravel()
        values = list(values)
        if len(values) != vrs.size:
            raise ValueError(f"{vrs.size} value references but {len(values)} values")
        for vr, value in zip(vrs, values):
            self.values[int(vr)] = value.item() if isinstance(value, np.generic) else value
        self._on_inputs_changed()

    def get_real(self, vrs):
        return self._get(vrs, np.float64)

    def set_real(self, vrs, values):
        self.calls.append(("set_real", tuple(int(v) for v in np.asarray(vrs).ravel())))
        self._set(vrs, [float(v) for v in np.asarray(values, dtype=float).ravel()])

    def get_integer(self, vrs):
        return self._get(vrs, np.int32)

    def set_integer(self, vrs, values):
        self._set(vrs, [int(v) for v in np.asarray(values).ravel()])

    def get_boolean(self, vrs):
        return self._get(vrs, bool)

    def set_boolean(self, vrs, values):
        self._set(vrs, [bool(v) for v in np.asarray(values).ravel()])

    def get_string(self, vrs):
        return [str(self.values[int(v)]) for v in np.asarray(vrs).ravel()]

    def set_string(self, vrs, values):
        self._set(vrs, [str(v) for v in values])

    # state: a deep copy of values and internal state (bit-identical restore)
    def get_state(self):
        self.calls.append(("get_state",))
        return copy.deepcopy((self.values, self.internal))

    def set_state(self, state):
        self.calls.append(("set_state",))
        values, internal = copy.deepcopy(state)
        self.values, self.internal = values, internal

    # model hooks
    def _on_exit_initialization(self) -> None:
        pass

    def _on_inputs_changed(self) -> None:
        pass

    def _step(self, t: float, h: float) -> bool:
        return True


def _trapezoid_step(A: np.ndarray, B: np.ndarray, x: np.ndarray, u0, u1, h: float) -> np.ndarray:
    """One trapezoidal step of x' = A x + B u with u linear between u0 and u1.

    (I − h/2 A) x₁ = (I + h/2 A) x₀ + h/2 B (u0 + u1)  -- the Newmark average-acceleration
    rule for a linear oscillator written in first-order form.
    """
    n = A.shape[0]
    lhs = np.eye(n) - 0.5 * h * A
    rhs = (np.eye(n) + 0.5 * h * A) @ x + 0.5 * h * (B @ (np.asarray(u0) + np.asarray(u1)))
    return np.linalg.solve(lhs, rhs)


class FakeWire(FakeSlave):
    """Linear stand-in of the catenary at the contact point: m z̈ = −k z − c ż + F.

    Input ``contact_force`` (F, N, upward); outputs ``contact_z`` (m) and ``contact_vz`` (m/s).
    Integrated with the trapezoidal rule where the force at the start of the step is the input of
    the previous step (remembered in the state; at t0 the input at exit_initialization_mode) and the force at the end is the current input;
    so a converged iterative coupling reproduces exactly the monolithic trapezoidal solution of
    the coupled system, and Jacobi/Gauss–Seidel differ from it by the coupling error only.
    Parameters ``m``, ``k``, ``c``, ``z0``, ``vz0``. With ``n_supports`` > 0 it also has outputs
    ``support_uplift[j]`` = ``uplift_ratio[j]``·z (a stand-in for the steady-arm uplift).
    """

    def __init__(self, name="wire", m=10.0, k=2000.0, c=5.0, z0=0.0, vz0=0.0, n_supports=0):
        super().__init__(name)
        for pname, val in dict(m=m, k=k, c=c, z0=z0, vz0=vz0).items():
            self._declare(pname, "parameter", start=float(val))
        self._declare("contact_force", "input", start=0.0)
        self._declare("contact_z", "output", start=float(z0))
        self._declare("contact_vz", "output", start=float(vz0))
        self.n_supports = n_supports
        for j in range(1, n_supports + 1):
            self._declare(f"uplift_ratio[{j}]", "parameter", start=1.0 / j)
            self._declare(f"support_uplift[{j}]", "output", start=0.0)

    def _outputs(self, z):
        for j in range(1, self.n_supports + 1):
            self[f"support_uplift[{j}]"] = float(self[f"uplift_ratio[{j}]"] * z)

    def _on_exit_initialization(self):
        if self["m"] <= 0:
            raise ValueError(f"`m` must be > 0, got {self['m']}")
        self.internal["x"] = np.array([self["z0"], self["vz0"]])
        self.internal["u_prev"] = self["contact_force"]  # force at t0 (after initial exchange)
        self["contact_z"], self["contact_vz"] = float(self["z0"]), float(self["vz0"])

    def _step(self, t, h):
        m, k, c = self["m"], self["k"], self["c"]
        A = np.array([[0.0, 1.0], [-k / m, -c / m]])
        B = np.array([[0.0], [1.0 / m]])
        u1 = self["contact_force"]
        x = _trapezoid_step(A, B, self.internal["x"], [self.internal["u_prev"]], [u1], h)
        self.internal["x"], self.internal["u_prev"] = x, u1
        self["contact_z"], self["contact_vz"] = float(x[0]), float(x[1])
        self._outputs(float(x[0]))
        return True


class FakePantograph(FakeSlave):
    """Linear one-mass pantograph with penalty contact (no loss of contact, so it stays linear).

    m ÿ = −k y − c ẏ + F0 − F,  F = kc (y − z)   with z the input ``wire_z``.
    Output ``contact_force`` F (direct feedthrough from ``wire_z``) and ``head_z`` y.
    Trapezoidal rule as :class:`FakeWire` (z at the start of the step remembered).
    Parameters ``m``, ``k``, ``c``, ``F0``, ``kc``, ``y0``, ``vy0``, ``speed``, ``x0``; output
    ``x`` = x0 + speed·t (position along the track).
    """

    def __init__(self, name="pantograph", m=8.0, k=100.0, c=20.0, F0=100.0, kc=5.0e4,
                 y0=0.0, vy0=0.0, speed=0.0, x0=0.0):
        super().__init__(name)
        for pname, val in dict(m=m, k=k, c=c, F0=F0, kc=kc, y0=y0, vy0=vy0, speed=speed,
                               x0=x0).items():
            self._declare(pname, "parameter", start=float(val))
        self._declare("x", "output", start=float(x0))
        self._declare("wire_z", "input", start=0.0)
        self._declare("wire_vz", "input", start=0.0)
        self._declare("contact_force", "output", start=0.0)
        self._declare("head_z", "output", start=float(y0))
        self._declare("in_contact", "output", "Boolean", start=True)

    def _matrices(self):
        m, k, c, kc = self["m"], self["k"], self["c"], self["kc"]
        A = np.array([[0.0, 1.0], [-(k + kc) / m, -c / m]])
        B = np.array([[0.0, 0.0], [kc / m, 1.0 / m]])  # inputs (z, F0)
        return A, B

    def _on_exit_initialization(self):
        self.internal["x"] = np.array([self["y0"], self["vy0"]])
        self.internal["z_prev"] = self["wire_z"]  # wire height at t0 (after initial exchange)
        self["x"] = float(self["x0"] + self["speed"] * self.internal.get("start_time", 0.0))
        self._on_inputs_changed()

    def _on_inputs_changed(self):
        y = self.internal["x"][0] if "x" in self.internal else self["y0"]
        self["contact_force"] = float(self["kc"] * (y - self["wire_z"]))
        self["in_contact"] = True

    def _step(self, t, h):
        A, B = self._matrices()
        z1 = self["wire_z"]
        x = _trapezoid_step(A, B, self.internal["x"], [self.internal["z_prev"], self["F0"]],
                            [z1, self["F0"]], h)
        self.internal["x"], self.internal["z_prev"] = x, z1
        self["head_z"] = float(x[0])
        self["x"] = float(self["x0"] + self["speed"] * (t + h))
        self._on_inputs_changed()
        return True


class FakeSource(FakeSlave):
    """Source without inputs, like the wind FMU: output ``value`` = amplitude·sin(2π f t_end)
    updated at each of its steps (held between them), and Integer ``steps`` counting them."""

    def __init__(self, name="wind", amplitude=1.0, frequency=1.0):
        super().__init__(name)
        self._declare("amplitude", "parameter", start=float(amplitude))
        self._declare("frequency", "parameter", start=float(frequency))
        self._declare("seed", "parameter", "Integer", start=0)
        self._declare("label", "parameter", "String", start="")
        self._declare("value", "output", start=0.0)
        self._declare("steps", "output", "Integer", start=0)

    def _step(self, t, h):
        self["value"] = float(self["amplitude"] * np.sin(2 * np.pi * self["frequency"] * (t + h)))
        self["steps"] = int(self["steps"]) + 1
        return True


class FailingSlave(FakeSlave):
    """Consumes an input ``u`` and copies it to ``y``; logs some messages each step and fails
    (logs an error, returns a failed step) at the first step starting at or after ``fail_at``.
    With ``fail_in_init=True`` it logs an error in exit_initialization_mode but returns OK, as a
    pythonfmu slave can; :class:`FMPySlave` turns that into a failure, and so does this fake."""

    def __init__(self, name="failing", fail_at=0.5, message="wire tension became negative",
                 fail_in_init=False):
        super().__init__(name)
        self._declare("fail_at", "parameter", start=float(fail_at))
        self._declare("u", "input", start=0.0)
        self._declare("y", "output", start=0.0)
        self.message = message
        self.fail_in_init = fail_in_init

    def exit_initialization_mode(self):
        if self.fail_in_init:
            self._require("exit_initialization_mode", "initialization")
            self.log(ERROR, self.message)
            self._mode = "error"
            raise SimulationError(self.name, "fmi2ExitInitializationMode", ERROR, None,
                                  self.last_log_lines, logged=True)
        super().exit_initialization_mode()

    def _step(self, t, h):
        self.log(OK, f"step from t = {t:.6g} s")
        if t >= self["fail_at"] - 1e-12 * max(1.0, abs(t)):
            self.log(ERROR, f"{self.message} at t = {t:.6g} s")
            return False
        self["y"] = self["u"]
        return True


#: a wire with 3 supports and a pantograph, by FMU key (the line-layer tests' fake system)
LINE_FAKES = {"catenary": lambda: FakeWire("catenary", n_supports=3), "pantograph": FakePantograph}


def describe_line_fakes(key, path):
    """Describer (no file needed) of :data:`LINE_FAKES` for ``parse_scenario``: the fakes'
    variables, built as if with 2 spans."""
    from ocsim.cosim.fmu_file import FmuDescription

    return FmuDescription.from_variables(LINE_FAKES[key]().variables, model_name=key,
                                         build_options={"counts": {"spans": 2}})


describe_line_fakes.no_file_needed = True


#: the system of :data:`LINE_FAKES` as scenario TOML: a wire and a pantograph in contact, 0.2 s
LINE_FAKES_TOML = """
[simulation]
stop_time = 0.2
step_size = 0.001
[fmus.catenary]
[fmus.pantograph]
[instances.catenary]
[instances.pantograph1]
fmu = "pantograph"
[[connections]]
from = "catenary.contact_z"
to = "pantograph1.wire_z"
[[connections]]
from = "pantograph1.contact_force"
to = "catenary.contact_force"
"""
