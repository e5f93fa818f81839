"""FMU files as the master needs them: the model description and ocsim's build options.

:func:`describe_fmu` reads a ``.fmu`` (``fmpy.read_model_description``) and the build options a
builder stored in ``resources/<kind>_build.json``; :class:`FmuSpec` is one FMU file of a
scenario (its key, kind, path, build counts and description).
"""

from __future__ import annotations

import dataclasses
import json
import re
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

from .variables import Variable, variables_from_model_description

__all__ = ["FmuDescription", "FmuSpec", "describe_fmu"]


@dataclasses.dataclass
class FmuDescription:
    """What the scenario needs from a model description."""

    guid: str | None
    model_name: str
    variables: dict[str, Variable]
    model_identifier: str = ""
    generation_tool: str = ""
    can_get_and_set_state: bool = False
    build_options: dict | None = None
    model_description: Any = None  # the fmpy ModelDescription when read from a file

    @classmethod
    def from_variables(cls, variables: Sequence[Variable] | Mapping[str, Variable], *,
                       guid: str | None = None, model_name: str = "fake",
                       build_options: dict | None = None, can_get_and_set_state: bool = True):
        vs = dict(variables) if isinstance(variables, Mapping) else {v.name: v for v in variables}
        return cls(guid, model_name, vs, model_name, "test", can_get_and_set_state, build_options)


def describe_fmu(path: Path) -> FmuDescription:
    """Read an FMU's model description (fmpy.read_model_description) and its ocsim build
    options (``resources/*_build.json`` written by ``orchestrator.line.build``, if any).

    The XML schema check of the model description is skipped for an FMU that ocsim built
    (build options present): the build ends with zero problems from
    ``fmpy.validation.validate_fmu``, which checks that schema and more (FMI-NOTES 3), and the
    check costs about half of the reading (measured: 52 against 26 ms for the EN 50318
    Catenary.fmu, 17 against 6 ms for WindField.fmu). Any other FMU is checked."""
    import fmpy

    options = None
    try:
        with zipfile.ZipFile(path) as zf:
            names = [n for n in zf.namelist() if re.fullmatch(r"resources/[^/]*_build\.json", n)]
            if names:
                options = json.loads(zf.read(names[0]).decode("utf-8"))
    except (zipfile.BadZipFile, OSError, ValueError):
        options = None
    md = fmpy.read_model_description(str(path), validate=not isinstance(options, dict))
    cs = md.coSimulation
    return FmuDescription(
        guid=md.guid,
        model_name=md.modelName,
        variables={v.name: v for v in variables_from_model_description(md)},
        model_identifier=cs.modelIdentifier if cs else "",
        generation_tool=md.generationTool or "",
        can_get_and_set_state=bool(cs and cs.canGetAndSetFMUstate),
        build_options=options,
        model_description=md,
    )


@dataclasses.dataclass
class FmuSpec:
    key: str
    kind: str
    path: Path
    counts: dict[str, int]
    description: FmuDescription
