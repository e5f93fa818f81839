"""Loading the compiled kernels of the fast path (the package :mod:`.kernels`, numba), with a
JIT cache that survives an FMU's temporary unzip folder.

numba's ``cache=True`` writes the machine code next to the module's file and keys it on that
file's path and modification time. Inside an FMU the package is unzipped by the host into a new
temporary folder at every run (FMPy: a fresh ``tempfile.mkdtemp``, the files stamped with the
unzip time), so the cache would never be found again and every instantiation would pay the
compilation (measured 35–42 s with other sessions loading the machine; fmus/catenary/README.md
§6.2). So the kernels are loaded from a *content-addressed copy* of the whole package:

    <cache root>/catenary-kernels/<h>/ocsim_catenary_kernels_<h>/<the package's files>,
    h = sha256(each file of kernels/ by name, sorted, with its bytes; numba version, Python
               version, machine)[:16],

imported under the package name ``ocsim_catenary_kernels_<h>`` (its imports are relative), written
once (each file atomically) and never touched again, with numba's cache in its
``__pycache__``. A change of any of the package's files changes h: a stale cache is never used
(numba keys a function's cache on its own file only, not on the files of the functions it
calls). The cache root is ``$OCSIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/ocsim``, else
``~/.cache/ocsim``. A root that cannot be written falls back to a temporary folder (correct,
but compiled at every instantiation; :data:`LOAD_INFO` says so).

Missing numba is an error naming what to install (:func:`require_numba`); the model then
refuses to build unless ``kernel = "numpy"`` is chosen.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

from . import kernel_cache
from .errors import ParameterError

#: the numba versions the kernels are tested with (as in pyproject.toml and the FMU's
#: resources/requirements.txt, fmus/catenary/requirements.txt)
NUMBA_REQUIREMENT = "numba>=0.68,<0.69"

_PACKAGE = Path(__file__).resolve().parent / "kernels"
#: the kernels' sources {file name: bytes}, read at import, not at first use: inside an FMU this
#: package stays imported from the first instance's unzip folder, which a host may delete when
#: it frees that instance (FMI-NOTES 1; FMPy's simulate_fmu does) before a later instance needs
#: the kernels
_SOURCES = {p.name: p.read_bytes() for p in sorted(_PACKAGE.glob("*.py"))}
_LOADED = None
#: what the load did: cache folder, whether it persists, seconds spent importing
LOAD_INFO: dict = {}


def require_numba() -> None:
    """Raise :class:`ParameterError` with the install instruction if numba is missing."""
    if importlib.util.find_spec("numba") is None:
        raise ParameterError(
            f"`kernel` = \"compiled\" (the fast solver's default) needs the Python package "
            f"numba in the host's Python environment ({sys.executable}): install it with "
            f"`{Path(sys.executable).name} -m pip install \"{NUMBA_REQUIREMENT}\"` (or "
            f"`pythonfmu deploy -f Catenary.fmu`, which installs the FMU's "
            f"resources/requirements.txt); or set the parameter `kernel` = \"numpy\" (same "
            f"results to round-off, several times slower)")


#: [folder] root of ocsim's user cache; h of the module docstring (:mod:`.kernel_cache`)
cache_root = kernel_cache.cache_root
_digest = kernel_cache.digest


def _place(sources: dict, folder: Path) -> Path:
    """The copy of the package's ``sources`` in ``folder`` (each file written atomically if
    absent or different, never rewritten otherwise: numba's cache is keyed on its stamp)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in sources.items():
        target = folder / name
        if target.is_file() and target.read_bytes() == data:
            continue
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    return folder


def load_kernels():
    """The compiled kernels (:mod:`.kernels.api` of the copied package; imported once per
    process, each function compiled or loaded from the cache on first use). Raises
    :class:`ParameterError` without numba."""
    global _LOADED
    if _LOADED is not None:
        return _LOADED
    require_numba()
    t0 = time.perf_counter()
    from importlib import metadata

    h = _digest(_SOURCES, metadata.version("numba"))
    name = kernel_cache.package_name(h)       # globally unique package name (FMI-NOTES 1)
    persistent = True
    try:
        folder = _place(_SOURCES, kernel_cache.package_folder(cache_root(), h))
    except OSError:
        persistent = False
        folder = _place(_SOURCES, Path(tempfile.mkdtemp(prefix="ocsim_kernels_")) / name)
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, folder / "__init__.py", submodule_search_locations=[str(folder)])
        package = importlib.util.module_from_spec(spec)
        sys.modules[name] = package
        spec.loader.exec_module(package)
    module = importlib.import_module(f"{name}.api")
    LOAD_INFO.update({"folder": str(folder), "persistent": persistent,
                      "import_s": time.perf_counter() - t0, "key": h,
                      "compiled_before": persistent and kernel_cache.is_compiled(cache_root(), h)})
    _LOADED = module
    return module


def mark_compiled(seconds: float) -> None:
    """Record beside the cached package that its kernel is compiled (``seconds`` [s] it took;
    :func:`.kernel_cache.mark_compiled`), so a master can tell, before a run, whether the
    next run compiles it. Nothing for a temporary folder, nor when it was compiled before
    (then ``seconds`` is the cache's load time, not a compile's)."""
    if not LOAD_INFO.get("persistent") or LOAD_INFO.get("compiled_before") \
            or LOAD_INFO.get("marked"):
        return
    LOAD_INFO["marked"] = True
    from importlib import metadata

    kernel_cache.mark_compiled(Path(LOAD_INFO["folder"]), seconds, metadata.version("numba"))
