"""``ocsim export-ssp``: the archive holds what the scenario says, read back with pyssp-standard
and validated against the SSP 1.0 schemas that pyssp-standard ships (SystemStructure
Description 1.0 in its XSD 1.1 variant, as pyssp-standard itself checks an SSD, and
ParameterValues 1.0).

Glossary: h communication step [s], m step multiple of an instance."""
from __future__ import annotations

import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from ocsim.cosim.ssp import (NAMESPACES, OSP_NAME, PARAMETER_SET, SSD_NAME, SspError,
                                    export_ssp, step_size_hint)
from ocsim.line.scenario import load_scenario

pyssp = pytest.importorskip("pyssp_standard")
xmlschema = pytest.importorskip("xmlschema")
from pyssp_standard.ssp import SSP  # noqa: E402
from pyssp_standard.ssv import SSV  # noqa: E402
from pyssp_standard.standard import ModelicaStandard  # noqa: E402

H = 0.0005


@pytest.fixture(scope="module")
def scenario(built_fmus, tmp_path_factory):
    """Wind (decimated, m = 10) → catenary ↔ pantograph, with Real, Integer, Boolean and
    String parameters."""
    wind, cat, pan = built_fmus("wind"), built_fmus("catenary"), built_fmus("pantograph")
    d = tmp_path_factory.mktemp("ssp_scenario")
    (d / "s.toml").write_text(f"""
title = "SSP export test"
[simulation]
start_time = 0.5
stop_time = 0.6
step_size = {H}
seed = 7
[fmus.wind]
path = "{wind}"
[fmus.catenary]
path = "{cat}"
[fmus.pantograph]
path = "{pan}"
[instances.wind]
step_multiple = 10
[instances.wind.parameters]
mean_speed = 12.5
[instances.catenary]
[instances.catenary.parameters]
span_length = 50.0
wind_enabled = true
[instances.pantograph1]
fmu = "pantograph"
[instances.pantograph1.parameters]
model = "dsa380"
x0 = 3.0
[[connections]]
from = "wind.wind_vx[*]"
to = "catenary.wind_vx[*]"
[[connections]]
from = "pantograph1.contact_force"
to = "catenary.contact_force[1]"
[[connections]]
from = "catenary.contact_z[1]"
to = "pantograph1.wire_z"
""", encoding="utf-8")
    return load_scenario(d / "s.toml")


@pytest.fixture(scope="module")
def archive(scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp") / "system.ssp"
    export_ssp(scenario, out)
    return out


def test_archive_holds_the_fmus_unchanged_and_one_ssv_per_parameterised_instance(scenario, archive):
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        for spec in scenario.fmus.values():
            assert zf.read(f"resources/{spec.path.name}") == spec.path.read_bytes()
    assert names == {SSD_NAME, OSP_NAME, "resources/WindField.fmu", "resources/Catenary.fmu",
                     "resources/Pantograph.fmu", "resources/wind.ssv", "resources/catenary.ssv",
                     "resources/pantograph1.ssv"}


def test_ssd_and_ssv_validate_against_the_ssp_1_0_schemas(archive, tmp_path):
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    schemas = ModelicaStandard.schemas
    assert "Version: 1.0" in Path(schemas["ssd11"]).read_text(encoding="utf-8")
    xmlschema.validate(tmp_path / SSD_NAME, xmlschema.XMLSchema11(schemas["ssd11"]))
    for ssv in (tmp_path / "resources").glob("*.ssv"):
        xmlschema.validate(ssv, xmlschema.XMLSchema10(schemas["ssv"]))


def test_pyssp_reads_components_connectors_connections_and_experiment(scenario, archive):
    with SSP(archive, mode="r") as ssp:
        ssd = ssp.system_structure
        assert ssd.version == "1.0"
        comps = {c.name: c for c in ssd.system.elements}
        assert list(comps) == list(scenario.instances)
        for name, comp in comps.items():
            inst = scenario.instances[name]
            variables = scenario.fmus[inst.fmu].description.variables
            assert comp.source == f"resources/{scenario.fmus[inst.fmu].path.name}"
            want = {(n, v.causality, v.base_type) for n, v in variables.items()
                    if v.causality in ("input", "output", "parameter")}
            got = {(c.name, c.kind, type(c.type_).__name__.removeprefix("Type")) for c in comp.connectors}
            assert got == want
            assert [b.source for b in comp.parameter_bindings] == [f"resources/{name}.ssv"]
        conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector)
                 for c in ssd.connections()]
        assert conns == [(c.source, c.source_variable.name, c.target, c.target_variable.name)
                         for c in scenario.connections]
        exp = ssd.default_experiment
        assert (exp.start_time, exp.stop_time) == (0.5, 0.6)


