"""Allowed ranges of every model parameter, build count and input (issue 12), and the size
estimates made before allocation.

Symbol glossary
---------------
N   wind points (2 (S P + 1)); p  AR order; S spans; P wind points per span
GiB 2**30 bytes; the memory limit is half the machine's memory (choice, ``bounds.py``)
"""
from __future__ import annotations

import dataclasses
import math
import re
import time
import tomllib
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ocsim_catenary
import ocsim_pantograph
import ocsim_wind
from ocsim_catenary import PARAMETER_SETS, CatenaryBuild, CatenaryModel, CatenaryParams
from ocsim_catenary import ranges as cat_ranges
from ocsim_pantograph import PRESETS, PantographParams, Pantograph
from ocsim_pantograph import ranges as pan_ranges
from ocsim_wind import WindBuild, WindField, WindParams
from ocsim_wind import ranges as wind_ranges
from ocsim_wind.geometry import wind_sites

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml"))
GIB = 2 ** 30

#: (dataclass, its range table)
TABLES = [
    (WindParams, wind_ranges.WIND_RANGES), (WindBuild, wind_ranges.BUILD_RANGES),
    (CatenaryParams, cat_ranges.CATENARY_RANGES), (CatenaryBuild, cat_ranges.BUILD_RANGES),
    (PantographParams, pan_ranges.PANTOGRAPH_RANGES),
]

#: fields without a numeric range, each with the check that bounds it instead. A field added
#: without a range (or an entry here) makes the gap test fail, naming it
WITHOUT_RANGE = {
    "WindParams": {"spectrum_along", "spectrum_cross", "spectrum_vertical",  # registry names
                   "method", "sample_target",                                  # registry names
                   "turbulence"},                                              # boolean
    "WindBuild": set(),
    "CatenaryParams": {"full_newton", "wind_enabled", "wind_static_start",     # booleans
                       "drag_speed_correction",
                       "contact_aero_table", "messenger_aero_table",           # shipped tables
                       "solver", "kernel", "aero_velocity", "pseudo_force", "registration"},   # registry names
    "CatenaryBuild": set(),
    "PantographParams": {"model"},                                             # preset registry
}


@pytest.mark.parametrize("cls,table", TABLES, ids=[c.__name__ for c, _ in TABLES])
def test_every_field_has_a_range_or_a_stated_reason_not_to(cls, table):
    names = {f.name for f in dataclasses.fields(cls)}
    gaps = names - set(table)
    assert gaps == WITHOUT_RANGE[cls.__name__], (
        f"{cls.__name__}: fields without a range: {sorted(gaps)}")
    assert set(table) <= names, f"ranges of no field: {sorted(set(table) - names)}"


def test_the_refusal_names_variable_value_unit_range_and_reason():
    with pytest.raises(ocsim_wind.ParameterError) as e:
        WindParams(mean_speed=5000.0)
    assert str(e.value).startswith(
        "`mean_speed` = 5000.0 m/s is outside the allowed range [0.5, 70] m/s: choice: ")
    with pytest.raises(ocsim_catenary.ParameterError,
                       match=r"^`contact_ea` = 1000000000000.0 N is outside the allowed range "
                             r"\[100000, 1e\+09\] N: choice: "):
        CatenaryParams(contact_ea=1e12)
    with pytest.raises(ocsim_pantograph.ParameterError,
                       match=r"^`mass\[2\]` = 5000.0 kg is outside the allowed range "
                             r"\[0.1, 200\] kg: "):
        PantographParams(mass=(None, 5000.0, None))
    with pytest.raises(ocsim_catenary.ParameterError, match=r"^`spans` = 500 is outside"):
        CatenaryBuild(spans=500)


def test_huge_mean_speed_is_refused_at_once():
    """Measured on main: 8 min and 1.25 GB in the wind field's initialisation."""
    t0 = time.perf_counter()
    with pytest.raises(ocsim_wind.ParameterError, match=r"`mean_speed` = 1000000.0 m/s is outside"):
        WindField(WindParams(mean_speed=1e6), WindBuild(spans=2))
    assert time.perf_counter() - t0 < 0.1      # 0.1 ms measured; 0.1 s leaves room for CI


def _within(cls, table, values: dict):
    for name, value in values.items():
        rng = table[name]
        for v in value if isinstance(value, tuple) else (value,):
            if v is not None:
                assert rng.contains(float(v)), (cls, name, v, rng.text())


