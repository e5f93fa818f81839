"""Parameters, build counts, named sets and their error messages.

Symbol glossary: S spans, D droppers per span, P wind points per span, K pantographs,
W = S·P + 1 points per wire, N = 2W wind points.
"""

import math
from dataclasses import fields

import pytest

from ocsim_catenary import (PARAMETER_SETS, CatenaryBuild, CatenaryError, CatenaryModel,
                            CatenaryParams, ParameterError, get_parameter_set)

UNITS = {"m", "N", "kg/m", "1/s", "s", "N/m", "kg", "kg/m3", "1", "deg", ""}


def test_every_field_has_unit_and_description():
    for f in fields(CatenaryParams):
        assert f.metadata["unit"] in UNITS, f.name
        assert f.metadata["description"], f.name
    counted = {f.name: f.metadata.get("count") for f in fields(CatenaryParams)}
    assert counted["dropper_x"] == "droppers_per_span"
    assert isinstance(CatenaryParams().dropper_x, tuple)


def test_issue_parameter_names_exist():
    names = {f.name for f in fields(CatenaryParams)}
    for name in ("span_length", "encumbrance", "stagger", "contact_wire_height", "contact_tension",
                 "messenger_tension", "contact_mass", "messenger_mass", "contact_ea",
                 "messenger_ea", "dropper_x", "dropper_mass", "dropper_stiffness",
                 "contact_clamp_mass", "messenger_clamp_mass", "presag", "steady_arm_stiffness",
                 "steady_arm_mass", "rayleigh_alpha", "rayleigh_beta", "element_length",
                 "time_step", "air_density", "contact_wire_diameter", "messenger_diameter"):
        assert name in names


def test_defaults_are_seed_table_1():
    p = CatenaryParams()
    assert (p.contact_mass, p.contact_tension, p.messenger_mass, p.messenger_tension) == (
        1.082, 27000.0, 1.068, 21000.0)
    assert (p.span_length, p.encumbrance, p.stagger, p.steady_arm_stiffness) == (
        50.0, 1.6, 0.3, 1.25e7)
    assert (p.rayleigh_alpha, p.rayleigh_beta) == (0.062, 6.13e-6)
    assert CatenaryBuild() == CatenaryBuild(10, 5, 5, 1)
    assert PARAMETER_SETS["seed-2018"] == p


def test_negative_tension_message():
    with pytest.raises(ParameterError, match=r"^`contact_tension` must be positive, got -1.0 N$"):
        CatenaryParams(contact_tension=-1.0)


def test_nan_anywhere_is_refused():
    with pytest.raises(ParameterError, match=r"`messenger_mass` must be finite, got nan kg/m"):
        CatenaryParams(messenger_mass=math.nan)
    with pytest.raises(ParameterError, match=r"`dropper_x\[2\]` must be finite"):
        CatenaryParams(dropper_x=(5.0, math.nan, 25.0, 35.0, 45.0))


def test_dropper_outside_span():
    with pytest.raises(ParameterError, match=r"`dropper_x\[5\]` must lie inside the span"):
        CatenaryParams(dropper_x=(5.0, 15.0, 25.0, 35.0, 55.0))


def test_element_length_larger_than_dropper_spacing():
    with pytest.raises(ParameterError, match=r"`element_length` must not exceed the smallest "
                                             r"dropper spacing 5 m"):
        CatenaryParams(element_length=6.0)


def test_unknown_name_suggests():
    with pytest.raises(ParameterError, match=r"unknown catenary parameter `contact_tensoin` "
                                             r"\(did you mean `contact_tension`\?\)"):
        CatenaryParams().with_values(contact_tensoin=1.0)


def test_parameter_set_registry_suggests():
    assert set(PARAMETER_SETS) == {"seed-2018", "en50318-2002", "benchmark-2015"}
    with pytest.raises(ParameterError, match=r"must be one of seed-2018, en50318-2002, "
                                             r"benchmark-2015.*did you mean `en50318-2002`"):
        get_parameter_set("en50318")


def test_aero_table_must_be_shipped():
    with pytest.raises(ParameterError, match=r"did you mean `round_cylinder`"):
        CatenaryParams(messenger_aero_table="round_cylindr")


def test_build_counts_and_dropper_count_mismatch():
    with pytest.raises(ParameterError, match=r"`spans` must be at least 1, got 0"):
        CatenaryBuild(spans=0)
    with pytest.raises(ParameterError, match=r"`dropper_x` has 5 entries but the build has "
                                             r"`droppers_per_span` = 9"):
        CatenaryModel(CatenaryParams(), CatenaryBuild(droppers_per_span=9))
    b = CatenaryBuild()
    assert (b.wire_points, b.wind_points, b.droppers) == (51, 102, 50)


def test_impossible_geometry_is_a_parameter_error():
    with pytest.raises(ParameterError, match=r"impossible geometry: dropper .* `presag`"):
        CatenaryModel(CatenaryParams(presag=0.5), CatenaryBuild(spans=2))   # range max
    assert issubclass(ParameterError, CatenaryError)


def test_frozen():
    p = CatenaryParams()
    with pytest.raises(AttributeError):
        p.contact_tension = 1.0  # type: ignore[misc]
