"""Call a function of a model package in a subprocess and get its result back as JSON.

The master hosts FMUs whose slaves ship their own copy of a model package under the same
name (``ocsim_wind`` inside WindField.fmu). Importing the source-tree package into the process
that hosts the FMU would let one shadow the other (FMI-NOTES point 1), so model-side commands
(``ocsim statics``, ``ocsim modes``, the targets of ``ocsim wind-check``) run here, in a
fresh interpreter: ``python -m ocsim.line.model_call package.module:function`` reads
the keyword arguments as JSON on stdin and writes the result as JSON on stdout (numpy arrays
as lists). A model's own parameter error (any exception whose class name ends in
``ParameterError``) exits 2 with its message; anything else exits 1 with the traceback.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import traceback
from typing import Any

from ..cosim.errors import OrchestratorError

__all__ = ["call_model", "ModelInputError"]

#: the model packages a call may address (a guard against running arbitrary modules)
MODEL_PACKAGES = ("ocsim_wind", "ocsim_catenary", "ocsim_pantograph")


class ModelInputError(OrchestratorError):
    """The model refused its input (its ParameterError); the message names the rule."""


def call_model(target: str, **kwargs) -> Any:
    """Run ``target`` (``"package.module:function"``) with ``kwargs`` in a subprocess.

    Raises :class:`ModelInputError` for the model's parameter errors and
    :class:`~ocsim.cosim.errors.OrchestratorError` for any other failure.
    """
    _check_target(target)
    proc = subprocess.run([sys.executable, "-m", "ocsim.line.model_call", target],
                          input=json.dumps(kwargs), capture_output=True, text=True)
    if proc.returncode == 2:
        raise ModelInputError(proc.stderr.strip())
    if proc.returncode != 0:
        raise OrchestratorError(f"model call `{target}` failed:\n{proc.stderr.strip()[-4000:]}")
    return json.loads(proc.stdout)


def _check_target(target: str) -> None:
    if ":" not in target or target.split(".", 1)[0] not in MODEL_PACKAGES:
        raise OrchestratorError(f"model call target `{target}` must be `package.module:function` "
                                f"in one of {MODEL_PACKAGES}")


def _plain(o):
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return _plain(dataclasses.asdict(o))
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    return o


def _main(argv: list[str]) -> int:
    target = argv[0]
    _check_target(target)
    module, function = target.split(":", 1)
    kwargs = json.loads(sys.stdin.read() or "{}")
    try:
        result = getattr(importlib.import_module(module), function)(**kwargs)
    except Exception as exc:  # noqa: BLE001 -- reported to the caller by exit code
        if type(exc).__name__.endswith("ParameterError"):
            print(str(exc), file=sys.stderr)
            return 2
        traceback.print_exc()
        return 1
    json.dump(_plain(result), sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
