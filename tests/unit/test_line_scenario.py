"""The overhead-line layer of a scenario: the shared `[line]` geometry, agreement of connected
FMUs on it and on the wind-point layout (fake model descriptions, no FMU files)."""

import textwrap

import pytest

from ocsim.cosim.errors import ScenarioError
from ocsim.cosim.fmu_file import FmuDescription
from ocsim.cosim.variables import Variable
from ocsim.line.scenario import LINE_PARAMETERS, parse_scenario

N = 3  # wind points of the fakes


def _geometry(start_vr, defaults):
    return [Variable(name, start_vr + i, "parameter", "Real", "fixed", start=defaults[name])
            for i, name in enumerate(defaults)]


def _describe(defaults_wind, defaults_cat, counts_wind, counts_cat):
    def describe(key, path):
        if key == "wind":
            vs = [Variable(f"wind_vx[{i}]", i, "output") for i in range(1, N + 1)]
            vs += _geometry(100, defaults_wind)
            return FmuDescription.from_variables(vs, model_name="wind",
                                                 build_options={"counts": counts_wind})
        vs = [Variable(f"wind_vx[{i}]", i, "input", start=0.0) for i in range(1, N + 1)]
        vs += _geometry(100, defaults_cat)
        return FmuDescription.from_variables(vs, model_name="catenary",
                                             build_options={"counts": counts_cat})

    describe.no_file_needed = True
    return describe


SEED = {"span_length": 50.0, "contact_wire_height": 5.3, "encumbrance": 1.6, "stagger": 0.3,
        "messenger_stagger_share": 1.0}
COUNTS = {"spans": 10, "wind_points_per_span": 5}


def _scenario(extra="", wind_params="", cat_params="", defaults_wind=SEED, defaults_cat=SEED,
              counts_wind=COUNTS, counts_cat=COUNTS):
    text = textwrap.dedent(f"""
        [simulation]
        stop_time = 1.0
        step_size = 0.01
        [fmus.wind]
        [fmus.catenary]
        [instances.wind]
        parameters = {{ {wind_params} }}
        [instances.catenary]
        parameters = {{ {cat_params} }}
        [[connections]]
        from = "wind.wind_vx[*]"
        to = "catenary.wind_vx[*]"
        """) + textwrap.dedent(extra)
    return parse_scenario(text, describe=_describe(defaults_wind, defaults_cat, counts_wind,
                                                   counts_cat))


def test_line_values_reach_every_fmu_that_has_the_parameter():
    sc = _scenario("[line]\nspan_length = 60.0\nstagger = 0.2\n")
    for inst in ("wind", "catenary"):
        assert sc.instances[inst].parameters["span_length"] == 60.0
        assert sc.instances[inst].parameters["stagger"] == 0.2
    assert sc.postprocess["span_length"] == 60.0  # the post-processing sees the same line


def test_the_messenger_stagger_is_declared_once_for_the_wind_layout_and_the_catenary():
    sc = _scenario("[line]\nmessenger_stagger_share = 0.0\n")
    for inst in ("wind", "catenary"):
        assert sc.instances[inst].parameters["messenger_stagger_share"] == 0.0
    with pytest.raises(ScenarioError, match=r"disagree on `messenger_stagger_share`: `wind` has "
                                            r"1.0, `catenary` has 0.0"):
        _scenario(cat_params="messenger_stagger_share = 0.0")


def test_an_instance_may_repeat_a_line_value_but_not_contradict_it():
    sc = _scenario("[line]\nspan_length = 60.0\n", wind_params="span_length = 60.0")
    assert sc.instances["wind"].parameters["span_length"] == 60.0
    with pytest.raises(ScenarioError, match=r"`instances.wind.parameters.span_length` = 55.0 "
                                            r"contradicts `line.span_length` = 60.0"):
        _scenario("[line]\nspan_length = 60.0\n", wind_params="span_length = 55.0")


def test_connected_fmus_that_disagree_on_the_geometry_are_an_error_naming_both_values():
    # one set explicitly on one FMU only (the trap of a span-length sweep set by hand)
    with pytest.raises(ScenarioError, match=r"disagree on `span_length`: `wind` has 55.0, "
                                            r"`catenary` has 50.0"):
        _scenario(wind_params="span_length = 55.0")
    # different defaults
    with pytest.raises(ScenarioError, match=r"disagree on `stagger`: `wind` has 0.3, "
                                            r"`catenary` has 0.2"):
        _scenario(defaults_cat={**SEED, "stagger": 0.2})
    # the same value written on both is fine, and so is [line] resolving the defaults' conflict
    _scenario(wind_params="stagger = 0.2", cat_params="stagger = 0.2")
    _scenario("[line]\nstagger = 0.25\n", defaults_cat={**SEED, "stagger": 0.2})


def test_connected_fmus_built_with_another_wind_point_layout_are_an_error():
    with pytest.raises(ScenarioError, match=r"other `wind_points_per_span`: `wind` 5, "
                                            r"`catenary` 10"):
        _scenario(counts_cat={"spans": 10, "wind_points_per_span": 10})


def test_line_table_errors():
    with pytest.raises(ScenarioError, match=r"unknown key `span_lenght` in \[line\].*did you mean "
                                            r"`span_length`"):
        _scenario("[line]\nspan_lenght = 60.0\n")
    with pytest.raises(ScenarioError, match=r"`line.span_length` = 'long'"):
        _scenario("[line]\nspan_length = 'long'\n")
    only_some = {k: SEED[k] for k in ("span_length", "stagger")}
    with pytest.raises(ScenarioError, match=r"`line.encumbrance`: no instance has a parameter"):
        _scenario("[line]\nencumbrance = 1.6\n", defaults_wind=only_some, defaults_cat=only_some)
    assert set(LINE_PARAMETERS) == set(SEED)


@pytest.mark.parametrize("counts,text", [
    ("{ spans = 500 }", r"`fmus.catenary.counts.spans` = 500 is outside the allowed range "
                        r"\[1, 200\]: choice: 200 spans"),
    ("{ droppers_per_span = 0 }", r"`fmus.catenary.counts.droppers_per_span` must be an "
                                  r"integer >= 1 \(an FMU has at least one of each\), got 0"),
    ("{ span = 3 }", r"unknown build count `fmus.catenary.counts.span`"),
])
def test_scenario_build_counts_are_checked_by_the_build_rule_before_anything(counts, text):
    """The counts of a scenario's FMU go through the same check as `ocsim build` (one table,
    COUNT_RANGES), with the scenario key, before the FMU is looked at or built."""
    def describe(key, path):
        raise AssertionError("the FMU was looked at before its counts were checked")

    describe.no_file_needed = True
    doc = textwrap.dedent(f"""
        [simulation]
        stop_time = 1.0
        step_size = 0.01
        [fmus.catenary]
        counts = {counts}
        [instances.catenary]
        """)
    with pytest.raises(ScenarioError, match=text) as exc:
        parse_scenario(doc, describe=describe)
    assert exc.value.key.startswith("fmus.catenary.counts")
