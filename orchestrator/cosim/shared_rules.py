"""The rules the master shares with the models, from their one file ``fmus/common/ocsim_bounds.py``.

That file holds what the FMUs and the master must apply alike (the model packages ship it as
``<package>/bounds.py``). The master loads it from its file, once per process, under the module
name ``ocsim_bounds``: no model package is imported into the master. The co-simulation core uses
only its generic arithmetic (:func:`whole_multiple`, the rule of "a whole multiple of a step"
with its one tolerance); the line layer also reads its tables of ranges (:func:`ocsim_bounds`).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

__all__ = ["SHARED_RULES", "ocsim_bounds", "whole_multiple", "WHOLE_MULTIPLE_RTOL"]

#: the file of the shared rules, in the source tree beside the orchestrator
SHARED_RULES = Path(__file__).resolve().parents[2] / "fmus" / "common" / "ocsim_bounds.py"


def ocsim_bounds():
    """The module of :data:`SHARED_RULES`, loaded from its file at the first call."""
    module = sys.modules.get("ocsim_bounds")
    if module is None:
        spec = importlib.util.spec_from_file_location("ocsim_bounds", SHARED_RULES)
        module = importlib.util.module_from_spec(spec)
        sys.modules["ocsim_bounds"] = module     # its dataclasses look themselves up here
        spec.loader.exec_module(module)
    return module


whole_multiple = ocsim_bounds().whole_multiple
WHOLE_MULTIPLE_RTOL = ocsim_bounds().WHOLE_MULTIPLE_RTOL