def test_every_parameter_set_preset_and_default_lies_inside_the_ranges():
    for cls, table in TABLES:
        default = cls()
        _within(cls, table, {n: getattr(default, n) for n in table})
    for name, p in PARAMETER_SETS.items():
        _within(name, cat_ranges.CATENARY_RANGES, {n: getattr(p, n) for n in cat_ranges.CATENARY_RANGES})
    for name, preset in PRESETS.items():
        _within(name, pan_ranges.PANTOGRAPH_RANGES,
                {n: getattr(preset, n) for n in ("mass", "stiffness", "damping", "static_force",
                                                 "aero_c0", "aero_c1", "aero_c2")})
    assert len(PARAMETER_SETS) == 3 and len(PRESETS) == 4


def _scenario_models(path: Path):
    """(kind, params dataclass, build) of every instance of a shipped scenario, with [line]
    written into the FMUs that have those parameters, as the line layer does."""
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    line = doc.get("line", {})
    for name, inst in doc["instances"].items():
        kind = inst.get("fmu", name)
        counts = doc["fmus"][kind].get("counts", {})
        values = {k.removesuffix("[*]"): tuple(v) if isinstance(v, list) else v
                  for k, v in inst.get("parameters", {}).items()}
        inputs = {k: values.pop(k) for k in list(values) if "[" in k}   # start values of inputs
        for k, v in inputs.items():     # pantograph_x: on the line, checked by the model
            rng = cat_ranges.INPUT_RANGES.get(k.split("[")[0])
            assert rng is None and k.startswith("pantograph_x") or rng.contains(v), (k, v)
        if kind == "wind":
            yield kind, WindParams(**{**line, **values}), WindBuild(**counts)
        elif kind == "catenary":
            build = CatenaryBuild(**counts)
            if "param_set" in values:   # the FMU fills what is not set from the named set
                base = dataclasses.asdict(ocsim_catenary.PARAMETER_SETS[values.pop("param_set")])
                values = {**base, **line, **values}
            span = line.get("span_length", CatenaryParams().span_length)
            values.setdefault("dropper_x", tuple(span * (d + 0.5) / build.droppers_per_span
                                                 for d in range(build.droppers_per_span)))
            yield kind, CatenaryParams(**{**line, **values}), build
        else:
            yield kind, PantographParams(**values), None


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_lies_inside_the_ranges_and_fits_the_memory(path):
    kinds = []
    for kind, params, build in _scenario_models(path):   # constructing runs the range checks
        kinds.append(kind)
        if kind == "wind":
            _within(kind, wind_ranges.WIND_RANGES, {n: getattr(params, n) for n in wind_ranges.WIND_RANGES})
            wind_ranges.check_field_size(params, wind_sites(params, build))
        elif kind == "catenary":
            _within(kind, cat_ranges.CATENARY_RANGES,
                    {n: getattr(params, n) for n in cat_ranges.CATENARY_RANGES})
            cat_ranges.check_model_size(params, build)
        else:
            _within(kind, pan_ranges.PANTOGRAPH_RANGES,
                    {n: getattr(params, n) for n in pan_ranges.PANTOGRAPH_RANGES})
    assert "catenary" in kinds or "wind" in kinds


def test_a_100_gib_wind_model_is_refused_within_a_second_with_estimate_and_limit():
    build = WindBuild(spans=200, wind_points_per_span=20)          # N = 8002
    estimate = wind_ranges.ar_bytes(build.n_points, 4)
    assert estimate > 100 * GIB
    t0 = time.perf_counter()
    with pytest.raises(ocsim_wind.ParameterError,
                       match=r"the AR\(4\) wind model of 8002 points would need about 110 GiB "
                             r"of memory .* more than the limit of .* GiB \(choice: 0.5 of "):
        WindField(WindParams(), build)
    assert time.perf_counter() - t0 < 1.0


