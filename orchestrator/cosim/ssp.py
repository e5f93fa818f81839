"""Export a loaded scenario as an SSP 1.0 archive (and libcosim's OSP system structure).

``ocsim export-ssp SCENARIO --out system.ssp`` writes one zip file::

    SystemStructure.ssd          SSP 1.0 system: components, connectors, connections,
                                 parameter bindings, default experiment
    resources/<File>.fmu         the scenario's FMU files, as they are
    resources/<instance>.ssv     the instance's parameter values (SSP 1.0 parameter set)
    OspSystemStructure.xml       the same system for libcosim's OSP loader (paths relative
                                 to the archive root: unzip and load the XML)

What the readers need (read from their sources, libcosim ``src/cosim/ssp/ssp_parser.cpp``,
``src/cosim/osp_config_parser.cpp`` and ecos ``src/ecos/ssp/ssp.cpp``):

- Both parse the XML without namespace awareness (boost property_tree, pugixml): elements
  must carry exactly the prefixes ``ssd:``, ``ssc:``, ``ssv:``, ``osp:``.
- The base step is the OSP annotation of the default experiment
  (``osp:Algorithm/osp:FixedStepAlgorithm@baseStepSize``); libcosim takes it from there, ecos
  from its caller (``EcosSimulation(step_size=...)``). A decimated instance (step multiple
  m > 1) gets ``osp:StepSizeHint value = m·h``; libcosim truncates it to whole nanoseconds and
  divides by the base step, ecos takes ``ceil(hint / h)``: the exporter checks that both give
  m and refuses a step that does not.
- Parameter sets: every SSV is named :data:`PARAMETER_SET` (ecos applies sets by name to all
  components at once, ``sim.init(parameter_set="scenario")``; libcosim applies each component's
  first set). libcosim only *warns* about a parameter it cannot apply: check results.
- An annotation ``com.opensimulationplatform`` on a component makes ecos read a step-size hint
  from it (0 if absent), so only decimated components carry one.

Depends only on these attributes of a loaded :class:`~ocsim.cosim.system.Scenario`:
``fmus[key].path``, ``fmus[key].description.variables``, ``instances[name].fmu``,
``.parameters``, ``.step_multiple``, ``connections`` (``source``, ``source_variable.name``,
``target``, ``target_variable.name``), ``start_time``, ``stop_time``, ``step_size``, ``title``.
"""
from __future__ import annotations

import dataclasses
import math
import zipfile
from pathlib import Path
from typing import Any, Mapping
from xml.etree import ElementTree as ET

from .errors import ScenarioError

__all__ = ["export_ssp", "SspExport", "SspError", "PARAMETER_SET", "NAMESPACES", "SSD_NAME",
           "OSP_NAME", "step_size_hint"]

#: name of every parameter set written (ecos applies a set by this name)
PARAMETER_SET = "scenario"
SSD_NAME = "SystemStructure.ssd"
OSP_NAME = "OspSystemStructure.xml"
NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_SYSTEM_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
OSP_ANNOTATION = "com.opensimulationplatform"
_KINDS = {"input": "input", "output": "output", "parameter": "parameter"}
_TYPES = ("Real", "Integer", "Boolean", "String")


class SspError(ScenarioError):
    """The scenario cannot be exported as it is (the message names the value and the rule)."""


@dataclasses.dataclass
class SspExport:
    """What :func:`export_ssp` wrote."""

    path: Path
    components: list[str]
    connections: int
    parameters: dict[str, int]          # instance → number of parameter values in its SSV
    resources: list[str]                # archive names under resources/


def _q(prefix: str, tag: str) -> str:
    return f"{{{NAMESPACES[prefix]}}}{tag}"


def _format(type_: str, value: Any) -> str:
    """A value as SSP/OSP text: shortest round-trip repr for Real (strtod and boost's
    lexical_cast read it back exactly), xs:boolean spelling for Boolean."""
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Integer":
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    return str(value)


def _nanoseconds(t: float) -> int:
    """libcosim's ``to_duration``: seconds as double → nanoseconds, truncated."""
    return int(t * 1e9)


