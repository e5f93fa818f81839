"""Property-based fuzzing of scenario values (hypothesis): whatever a user writes into a
scenario or `--set`, loading it either succeeds or raises a ScenarioError naming the key — never
another exception, never a hang (fake model descriptions, no FMU files)."""
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fakes import LINE_FAKES, LINE_FAKES_TOML, describe_line_fakes
from ocsim.cosim.errors import ScenarioError
from ocsim.line.scenario import parse_scenario

FAKES = LINE_FAKES
_describe = describe_line_fakes

BASE = LINE_FAKES_TOML


#: the values a careless or hostile `--set` can give: NaN, ±inf, zero, negative, huge, tiny,
#: wrong types, wrong lengths
NASTY = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0, 0.0, -1, -1e-300, 1e308, 5e-324, 2**63,
                     -(2**63), True, False, "", "x", "0.001", [], [1.0, 2.0], {}, {"a": 1}]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False), max_size=3),
)

KEYS = st.sampled_from([
    "simulation.stop_time", "simulation.step_size", "simulation.start_time",
    "simulation.output_interval", "simulation.seed", "simulation.algorithm", "simulation.order",
    "simulation.init_order", "instances.catenary.step_multiple", "instances.catenary.fmu",
    "instances.catenary.parameters.m", "instances.catenary.parameters.uplift_ratio[*]",
    "instances.pantograph1.parameters.speed", "instances.pantograph1.parameters.nonesuch",
    "record.signals", "record.format", "record.chunk_rows", "postprocess.spans", "postprocess.span_length",
    "postprocess.en50318_speed", "postprocess.catenary", "line.span_length", "line.stagger",
    "algorithm_options.rtol", "title", "fmus.catenary.counts.spans",
])


def _load(overrides):
    try:
        sc = parse_scenario(BASE, describe=_describe, overrides=overrides)
    except ScenarioError as exc:
        assert str(exc).strip(), "an empty message"
        return None
    sc.make_algorithm()  # algorithm options are checked when the algorithm is made
    return sc


# derandomize: the same 600 examples in every CI run (a failure is reproducible)
@settings(max_examples=600, deadline=2000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(overrides=st.dictionaries(KEYS, NASTY, min_size=1, max_size=3))
def test_any_override_loads_or_is_a_scenario_error(overrides):
    try:
        sc = _load(overrides)
    except ScenarioError:
        return   # from make_algorithm: a bad algorithm option
    if sc is None:
        return
    # what loaded is consistent: a whole number of steps of a finite, positive step
    assert sc.n_steps >= 1 and math.isfinite(sc.step_size) and sc.step_size > 0
    assert math.isclose(sc.start_time + sc.n_steps * sc.step_size, sc.stop_time, rel_tol=1e-9,
                        abs_tol=1e-12)
    for inst in sc.instances.values():
        for value in inst.parameters.values():
            assert not (isinstance(value, float) and not math.isfinite(value))
    chunk = sc.record_chunk_rows
    assert chunk is None or (type(chunk) is int and 1 <= chunk <= 1_000_000)


def test_record_chunk_rows_is_a_whole_number_of_rows_named_in_its_error():
    import pytest

    assert parse_scenario(BASE, describe=_describe,
                          overrides={"record.chunk_rows": 64}).record_chunk_rows == 64
    for bad in (0, 2.0, True, "256", 1_000_001):
        with pytest.raises(ScenarioError, match=r"`record.chunk_rows` \(rows buffered between "
                                                r"writes of the results file\) must be an "
                                                r"integer from 1 to 1000000, got"):
            parse_scenario(BASE, describe=_describe, overrides={"record.chunk_rows": bad})


def test_a_run_too_long_to_count_is_refused_with_the_limit():
    import pytest

    with pytest.raises(ScenarioError, match=r"1e\+308 − 0.0\) / 0.001 = inf steps: must be a "
                                            r"finite whole number ≤ 2\*\*53"):
        parse_scenario(BASE, describe=_describe, overrides={"simulation.stop_time": 1e308})
    with pytest.raises(ScenarioError, match=r"`simulation.order` = 'catenary' must be a list of "
                                            r"strings"):
        parse_scenario(BASE, describe=_describe, overrides={"simulation.order": "catenary"})


def test_a_set_run_says_its_overrides_in_its_title():
    """The plots and the manifest of a `--set` run must not show the base scenario's values
    alone (a U = 10 m/s run titled "U = 20 m/s")."""
    base = parse_scenario(BASE, describe=_describe)
    sc = parse_scenario(BASE, describe=_describe,
                        overrides={"simulation.stop_time": 2.0,
                                   "instances.pantograph1.parameters.speed": 70.0})
    assert sc.title == f"{base.title} [simulation.stop_time = 2.0, pantograph1.speed = 70.0]"
