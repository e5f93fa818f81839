"""Pantograph.fmu alone in FMPy, for every preset: validation, the NaN sentinel, the
initialisation contract, static contact against a held wire (closed forms), x = x0 + speed·t,
state save/restore, and failures (bad parameters, NaN input, bad step) that are logged and
returned as failed steps, never crashes. The shared conventions are in test_conventions.py.

Glossary
    F_s        static + aerodynamic force [N] = contact force in static equilibrium
    V, v       train speed [km/h], [m/s] (V = 3.6 v)
    k_c, c_c   contact stiffness [N/m], contact damping [N·s/m]
    K_s        static stiffness of the pantograph at the head, 1/Σ(1/k_i) [N/m]
    w0, Δ      wire height set in initialisation mode [m], later wire displacement [m]
    h, Δt      communication step, internal step `time_step` [s]
"""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

from ocsim.line.build import validate

PRESETS = ["en50318-2002", "dsa380", "benchmark-2015", "dsa380-multibody"]
OUTPUTS = ["contact_force", "x", "head_z", "head_vz"]
W0 = 5.3                  # [m] wire height set by the master in initialisation mode
V_KMH = 250.0             # [km/h] a speed other than the default, to exercise the uplift law
X0 = 12.5                 # [m] start position (non-zero, to exercise x0)
K_C = 50_000.0            # [N/m] default contact stiffness (SPEC §3)


def dsa380_uplift(V):
    """[N] DSA380 static 70 N plus the published uplift law 0.00095 V² + 0.0017 V − 0.2
    (V in km/h; Wang et al. 2016)."""
    return 70.0 + 0.00095 * V ** 2 + 0.0017 * V - 0.2


#: F_s at V_KMH from the published or chosen values (pantograph README §3), independent of presets.py
F_S = {
    "en50318-2002": 120.0,                        # chosen static force, aero part included
    "dsa380": dsa380_uplift(V_KMH),
    "benchmark-2015": 0.00097 * 320.0 ** 2 + 70.0,  # EN 50367 mean force at 320 km/h
    "dsa380-multibody": dsa380_uplift(V_KMH),
}
#: springs head first [N/m] (pantograph README §3; the multibody frame's equivalent at the apex)
SPRINGS = {
    "en50318-2002": (4200.0, 50.0),
    "dsa380": (9430.0, 14100.0, 0.1),
    "benchmark-2015": (7000.0, 15500.0, 160.0),
    "dsa380-multibody": (9430.0, 14100.0, 0.1),
}


# --------------------------------------------------------------------------- helpers
def _simulate(path, stop, h, **start_values):
    r = simulate_fmu(str(path), stop_time=stop, output_interval=h, start_values=start_values,
                     output=OUTPUTS + ["in_contact"], fmi_type="CoSimulation")
    # FMI-NOTES 9: simulate_fmu stops silently on a failed step, so check the end time
    assert r["time"][-1] == pytest.approx(stop, abs=1e-12)
    return r


def _start(inst, wire_z=W0, wire_vz=0.0, **params):
    """The ocsim initialisation contract: parameters before, wire inputs in initialisation
    mode (the initial exchange), then exitInitializationMode."""
    s = inst.slave
    s.setupExperiment(startTime=0.0)
    inst.set(**params)
    s.enterInitializationMode()
    inst.set(wire_z=wire_z, wire_vz=wire_vz)
    s.exitInitializationMode()


def _outputs(inst):
    values = dict(zip(OUTPUTS, inst.get(OUTPUTS)))
    values["in_contact"] = bool(inst.slave.getBoolean([inst.vr["in_contact"]])[0])
    return values


def _run(inst, wire, n, h, k0=0):
    """Steps k0..k0+n-1 of size h with wire(t) -> (z, vz) set before each step; the
    outputs after each step, as arrays."""
    rows = []
    for k in range(k0, k0 + n):
        t1 = (k + 1) * h
        z, vz = wire(t1)
        inst.set(wire_z=z, wire_vz=vz)
        inst.slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        rows.append(_outputs(inst))
    return {name: np.array([r[name] for r in rows]) for name in rows[0]}


def _bouncing_wire(t):
    """A wire that rises 2 m/s for 40 ms (faster than the head follows: contact is lost),
    then sways 5 mm at 3 Hz: loss, re-contact and nonlinear motion in one run."""
    rise = 2.0 * min(t, 0.04)
    vz = 2.0 if t < 0.04 else 0.0
    return (W0 + rise + 0.005 * math.sin(6 * math.pi * t),
            vz + 0.005 * 6 * math.pi * math.cos(6 * math.pi * t))