def test_the_largest_catenary_mesh_the_ranges_allow_is_refused_within_a_second(monkeypatch):
    """200 spans of 100 m at 1 cm: 1.2e7 DOFs, ~46 GiB. The machine's memory is set to 16 GiB
    so that the test never allocates it, whatever the host."""
    from ocsim_catenary import bounds
    monkeypatch.setattr(bounds, "physical_memory", lambda: 16 * GIB)
    p = CatenaryParams(span_length=100.0, element_length=0.01,
                       dropper_x=(10.0, 30.0, 50.0, 70.0, 90.0))
    b = CatenaryBuild(spans=200)
    assert cat_ranges.mesh_dofs(p, b) == 6 * (200 * 10_000 + 1)
    t0 = time.perf_counter()
    with pytest.raises(ocsim_catenary.ParameterError,
                       match=r"the catenary mesh of 200 spans would need about 45.8 GiB .* "
                             r"limit of 8 GiB"):
        CatenaryModel(p, b)
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("method", ["ar", "spectral"])
def test_too_many_wind_samples_are_refused_before_allocating_with_estimate_and_limit(
        method, monkeypatch):
    """fluctuation_samples(count) allocates 24 N count bytes (plus a block's phasors for the
    spectral method): 10^9 samples of N = 10 points are 224 GiB; the machine's memory is set
    to 16 GiB so that the limit (8 GiB) is the same on every host."""
    from ocsim_wind import bounds
    monkeypatch.setattr(bounds, "physical_memory", lambda: 16 * GIB)
    field = WindField(WindParams(method=method, harmonics=64), WindBuild(spans=2,
                                                                         wind_points_per_span=2))
    N = field.points.shape[0]
    assert N == 10
    t0 = time.perf_counter()
    with pytest.raises(ocsim_wind.ParameterError,
                       match=r"1000000000 wind samples at 10 points would need about 224 GiB "
                             r"of memory \(8 B x 3 x `count` x N.*limit of 8 GiB"):
        field.fluctuation_samples(10 ** 9)
    assert time.perf_counter() - t0 < 1.0
    # the refusal drew nothing: the next samples are those of a fresh field
    fresh = WindField(WindParams(method=method, harmonics=64),
                      WindBuild(spans=2, wind_points_per_span=2))
    assert np.array_equal(field.fluctuation_samples(3), fresh.fluctuation_samples(3))


@pytest.mark.parametrize("count", [0, -1, 2.5, True, "3"])
def test_a_sample_count_that_is_not_a_positive_integer_is_refused(count):
    field = WindField(WindParams(), WindBuild(spans=2, wind_points_per_span=2))
    with pytest.raises(ocsim_wind.ParameterError,
                       match=rf"`count` must be an integer >= 1, got {re.escape(repr(count))}"):
        field.fluctuation_samples(count)


def test_the_samples_estimate_bounds_the_measured_peak_without_being_loose():
    """Upper bound within 3x of tracemalloc's peak, for both methods (a wrong formula is
    caught either way)."""
    for method in ("ar", "spectral"):
        params = WindParams(method=method, harmonics=1024)
        field = WindField(params, WindBuild(spans=4))
        N, count = field.points.shape[0], 2000
        tracemalloc.start()
        field.fluctuation_samples(count)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        estimate = wind_ranges.samples_bytes(count, N, params, 512)
        assert peak < estimate < 3 * peak, (method, peak, estimate)


def test_the_mesh_count_is_the_mesh_the_model_builds():
    for p, b in ((CatenaryParams(), CatenaryBuild(spans=2)),
                 (PARAMETER_SETS["benchmark-2015"].with_values(element_length=0.3),
                  CatenaryBuild(spans=3, droppers_per_span=9))):
        assert cat_ranges.mesh_dofs(p, b) == CatenaryModel(p, b).n_dof


def test_memory_estimates_bound_the_measured_peak_without_being_loose():
    """Upper bounds, but within 3x of tracemalloc's peak (so a wrong formula is caught)."""
    params, build = WindParams(ar_order=6), WindBuild(spans=3)
    tracemalloc.start()
    WindField(params, build)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    estimate = wind_ranges.ar_bytes(build.n_points, 6)
    assert peak < estimate < 3 * peak, (peak, estimate)
    p, b = CatenaryParams(element_length=0.5), CatenaryBuild(spans=3)
    tracemalloc.start()
    CatenaryModel(p, b)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # BYTES_PER_DOF allows 4x the construction peak for stepping temporaries
    estimate = cat_ranges.mesh_dofs(p, b) * cat_ranges.BYTES_PER_DOF
    assert peak < estimate < 5 * peak, (peak, estimate)


