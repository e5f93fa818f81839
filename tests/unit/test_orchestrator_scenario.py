"""Scenario loading and checking with fake model descriptions (no FMU files)."""

import textwrap

import pytest

from ocsim.cosim.errors import ScenarioError
from ocsim.cosim.fmu_file import FmuDescription
from ocsim.cosim.variables import expand_names
from ocsim.line.scenario import parse_scenario
from fakes import FailingSlave, FakePantograph, FakeSource, FakeWire

FAKES = {"catenary": lambda n="catenary": FakeWire(n, n_supports=4),
         "pantograph": FakePantograph, "wind": FakeSource, "failing": FailingSlave}


def fake_describe(key, path):
    kind = key.split("_")[0]
    return FmuDescription.from_variables(FAKES[kind]().variables, guid=f"{{guid-{kind}}}",
                                         model_name=kind,
                                         build_options={"kind": kind, "counts": {"spans": 3}})


fake_describe.no_file_needed = True

BASE = """
title = "fake coupled run"
[simulation]
stop_time = 0.5
step_size = 0.001
output_interval = 0.002
algorithm = "gauss-seidel"
order = ["wind", "catenary", "pantograph*"]
seed = 3

[fmus.catenary]
[fmus.pantograph]
[fmus.wind]

[instances.wind]
step_multiple = 5
[instances.catenary]
parameters = { m = 10.0, k = 2000.0, "uplift_ratio[*]" = 0.5 }
[instances.pantograph1]
fmu = "pantograph"
parameters = { kc = 2000.0, speed = 80.0 }

[[connections]]
from = "catenary.contact_z"
to = "pantograph1.wire_z"
[[connections]]
from = "catenary.contact_vz"
to = "pantograph1.wire_vz"
[[connections]]
from = "pantograph1.contact_force"
to = "catenary.contact_force"

[record]
signals = ["catenary.contact_z", "pantograph*.head_z", "wind.value"]

[postprocess]
span_length = 10.0
spans = [2, 3]
"""


def load(text=BASE):
    return parse_scenario(textwrap.dedent(text), describe=fake_describe)


def test_loads_and_expands():
    sc = load()
    assert sc.n_steps == 500 and sc.output_stride == 2
    assert sc.order == ["wind", "catenary", "pantograph1"]
    assert sc.instances["catenary"].parameters == {
        "m": 10.0, "k": 2000.0, **{f"uplift_ratio[{j}]": 0.5 for j in range(1, 5)}}
    assert sc.instances["wind"].parameters == {"seed": 3}  # scenario seed to the `seed` parameter
    assert [str(c) for c in sc.connections] == [
        "catenary.contact_z -> pantograph1.wire_z", "catenary.contact_vz -> pantograph1.wire_vz",
        "pantograph1.contact_force -> catenary.contact_force"]
    names = [f"{i}.{v.name}" for i, v in sc.record]
    # requested signals, then those post-processing needs (force, position, uplift)
    assert names[:3] == ["catenary.contact_z", "pantograph1.head_z", "wind.value"]
    assert {"pantograph1.contact_force", "pantograph1.x", "catenary.support_uplift[4]"} <= set(names)
    assert sc.postprocess["pantographs"] == ["pantograph1"] and sc.postprocess["catenary"] == "catenary"
    alg = sc.make_algorithm()
    assert alg.name == "gauss-seidel" and alg.step_size == 0.001


def test_expand_names_ranges_and_globs():
    names = [f"x[{i}]" for i in range(1, 13)] + ["xx", "y"]
    assert expand_names("x[*]", names, what="v", key="k") == [f"x[{i}]" for i in range(1, 13)]
    assert expand_names("x[2:4]", names, what="v", key="k") == ["x[2]", "x[3]", "x[4]"]
    assert expand_names("x[1?]", names, what="v", key="k") == ["x[10]", "x[11]", "x[12]"]
    with pytest.raises(ScenarioError, match=r"index 13 does not exist; `x\[i\]` has i = 1 … 12"):
        expand_names("x[11:13]", names, what="v", key="k")
    with pytest.raises(ScenarioError, match="did you mean `xx`"):
        expand_names("xxy", names, what="v", key="k")