def step_size_hint(step_size: float, multiple: int) -> float:
    """[s] The StepSizeHint that libcosim (whole nanoseconds, integer division) and ecos
    (``ceil(hint / h)``) both turn into the decimation factor ``multiple``; SspError if none of
    the floats next to ``multiple·step_size`` does."""
    if _nanoseconds(step_size) < 1:
        raise SspError(f"`step_size` = {step_size!r} s is less than a nanosecond, libcosim's time "
                       "unit; rule: a step must be a whole number of nanoseconds")
    want = multiple * step_size
    candidates = [want, math.nextafter(want, 0.0), math.nextafter(want, math.inf)]
    base_ns = _nanoseconds(step_size)
    for hint in candidates:
        libcosim = _nanoseconds(hint) // base_ns if _nanoseconds(hint) % base_ns == 0 else None
        ecos = max(1, math.ceil(hint / step_size))
        if libcosim == multiple and ecos == multiple:
            return hint
    raise SspError(f"step multiple {multiple} of `step_size` = {step_size!r} s has no step-size "
                   "hint that libcosim (whole nanoseconds) and ecos (ceil(hint/h)) both read as "
                   f"{multiple}; choose a step size that is a whole number of nanoseconds")


def _check_time(name: str, t: float) -> None:
    if _nanoseconds(t) != round(t * 1e9):
        raise SspError(f"`simulation.{name}` = {t!r} s is not a whole number of nanoseconds as "
                       "libcosim reads it (it truncates seconds to integer nanoseconds); rule: "
                       "times and steps must be whole nanoseconds")


def _resource_names(scenario) -> dict[str, str]:
    """FMU key → archive name ``resources/<file>.fmu`` (prefixed by the key if two files have
    the same name)."""
    names: dict[str, str] = {}
    taken: set[str] = set()
    for key, spec in scenario.fmus.items():
        name = f"resources/{Path(spec.path).name}"
        if name in taken:
            name = f"resources/{key}_{Path(spec.path).name}"
        taken.add(name)
        names[key] = name
    return names


def _connectors(variables: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    """(name, kind, type) of every input, output and parameter, in model-description order."""
    out = []
    for name, v in variables.items():
        kind = _KINDS.get(v.causality)
        if kind is None or v.base_type not in _TYPES:
            continue
        out.append((name, kind, v.base_type))
    return out


def _register_prefixes() -> None:
    # libcosim and ecos match the literal prefixes, so ElementTree must use exactly these
    for prefix, uri in NAMESPACES.items():
        ET.register_namespace(prefix, uri)


def _write_ssv(instance, variables) -> bytes:
    _register_prefixes()
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for name, value in instance.parameters.items():
        type_ = variables[name].base_type
        if type_ not in _TYPES:
            raise SspError(f"parameter `{instance.name}.{name}` has type {type_}; SSP export "
                           f"supports {', '.join(_TYPES)}")
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
        ET.SubElement(p, _q("ssv", type_), {"value": _format(type_, value)})
    return _xml(root)


def _xml(root: ET.Element) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def _ssd(scenario, resources: Mapping[str, str]) -> bytes:
    _register_prefixes()
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.title,
                       "generationTool": "ocsim export-ssp"})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": "system",
                                                       "description": scenario.title})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for name, inst in scenario.instances.items():
        variables = scenario.fmus[inst.fmu].description.variables
        comp = ET.SubElement(elements, _q("ssd", "Component"),
                             {"name": name, "type": "application/x-fmu-sharedlibrary",
                              "source": resources[inst.fmu]})
        conns = ET.SubElement(comp, _q("ssd", "Connectors"))
        for cname, kind, type_ in _connectors(variables):
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": cname, "kind": kind})
            ET.SubElement(c, _q("ssc", type_))
        if inst.parameters:
            bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
            ET.SubElement(bindings, _q("ssd", "ParameterBinding"),
                          {"source": f"resources/{name}.ssv"})
        if inst.step_multiple > 1:
            ann = ET.SubElement(ET.SubElement(comp, _q("ssd", "Annotations")),
                                _q("ssc", "Annotation"), {"type": OSP_ANNOTATION})
            ET.SubElement(ann, _q("osp", "StepSizeHint"),
                          {"value": repr(step_size_hint(scenario.step_size, inst.step_multiple))})
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for c in scenario.connections:
        ET.SubElement(connections, _q("ssd", "Connection"),
                      {"startElement": c.source, "startConnector": c.source_variable.name,
                       "endElement": c.target, "endConnector": c.target_variable.name})
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                        {"startTime": repr(float(scenario.start_time)),
                         "stopTime": repr(float(scenario.stop_time))})
    ann = ET.SubElement(ET.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        {"type": OSP_ANNOTATION})
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"),
                  {"baseStepSize": repr(float(scenario.step_size))})
    return _xml(root)