# --------------------------------------------------------------------------- description
def test_validates_and_declares_the_interface(built_fmus):
    path = built_fmus("pantograph")
    assert validate(path) == []
    md = read_model_description(str(path))
    var = {v.name: v for v in md.modelVariables}
    assert md.coSimulation.modelIdentifier == "Pantograph" and md.modelName == "Pantograph"
    assert {n for n, v in var.items() if v.causality == "input"} == {"wire_z", "wire_vz"}
    assert {n for n, v in var.items() if v.causality == "output"} == {
        "contact_force", "x", "head_z", "head_vz", "in_contact"}
    assert var["in_contact"].type == "Boolean" and var["model"].type == "String"
    params = {"model", "speed", "x0", "static_force", "aero_c0", "aero_c1", "aero_c2",
              "contact_stiffness", "contact_damping", "time_step"}
    params |= {f"{n}[{i}]" for n in ("mass", "stiffness", "damping") for i in (1, 2, 3)}
    assert {n for n, v in var.items() if v.causality == "parameter"} == params
    # every description starts with its unit in brackets
    for v in md.modelVariables:
        assert v.description.startswith("["), v.name
    assert var["contact_force"].description.startswith("[N] ")
    assert var["contact_damping"].description.startswith("[N.s/m] ")


def test_the_preset_sentinel_is_a_nan_start_value(built_fmus):
    path = built_fmus("pantograph")
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode()
    # "NaN" is the XML Schema spelling of xs:double NaN ("nan" fails validation)
    assert xml.count('start="NaN"') == 13 and 'start="nan"' not in xml
    var = {v.name: v for v in read_model_description(str(path)).modelVariables}
    for name in ("static_force", "aero_c0", "aero_c1", "aero_c2", "mass[1]", "stiffness[3]",
                 "damping[2]"):
        assert math.isnan(float(var[name].start))
        assert "NaN (the start value): the preset's value" in var[name].description


def test_nan_set_explicitly_is_the_preset_and_a_value_overrides_it(built_fmus):
    path = built_fmus("pantograph")
    base = dict(wire_z=W0, model="en50318-2002")
    default = _simulate(path, 0.2, 1e-3, **base)
    nan = _simulate(path, 0.2, 1e-3, **base, **{"mass[1]": math.nan, "mass[3]": math.nan,
                                                "static_force": math.nan})
    for name in OUTPUTS:
        np.testing.assert_array_equal(default[name], nan[name])
    forced = _simulate(path, 0.2, 1e-3, **base, static_force=100.0)
    np.testing.assert_allclose(forced["contact_force"], 100.0, atol=1e-9)  # rounding only


# --------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("preset", PRESETS)
def test_wire_held_gives_static_plus_aero_force_and_x_is_x0_plus_vt(built_fmus, preset):
    """Wire set to w0 in initialisation mode and held: F = F_s from t0 on (no transient),
    head_z = w0 + F_s/k_c, x = x0 + v t."""
    v = V_KMH / 3.6
    r = _simulate(built_fmus("pantograph"), 1.0, 1e-3, model=preset, speed=v, x0=X0,
                  wire_z=W0)
    # the state stays at rest to rounding: 1e-9 N of 100+ N
    np.testing.assert_allclose(r["contact_force"], F_S[preset], atol=1e-9)
    np.testing.assert_allclose(r["head_z"], W0 + F_S[preset] / K_C, atol=1e-12)
    np.testing.assert_allclose(r["head_vz"], 0.0, atol=1e-12)
    assert np.all(r["in_contact"])
    # x = x0 + v·n·Δt in the model, the master's time is n·h: agree to rounding
    np.testing.assert_allclose(r["x"], X0 + v * r["time"], rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_wire_moved_and_held_settles_to_the_static_closed_form(built_fmus, fmu_instance,
                                                               preset):
    """Wire moved by Δ after the initial exchange and held: F → F_s − Δ·K_s k_c/(K_s + k_c)."""
    c_c, delta, h, t_end = 300.0, -1e-3, 5e-3, 6.0   # c_c damps the nearly undamped head mode
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst, model=preset, speed=V_KMH / 3.6, contact_damping=c_c)
    out = _run(inst, lambda t: (W0 + delta, 0.0), round(t_end / h), h)
    k_s = 1.0 / sum(1.0 / k for k in SPRINGS[preset])
    expected = F_S[preset] - delta * K_C * k_s / (K_C + k_s)
    # slowest mode decays at >= 3.3 1/s with c_c = 300 N·s/m: e^(-3.3·6) of the <= 50 N start
    # is < 1e-6 N (the multibody frame is nonlinear: O(Δ) relative on the 1e-4 N frame share)
    assert out["contact_force"][-1] == pytest.approx(expected, abs=1e-6)
    assert np.all(out["contact_force"] > 0.0) and np.all(out["in_contact"])
    assert inst.errors() == []


