"""The catenary FMU's `param_set` switch: a named set fills every parameter not set
explicitly (ocsim_catenary.PARAMETER_SETS), in FMPy.

Glossary: set values = the chosen set's CatenaryParams fields, read from the pure model in a
subprocess (the test process must not import the FMU's package from the source tree while
FMUs shipping it run here: FMI-NOTES 1)."""
import pytest
from fmpy.fmi1 import FMICallException

from test_catenary_fmu import _names, _pure, _set_params, _step


@pytest.fixture(scope="module")
def sets():
    return _pure(sets=True)["sets"]


def _real_params(params):
    return {k: v for k, v in params.items() if isinstance(v, (int, float, list))
            and not isinstance(v, bool)}


@pytest.mark.parametrize("name", ["en50318-2002", "benchmark-2015"])
def test_param_set_alone_equals_every_value_written_out(built_fmus, fmu_instance, sets, name):
    path = built_fmus("catenary", spans=2, droppers_per_span=9)
    by_set, explicit = fmu_instance(path, "by_set"), fmu_instance(path, "explicit")
    x = sets[name]["dropper_x"][0] + sets[name]["span_length"] + 1.0
    by_set.init(param_set=name, **{"pantograph_x[1]": x})
    explicit.init(**_set_params(explicit, sets[name]), **{"pantograph_x[1]": x})
    assert by_set.errors() == [] and explicit.errors() == []
    # every numeric parameter reads back as the set's value
    values = _set_params(by_set, _real_params(sets[name]))
    reals = {k: v for k, v in values.items() if by_set.var[k].type == "Real"}
    assert by_set.get(list(reals)) == list(reals.values())
    # and the model is the same one, bit for bit, over a few steps
    outs = ["contact_z[1]"] + _names(by_set, "dropper_length", 18) + _names(by_set, "cw_dz", 11)
    for k in range(5):
        _step(by_set, k * 0.01, 0.01)
        _step(explicit, k * 0.01, 0.01)
        assert by_set.get(outs) == explicit.get(outs)


@pytest.mark.parametrize("before", [True, False])
def test_an_explicit_value_wins_in_either_order(built_fmus, fmu_instance, sets, before):
    path = built_fmus("catenary", spans=2, droppers_per_span=9)
    inst = fmu_instance(path)
    s = inst.slave
    s.setupExperiment(startTime=0.0)
    if before:
        inst.set(contact_tension=18000.0, param_set="en50318-2002")
    else:
        inst.set(param_set="en50318-2002", contact_tension=18000.0)
    assert inst.get(["contact_tension", "messenger_tension", "span_length"]) == [
        18000.0, sets["en50318-2002"]["messenger_tension"], sets["en50318-2002"]["span_length"]]
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert inst.errors() == []


def test_seed_set_is_the_fmu_default(built_fmus, fmu_instance):
    path = built_fmus("catenary")
    a, b = fmu_instance(path, "a"), fmu_instance(path, "b")
    a.init(**{"pantograph_x[1]": 12.0})
    b.init(param_set="seed-2018", **{"pantograph_x[1]": 12.0})
    outs = ["contact_z[1]"] + _names(a, "dropper_length", 10)
    assert a.get(outs) == b.get(outs)


@pytest.mark.parametrize("droppers, values, text", [
    (9, {"param_set": "en50318"}, "`param_set` must be one of seed-2018, en50318-2002, "
                                  "benchmark-2015, got 'en50318' (did you mean"),
    (5, {"param_set": "en50318-2002"}, "`param_set` = 'en50318-2002' has 9 droppers per span, "
                                       "the build has `droppers_per_span` = 5"),
])
def test_bad_param_set_fails_initialisation_naming_it(built_fmus, fmu_instance, droppers,
                                                      values, text):
    inst = fmu_instance(built_fmus("catenary", droppers_per_span=droppers))
    inst.init(**values)
    assert any(text in m and "initialisation" in m for m in inst.errors()), inst.messages
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
        _step(inst, 0.0, 0.01)
