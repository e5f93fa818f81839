"""ocsim.line.build: the FMU identity and the dependencies come from the slave file (read
with ast), and ``add_model_structure`` writes <ModelStructure> from that declaration."""
import xml.etree.ElementTree as ET

import pytest

from ocsim.line.build import (FMU_SOURCES, BuildError, add_model_structure,
                                slave_declarations)

XML = b"""<?xml version="1.0" encoding="utf-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M">
<ModelVariables>
<ScalarVariable name="p" valueReference="0" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
<ScalarVariable name="u[1]" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="u[2]" valueReference="2" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="w" valueReference="3" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="y[1]" valueReference="4" causality="output" initial="calculated"><Real/></ScalarVariable>
<ScalarVariable name="y[2]" valueReference="5" causality="output" initial="calculated"><Real/></ScalarVariable>
</ModelVariables>
<ModelStructure><Outputs><Unknown index="5"/><Unknown index="6"/></Outputs></ModelStructure>
</fmiModelDescription>"""


def _table(xml, tag):
    node = ET.fromstring(xml).find("ModelStructure").find(tag)
    return [(u.get("index"), u.get("dependencies")) for u in node]


def test_dependencies_by_index_and_by_base_name_plus_parameters_in_initialisation():
    out = add_model_structure(XML, {"outputs": {"y": ("u[k]",)},
                                    "initial": {"y": ("w",)}})
    # indices are 1-based positions in ModelVariables: p=1, u[1]=2, u[2]=3, w=4, y[1]=5
    assert _table(out, "Outputs") == [("5", "2"), ("6", "3")]
    assert _table(out, "InitialUnknowns") == [("5", "1 4"), ("6", "1 4")]


def test_no_feedthrough_is_an_empty_list():
    out = add_model_structure(XML, {"outputs": {"y": ()}, "initial": {"y": ()}})
    assert _table(out, "Outputs") == [("5", ""), ("6", "")]
    assert _table(out, "InitialUnknowns") == [("5", "1"), ("6", "1")]


@pytest.mark.parametrize("declaration, text", [
    ({"outputs": {}, "initial": {"y": ()}}, "output `y[1]` has no entry in the slave's "
                                            "`dependencies['outputs']`"),
    ({"outputs": {"y": ("v",)}, "initial": {"y": ()}}, "names `v`, which is not an input"),
    ({"outputs": {"y": ("w[k]",)}, "initial": {"y": ()}}, "there is no input `w[1]`"),
    ({"outputs": {"y": (), "z": ()}, "initial": {"y": ()}}, "outputs the FMU does not have: "
                                                            "['z']"),
])
def test_a_declaration_that_does_not_fit_the_fmu_fails_the_build(declaration, text):
    with pytest.raises(BuildError, match=None) as info:
        add_model_structure(XML, declaration)
    assert text in str(info.value)


@pytest.mark.parametrize("kind, identifier", [("wind", "WindField"), ("catenary", "Catenary"),
                                              ("pantograph", "Pantograph")])
def test_model_identifier_is_the_slaves_model_name(kind, identifier):
    source = FMU_SOURCES[kind]
    declared = slave_declarations(source.folder / source.script)
    assert source.model_identifier == declared["model_name"] == identifier
    assert set(declared["dependencies"]) == {"outputs", "initial"}


def test_a_non_literal_declaration_is_refused(tmp_path):
    script = tmp_path / "slave.py"
    script.write_text("class S:\n    model_name = 'S'\n    dependencies = dict(outputs={})\n")
    with pytest.raises(BuildError, match="`S.dependencies` in slave.py must be a literal"):
        slave_declarations(script)
