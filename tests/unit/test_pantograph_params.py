"""Parameters, presets and error messages of the pantograph model.

Glossary
    F_s   static + aerodynamic uplift force [N]
    Δt    internal step `time_step` [s]; h communication step [s]
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from ocsim_pantograph import (PRESETS, Pantograph, PantographError, PantographParams,
                              ParameterError, resolve)


def test_every_field_has_unit_and_description():
    for f in dataclasses.fields(PantographParams):
        assert set(f.metadata) == {"unit", "description"} and f.metadata["description"]


def test_registry_names():
    assert set(PRESETS) == {"en50318-2002", "dsa380", "benchmark-2015", "dsa380-multibody"}


@pytest.mark.parametrize("name, n", [("en50318-2002", 2), ("dsa380", 3), ("benchmark-2015", 3),
                                     ("dsa380-multibody", 3)])
def test_resolve_fills_presets(name, n):
    r = resolve(PantographParams(model=name))
    p = PRESETS[name]
    assert r.mass == p.mass and r.stiffness == p.stiffness and r.damping == p.damping
    assert r.n_masses == n and r.static_force == p.static_force


def test_none_entry_overrides_only_that_entry():
    r = resolve(PantographParams(model="dsa380", mass=(None, 8.0, None), static_force=60.0,
                                 aero_c2=0.0))
    assert r.mass == (7.12, 8.0, 5.8)
    assert r.static_force == 60.0 and r.aero_c2 == 0.0 and r.aero_c1 == 0.0017 * 3.6


def test_unknown_model_suggests():
    with pytest.raises(ParameterError, match=r"`model` must be one of .*did you mean 'dsa380'"):
        PantographParams(model="dsa38")


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(mass=(-1.0, None, None)), r"`mass\[1\]` = -1.0 kg must be > 0"),
    (dict(mass=(0.0, None, None)), r"`mass\[1\]` = 0.0 kg must be > 0"),
    (dict(stiffness=(None, -5.0, None)), r"`stiffness\[2\]` = -5.0 N/m must be >= 0"),
    (dict(damping=(None, None, math.nan)), r"`damping\[3\]` = nan .* must be finite"),
    (dict(speed=-1.0), r"`speed` = -1.0 m/s must be >= 0"),
    (dict(speed=math.nan), r"`speed` = nan m/s must be finite"),
    (dict(static_force=math.inf), r"`static_force` = inf N must be finite"),
    (dict(contact_stiffness=0.0), r"`contact_stiffness` = 0.0 N/m must be > 0"),
    (dict(contact_damping=-1.0), r"`contact_damping` = -1.0 N.s/m must be >= 0"),
    (dict(time_step=0.0), r"`time_step` = 0.0 s must be > 0"),
    (dict(mass=(1.0, 2.0)), r"`mass` must have 3 entries"),
    (dict(model="en50318-2002", mass=(None, None, 3.0)),
     r"`mass\[3\]` = 3.0 kg is not used by the 2-mass model 'en50318-2002'"),
])
def test_bad_parameters_are_named(kwargs, pattern):
    with pytest.raises(ParameterError, match=pattern):
        PantographParams(**kwargs)


def test_uplift_must_hold_the_head():
    with pytest.raises(ParameterError, match=r"`static_force` \+ aerodynamic uplift"):
        resolve(PantographParams(model="en50318-2002", static_force=-1.0))


def test_parameter_error_is_a_pantograph_error():
    assert issubclass(ParameterError, PantographError)


def _model(**kw):
    m = Pantograph(PantographParams(**kw))
    m.initialize(5.3, 0.0)
    return m


@pytest.mark.parametrize("name", ["wire_z", "wire_vz"])
def test_nan_input_is_named_and_state_kept(name):
    m = _model()
    before = (m.state.copy(), m.n_steps, m.outputs())
    args = {"wire_z": 5.3, "wire_vz": 0.0, name: math.nan}
    with pytest.raises(PantographError, match=rf"input `{name}` must be finite, got nan"):
        m.step(1e-3, args["wire_z"], args["wire_vz"])
    assert (m.state == before[0]).all() and m.n_steps == before[1] and m.outputs() == before[2]


def test_step_must_be_a_multiple_of_time_step():
    m = _model(time_step=5e-4)
    with pytest.raises(PantographError, match=r"`h` = 0.00075 s must be an integer multiple "
                                              r"of `time_step` = 0.0005 s"):
        m.step(7.5e-4, 5.3, 0.0)
    with pytest.raises(PantographError, match=r"`h` = -0.001 s must be finite and > 0"):
        m.step(-1e-3, 5.3, 0.0)
    m.step(3e-3, 5.3, 0.0)                     # 6 internal steps
    assert m.n_steps == 6


def test_step_before_initialize():
    with pytest.raises(PantographError, match="before `initialize`"):
        Pantograph(PantographParams()).step(1e-3, 5.3, 0.0)


def test_time_is_an_integer_count():
    m = _model(speed=83.0, x0=10.0, time_step=1e-4)
    for _ in range(10_000):
        m.step(1e-4, 5.3, 0.0)
    assert m.n_steps == 10_000 and m.time == 10_000 * 1e-4   # no accumulated t += dt
    assert m.x == 10.0 + 83.0 * (10_000 * 1e-4)


def test_outputs_names():
    assert set(_model().outputs()) == {"contact_force", "x", "head_z", "head_vz", "in_contact"}