def _osp(scenario, resources: Mapping[str, str]) -> bytes:
    """libcosim's OspSystemStructure.xml (schema version 0.1, validated by libcosim on load)."""
    def q(tag):   # unprefixed names in the default namespace declared on the root
        return tag

    root = ET.Element(q("OspSystemStructure"), {"xmlns": OSP_SYSTEM_NS, "version": "0.1"})
    ET.SubElement(root, q("StartTime")).text = repr(float(scenario.start_time))
    ET.SubElement(root, q("EndTime")).text = repr(float(scenario.stop_time))
    ET.SubElement(root, q("BaseStepSize")).text = repr(float(scenario.step_size))
    ET.SubElement(root, q("Algorithm")).text = "fixedStep"
    sims = ET.SubElement(root, q("Simulators"))
    for name, inst in scenario.instances.items():
        attrs = {"name": name, "source": resources[inst.fmu]}
        if inst.step_multiple > 1:
            attrs["stepSize"] = repr(step_size_hint(scenario.step_size, inst.step_multiple))
        sim = ET.SubElement(sims, q("Simulator"), attrs)
        if inst.parameters:
            variables = scenario.fmus[inst.fmu].description.variables
            ivs = ET.SubElement(sim, q("InitialValues"))
            for pname, value in inst.parameters.items():
                type_ = variables[pname].base_type
                iv = ET.SubElement(ivs, q("InitialValue"), {"variable": pname})
                ET.SubElement(iv, q(type_), {"value": _format(type_, value)})
    conns = ET.SubElement(root, q("Connections"))
    for c in scenario.connections:
        vc = ET.SubElement(conns, q("VariableConnection"))
        ET.SubElement(vc, q("Variable"), {"simulator": c.source, "name": c.source_variable.name})
        ET.SubElement(vc, q("Variable"), {"simulator": c.target, "name": c.target_variable.name})
    return _xml(root)


def export_ssp(scenario, out) -> SspExport:
    """Write ``scenario`` as an SSP 1.0 archive ``out`` (see the module docstring).

    Raises
    ------
    SspError
        ``out`` is a folder, or a time or step is not representable for libcosim/ecos.
    """
    out = Path(out)
    if out.is_dir():
        raise SspError(f"`--out` = `{out}` is a folder; rule: give the archive's file name, "
                       "e.g. system.ssp")
    for name in ("start_time", "stop_time", "step_size"):
        _check_time(name, float(getattr(scenario, name)))
    for inst in scenario.instances.values():
        if inst.step_multiple > 1:
            step_size_hint(scenario.step_size, inst.step_multiple)   # raises if impossible
    resources = _resource_names(scenario)
    ssvs = {name: _write_ssv(inst, scenario.fmus[inst.fmu].description.variables)
            for name, inst in scenario.instances.items() if inst.parameters}
    ssd = _ssd(scenario, resources)
    osp = _osp(scenario, resources)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(SSD_NAME, ssd)
        zf.writestr(OSP_NAME, osp)
        for key, arcname in resources.items():
            # FMUs are zip files already: stored, not compressed again
            zf.write(scenario.fmus[key].path, arcname, compress_type=zipfile.ZIP_STORED)
        for name, data in ssvs.items():
            zf.writestr(f"resources/{name}.ssv", data)
    tmp.replace(out)
    return SspExport(
        path=out, components=list(scenario.instances), connections=len(scenario.connections),
        parameters={n: len(i.parameters) for n, i in scenario.instances.items()},
        resources=sorted(list(resources.values()) + [f"resources/{n}.ssv" for n in ssvs]))