@pytest.mark.parametrize("n_cut,tau", [(51.4, 0.4), (179.9, 0.4), (171.3, 0.08), (3.0, 0.0),
                                       (1e-6, 0.4)])
def test_the_quadrature_panel_count_is_the_one_the_correlation_makes(n_cut, tau):
    from ocsim_wind.correlation import _panels
    assert wind_ranges.quadrature_panels(n_cut, tau) == pytest.approx(len(_panels(n_cut, tau)) - 1,
                                                                      abs=1)


def test_a_nearly_incoherent_field_is_refused_before_its_quadrature():
    """Each value inside its range, the combination not: the weakest coherence (0.5) over
    the closest points (0.4 m apart) at 70 m/s runs the quadrature to ~1.4e4 Hz, in panels
    of 1/(8 p dt) = 0.004 Hz."""
    t0 = time.perf_counter()
    with pytest.raises(ocsim_wind.ParameterError, match=r"coherence quadrature .* nodes .* "
                                                        r"more than the limit of 1e\+06"):
        WindField(WindParams(coherence_cx=0.5, coherence_cy=0.5, coherence_cz=0.5,
                             mean_speed=70.0, ar_order=32, sample_interval=1.0,
                             max_frequency=0.5, span_length=20.0),
                  WindBuild(spans=1, wind_points_per_span=50))
    assert time.perf_counter() - t0 < 1.0


def test_inputs_outside_their_range_are_refused_naming_the_fmu_variable():
    m = CatenaryModel(CatenaryParams(), CatenaryBuild(spans=2))
    with pytest.raises(ocsim_catenary.InputError, match=r"`contact_force\[1\]` = -5.0 N is "
                                                        r"outside the allowed range \[0, 10000\]"):
        m.step(0.001, [-5.0], [10.0])
    import numpy as np
    w = np.zeros((22, 3))
    w[4, 1] = 1e5
    with pytest.raises(ocsim_catenary.InputError, match=r"`wind_vy\[5\]` = 100000.0 m/s"):
        m.step(0.001, [100.0], [10.0], w)
    pan = Pantograph(PantographParams())
    with pytest.raises(ocsim_pantograph.PantographError, match=r"`wire_z` = 1000.0 m is outside"):
        pan.initialize(1000.0, 0.0)


# -- property: any finite number for any ranged field is either inside its range and taken, or
#    refused with the range message (never another exception, never taken outside it)
_FINITE = st.one_of(st.sampled_from([0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, 1e9, 0.5]),
                    st.floats(allow_nan=False, allow_infinity=False))
_RANGED = [(cls, name) for cls, table in TABLES for name in table
           if cls is not WindBuild and cls is not CatenaryBuild]


@settings(derandomize=True, max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_RANGED), _FINITE)
def test_any_finite_value_is_taken_inside_its_range_or_refused(field, value):
    cls, name = field
    table = dict(TABLES)[cls]
    default = getattr(cls(), name)
    if isinstance(default, tuple) or default is None and name in ("mass", "stiffness", "damping"):
        value_in = (value,) + (None,) * 2 if name in ("mass", "stiffness", "damping") \
            else (value,) + tuple(getattr(cls(), name)[1:])
    elif isinstance(default, int) and not isinstance(default, bool):
        value = int(max(min(value, 2 ** 62), -2 ** 62))
        value_in = value
    else:
        value_in = value
    try:
        cls(**{name: value_in})
    except (ocsim_wind.ParameterError, ocsim_catenary.ParameterError,
            ocsim_pantograph.ParameterError) as exc:
        if not table[name].contains(float(value)):
            assert f"is outside the allowed range {table[name].text()}" in str(exc) \
                or "must" in str(exc), str(exc)            # an existing rule came first
        return
    assert table[name].contains(float(value)), (name, value)
    assert math.isfinite(value)


def test_a_huge_spectral_wind_model_is_refused_within_a_second_with_estimate_and_limit():
    build = WindBuild(spans=200, wind_points_per_span=20)          # N = 8002
    t0 = time.perf_counter()
    with pytest.raises(ocsim_wind.ParameterError,
                       match=r"the spectral wind model of 8002 points and 65536 harmonics would "
                             r"need about 24.4 GiB of memory"):
        WindField(WindParams(method="spectral", harmonics=65536), build)
    assert time.perf_counter() - t0 < 1.0