# --------------------------------------------------------------------------- initialisation
def test_initial_exchange_outputs_are_valid_at_exit_initialization(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst, wire_z=4.9, model="dsa380", speed=V_KMH / 3.6)
    out = _outputs(inst)
    assert out["contact_force"] == pytest.approx(F_S["dsa380"], abs=1e-9)
    assert out["head_z"] == pytest.approx(4.9 + F_S["dsa380"] / K_C, abs=1e-12)
    assert out["x"] == 0.0 and out["in_contact"] is True
    assert not [m for s, m in inst.messages if s >= 1]   # no warning: wire_z was set


def test_unset_wire_height_warns_and_starts_at_the_start_value(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    inst.init()                       # the master never sets wire_z
    warnings = [m for s, m in inst.messages if s == 1]
    assert any("input `wire_z` was not set before exitInitializationMode" in m
               for m in warnings), inst.messages
    assert inst.errors() == []
    # default preset dsa380 at the default 300 km/h, wire at the start value 0 m
    assert _outputs(inst)["head_z"] == pytest.approx(dsa380_uplift(300.0) / K_C, rel=1e-12)


# --------------------------------------------------------------------------- state
@pytest.mark.parametrize("preset", PRESETS)
def test_state_save_restore_is_bit_identical(built_fmus, fmu_instance, preset):
    """Through loss and re-contact: step, save, step, restore, step; and the serialised state
    continued in a new instance."""
    h = 1e-3
    path = built_fmus("pantograph")
    inst = fmu_instance(path)
    _start(inst, model=preset)
    _run(inst, _bouncing_wire, 30, h)
    state = inst.slave.getFMUstate()
    first = _run(inst, _bouncing_wire, 170, h, k0=30)
    assert not np.all(first["in_contact"]) and np.any(first["in_contact"])  # loss and return
    inst.slave.setFMUstate(state)
    again = _run(inst, _bouncing_wire, 170, h, k0=30)
    blob = inst.slave.serializeFMUstate(state)
    other = fmu_instance(path, "other")
    _start(other, model=preset)
    other.slave.setFMUstate(other.slave.deSerializeFMUstate(blob))
    moved = _run(other, _bouncing_wire, 170, h, k0=30)
    for name in first:
        np.testing.assert_array_equal(first[name], again[name])
        np.testing.assert_array_equal(first[name], moved[name])
    assert np.all(first["contact_force"] >= 0.0)
    inst.slave.freeFMUstate(state)


# --------------------------------------------------------------------------- failures
def _assert_failed_step(inst, text, h=1e-3):
    """The step fails (pythonfmu reports a False do_step as fmi2Discard, status 2), the
    error logged names the culprit, and the instance still frees (the fixture frees it)."""
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
        inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
    assert any(text in m for m in inst.errors()), inst.messages


@pytest.mark.parametrize("params, text", [
    ({"model": "dsa38"},
     "`model` must be one of 'benchmark-2015', 'dsa380', 'dsa380-multibody', 'en50318-2002'; "
     "got 'dsa38' (did you mean 'dsa380'"),
    ({"mass[1]": -1.0}, "`mass[1]` = -1.0 kg must be > 0"),
    ({"speed": -1.0}, "`speed` = -1.0 m/s must be >= 0"),
    ({"speed": math.nan}, "`speed` = nan m/s must be finite"),
    ({"model": "en50318-2002", "mass[3]": 5.0},
     "`mass[3]` = 5.0 kg is not used by the 2-mass model 'en50318-2002'"),
    ({"stiffness[2]": -3.0}, "`stiffness[2]` = -3.0 N/m must be >= 0"),
    ({"time_step": 0.0}, "`time_step` = 0.0 s must be > 0"),
])
def test_bad_parameter_is_logged_and_fails_the_step(built_fmus, fmu_instance, params, text):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst, **params)
    assert any("initialisation (exit_initialization_mode) failed" in m and text in m
               for m in inst.errors()), inst.messages
    _assert_failed_step(inst, "refused: the instance failed before")


@pytest.mark.parametrize("name", ["wire_z", "wire_vz"])
def test_nan_wire_input_fails_the_step_naming_it(built_fmus, fmu_instance, name):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst)
    inst.set(**{name: math.nan})
    # the model's message (it owns the rule; the slave helper does not check again)
    unit = "m" if name == "wire_z" else "m/s"
    _assert_failed_step(inst, f"input `{name}` must be finite, got nan {unit}")
    assert any("do_step failed at t = 0 s" in m for m in inst.errors())