def test_parameter_values_round_trip_with_their_types(scenario, archive, tmp_path):
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    for name, inst in scenario.instances.items():
        ssv = SSV(tmp_path / "resources" / f"{name}.ssv")
        assert ssv.name == PARAMETER_SET
        got = {}
        for p in ssv.parameters:
            text = p["type_value"].parameter["value"]
            kind = p["type_name"]
            got[p["name"]] = {"Real": float, "Integer": int, "String": str,
                              "Boolean": lambda s: {"true": True, "false": False}[s]}[kind](text)
            assert kind == scenario.variables(name)[p["name"]].base_type
        assert got == inst.parameters       # floats exactly: repr round-trips
    assert scenario.instances["wind"].parameters["seed"] == 7     # the scenario's seed too


def test_base_step_and_the_decimated_instance_step_size_hint(scenario, archive):
    with zipfile.ZipFile(archive) as zf:
        ssd = ET.fromstring(zf.read(SSD_NAME))
        osp = ET.fromstring(zf.read(OSP_NAME))
    alg = ssd.find("ssd:DefaultExperiment//osp:FixedStepAlgorithm", NAMESPACES)
    assert float(alg.get("baseStepSize")) == H
    hints = {c.get("name"): c.find(".//osp:StepSizeHint", NAMESPACES)
             for c in ssd.iter(f"{{{NAMESPACES['ssd']}}}Component")}
    assert float(hints["wind"].get("value")) == 10 * H
    # an OSP annotation without a hint makes ecos read a hint of 0: only decimated ones
    assert hints["catenary"] is None and hints["pantograph1"] is None
    ons = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    assert float(osp.find("o:BaseStepSize", ons).text) == H
    sims = {s.get("name"): s for s in osp.find("o:Simulators", ons)}
    assert float(sims["wind"].get("stepSize")) == 10 * H and "stepSize" not in sims["catenary"].attrib
    assert len(osp.find("o:Connections", ons)) == len(scenario.connections)


@pytest.mark.parametrize("h, m", [(0.0005, 10), (0.00025, 4), (0.1, 3), (0.001, 7)])
def test_step_size_hint_reads_as_the_multiple_in_libcosim_and_ecos(h, m):
    hint = step_size_hint(h, m)
    assert int(hint * 1e9) % int(h * 1e9) == 0 and int(hint * 1e9) // int(h * 1e9) == m  # libcosim
    assert math.ceil(hint / h) == m                                                       # ecos


def test_step_size_hint_refuses_a_step_below_a_nanosecond():
    with pytest.raises(SspError, match="whole number of nanoseconds"):
        step_size_hint(1e-10, 3)


def test_cli_export_ssp_and_its_bad_input(tmp_path, capsys, monkeypatch, scenario):
    from ocsim.cli import main

    assert main(["export-ssp", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "a.ssp")]) == 2
    assert "scenario" in capsys.readouterr().err
    assert main(["export-ssp", str(scenario.path), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["export-ssp", str(scenario.path), "--out", str(tmp_path / "s.ssp"),
                 "--set", "simulation.stop_time=0.55"]) == 0
    with zipfile.ZipFile(tmp_path / "s.ssp") as zf:
        exp = ET.fromstring(zf.read(SSD_NAME)).find("ssd:DefaultExperiment", NAMESPACES)
    assert float(exp.get("stopTime")) == 0.55