@pytest.mark.parametrize("old, new, message", [
    ("m = 10.0, k = 2000.0", "m = 10.0, kk = 2000.0",
     r"unknown parameter of `catenary` `kk`; did you mean `k`"),
    ("m = 10.0,", 'm = "heavy",', r"`instances.catenary.parameters.m` = 'heavy': variable `m` is Real, got a str"),
    ("m = 10.0,", "contact_z = 1.0,", r"variable `contact_z` has causality `output`"),
    ('"uplift_ratio[*]" = 0.5', '"uplift_ratio[*]" = [0.5, 0.4]', r"has 2 values for 4 variables"),
    ('to = "pantograph1.wire_z"', 'to = "pantograph1.head_z"',
     r"target `pantograph1.head_z` has causality `output`, rule: a connection ends at an `input`"),
    ('from = "catenary.contact_z"', 'from = "catenary.contact_force"',
     r"source `catenary.contact_force` has causality `input`"),
    ('from = "pantograph1.contact_force"', 'from = "pantograph1.in_contact"',
     r"type mismatch, `pantograph1.in_contact` is Boolean but `catenary.contact_force` is Real"),
    ('to = "pantograph1.wire_vz"', 'to = "pantograph1.wire_z"', r"input `pantograph1.wire_z` is fed twice"),
    ('to = "pantograph1.wire_z"', 'to = "pantograph2.wire_z"',
     r"unknown instance `pantograph2`; did you mean `pantograph1`"),
    ('from = "catenary.contact_z"', 'from = "catenary.contact_zz"', r"did you mean `contact_z`"),
    ("[simulation]", "[simulaton]", r"unknown key `simulaton` in the scenario; did you mean `simulation`"),
    ("step_size = 0.001", "step_size = 0.3", r"must be a whole number"),
    ("output_interval = 0.002", "output_interval = 0.0015", r"`output_interval` / `step_size`"),
    ('algorithm = "gauss-seidel"', 'algorithm = "gaus-seidel"', r"did you mean `gauss-seidel`"),
    ('"wind.value"]', '"wind.valu"]', r"did you mean `value`"),
    ("step_multiple = 5", "step_multiple = 0", r"`instances.wind.step_multiple` = 0 must be an integer ≥ 1"),
    ('fmu = "pantograph"', 'fmu = "pantograf"', r"did you mean `pantograph`"),
    ('order = ["wind", "catenary", "pantograph*"]', 'order = ["catenary"]',
     r"missing \['wind', 'pantograph1'\]"),
])
def test_scenario_errors(old, new, message):
    assert old in BASE  # the edit applies (a test that edits nothing would pass vacuously)
    with pytest.raises(ScenarioError, match=message):
        load(BASE.replace(old, new, 1))


def test_connected_input_cannot_be_a_parameter():
    text = BASE.replace("kc = 2000.0,", "kc = 2000.0, wire_z = 0.1,")
    with pytest.raises(ScenarioError, match="connected and also given as a parameter"):
        load(text)


def test_invalid_toml_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load("[simulation\nstop_time = 1")


def test_missing_fmu_without_builder(tmp_path):
    text = BASE.replace("[fmus.catenary]", '[fmus.catenary]\npath = "nowhere/Catenary.fmu"')
    with pytest.raises(ScenarioError, match=r"FMU `catenary` not found at .*no builder given"):
        parse_scenario(text, base_dir=tmp_path)


def test_builder_called_for_missing_fmu(tmp_path):
    calls = []

    def builder(kind, out_dir, counts):
        calls.append((kind, counts))
        raise RuntimeError("sources missing")

    text = BASE.replace("[fmus.catenary]", "[fmus.catenary]\ncounts = { spans = 3 }")
    with pytest.raises(ScenarioError, match="building FMU `catenary` .*failed: sources missing"):
        parse_scenario(text, base_dir=tmp_path, builder=builder)
    assert calls == [("catenary", {"spans": 3})]


# -- pantographs stay on the line ----------------------------------------------------------------
class _LineWire(FakeWire):
    """A fake catenary with the line variables the check reads: `span_length` and
    `pantograph_x[1]`; built (fake_describe) with 3 spans, so its line is [0, 3·10] m."""

    def __init__(self, name="catenary"):
        super().__init__(name, n_supports=4)
        self._declare("span_length", "parameter", start=10.0)
        self._declare("pantograph_x[1]", "input", start=0.0)


def _line_describe(key, path):
    if key == "catenary":
        return FmuDescription.from_variables(_LineWire().variables, guid="{guid-line}",
                                             model_name="catenary",
                                             build_options={"kind": "catenary",
                                                            "counts": {"spans": 3}})
    return fake_describe(key, path)


_line_describe.no_file_needed = True
_ON_LINE = BASE + """
[[connections]]
from = "pantograph1.x"
to = "catenary.pantograph_x[1]"
"""


def _load_on_line(speed, x0=0.0):
    text = _ON_LINE.replace("speed = 80.0", f"speed = {speed!r}, x0 = {x0!r}")
    return parse_scenario(textwrap.dedent(text), describe=_line_describe)


@pytest.mark.parametrize("speed", [50.0, 60.0])     # x(0.5 s) = 25 m; 30 m = the end, exactly
def test_a_pantograph_on_the_line_for_the_whole_run_loads(speed):
    assert _load_on_line(speed).stop_time == 0.5


def test_a_pantograph_that_would_run_off_the_line_is_refused_at_load():
    # 3 spans of 10 m: 80 m/s for 0.5 s reaches 40 m; it leaves the line at 30/80 = 0.375 s
    with pytest.raises(ScenarioError, match=(
            r"`pantograph1` is off the line of `catenary` at `simulation.stop_time` = 0.5 s "
            r"\(x0 \+ speed·t = 0 \+ 80·0.5\): x = 40 m, the line is \[0, 30\] m \(3 spans of "
            r"10 m\); it leaves the line at t = 0.375 s")) as err:
        _load_on_line(80.0)
    assert err.value.key == "simulation.stop_time"
    with pytest.raises(ScenarioError, match=r"at the start \(`instances.pantograph1.parameters.x0`"
                                            r" = -1 m\): x = -1 m") as err:
        _load_on_line(10.0, x0=-1.0)
    assert err.value.key == "instances.pantograph1.parameters.x0"