def test_nan_wire_height_in_the_initial_exchange_fails_initialisation(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst, wire_z=math.nan)
    assert any("initialisation" in m and "input `wire_z` must be finite" in m
               for m in inst.errors()), inst.messages
    _assert_failed_step(inst, "refused")


def test_communication_step_not_a_multiple_of_the_internal_step(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst)
    _assert_failed_step(inst, "communication step `h` = 0.00075 s must be an integer multiple "
                              "of `time_step` = 0.0005 s", h=0.75e-3)


def test_a_step_that_does_not_continue_the_previous_one_fails(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    _start(inst)
    inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    with pytest.raises(FMICallException, match="status 2"):
        inst.slave.doStep(currentCommunicationPoint=5e-3, communicationStepSize=1e-3)
    assert any("`currentCommunicationPoint` = 0.005 s does not continue the previous step, "
               "which ended at 0.001 s" in m for m in inst.errors()), inst.messages


def test_an_instance_gives_the_same_numbers_alone_and_beside_two_others(built_fmus,
                                                                        fmu_instance):
    """Determinism across other instances in the process (issue 12: "1 vs 2 pantographs'
    worth of other instances"): all instances of a pythonfmu FMU share one interpreter, one
    slave module and class, so any state kept there would leak between them. The same
    parameters and wire give bit-identical outputs for an instance alone and for one stepped
    interleaved with two others (another model, speed, wire) in the same process."""
    path = built_fmus("pantograph")
    n, h = 120, 1e-3

    alone = fmu_instance(path, "alone")
    _start(alone, model="dsa380")
    ref = _run(alone, _bouncing_wire, n, h)

    lead, *others = (fmu_instance(path, name) for name in ("lead", "trail", "third"))
    _start(lead, model="dsa380")
    _start(others[0], model="en50318-2002", speed=60.0)
    _start(others[1], model="dsa380-multibody", x0=30.0)
    rows = {name: [] for name in ref}
    for k in range(n):
        for j, other in enumerate(others):      # other work between the lead's steps
            _run(other, lambda t, j=j: (W0 + 0.01 * (j + 1) * math.sin(9 * t), 0.0), 1, h, k)
        step = _run(lead, _bouncing_wire, 1, h, k)
        for name in rows:
            rows[name].append(step[name][0])
    for name in ref:
        assert np.array_equal(np.array(rows[name]), ref[name]), name
    assert np.ptp(ref["contact_force"]) > 10.0     # a dynamic run, not a constant


def test_wire_inputs_set_in_one_call_equal_one_call_per_input(built_fmus, fmu_instance):
    # step mode: the set of both wire inputs in one call (by item, names looked up once per
    # list of references), in either order, against one fmi2SetReal per input; the contact
    # force (direct feedthrough) and every later step the same bits
    h = 1e-3
    path = built_fmus("pantograph")
    one, each = fmu_instance(path, "one"), fmu_instance(path, "each")
    for inst in (one, each):
        _start(inst, model="dsa380")
    z, vz = one.vr["wire_z"], one.vr["wire_vz"]
    for k in range(60):
        wz, wv = _bouncing_wire((k + 1) * h)
        if k % 2:
            one.slave.setReal([z, vz], [wz, wv])
        else:
            one.slave.setReal([vz, z], [wv, wz])
        each.slave.setReal([z], [wz])
        each.slave.setReal([vz], [wv])
        assert one.slave.getReal([z, vz]) == [wz, wv]
        assert _outputs(one) == _outputs(each)       # the force against the wire just set
        for inst in (one, each):
            inst.slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        assert _outputs(one) == _outputs(each)
    assert one.errors() == [] and each.errors() == []


def test_the_fmi_parameter_class_is_made_once_per_process(built_fmus, tmp_path):
    # every instantiation used to make its own dataclass of the FMI parameters
    # (dataclasses.make_dataclass): freed by the garbage collector, but the soak's RSS grew by
    # 1.6 kB per instantiation with it against 0.4 without (bench/soak.py --kinds pantograph).
    # Five instances made with the collector off (so no freed class hides a new one) leave one
    # such class
    import subprocess
    import sys

    from fmpy import extract

    unzip = extract(str(built_fmus("pantograph")), str(tmp_path / "x"))
    code = (
        "import gc, sys; sys.path[:0] = [sys.argv[1]]\n"
        "import ocsim_pantograph_fmu as p\n"          # the slave's name in the FMU
        "gc.disable()\n"
        "slaves = [p.PantographSlave(instance_name=f's{i}', resources=sys.argv[1]) "
        "for i in range(5)]\n"
        "print(sum(isinstance(o, type) and o.__name__ == 'PantographFmiParams' "
        "for o in gc.get_objects()))\n")
    out = subprocess.run([sys.executable, "-c", code, f"{unzip}/resources"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-1] == "1"
