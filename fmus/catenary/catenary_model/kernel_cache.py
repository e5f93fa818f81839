"""Where the compiled kernels of the fast path are cached, and whether they are compiled there.

Standard library only and no relative import: :mod:`.kernel_loader` uses it, and the master
loads this file on its own (``ocsim.line.kernel_notice``) to say, before a run starts, that the
kernel will be compiled (once per machine, about 40 s) and where it is cached, without
importing the model package (docs/FMI-NOTES.md 1).

Layout (the key h is :func:`digest` of the kernels' sources, numba, Python and machine)::

    <cache root>/catenary-kernels/<h>/ocsim_catenary_kernels_<h>/   the package, numba's cache
                                                                    in its __pycache__
    <cache root>/catenary-kernels/<h>/compiled.json                 written once the kernel has
                                                                    been compiled there: seconds,
                                                                    time, versions

The cache root is ``$OCSIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/ocsim``, else
``~/.cache/ocsim``.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import platform
import tempfile
from pathlib import Path
from typing import Mapping, Optional

__all__ = ["CACHE_SUBDIR", "MARKER", "cache_root", "digest", "package_name", "package_folder",
           "is_compiled", "mark_compiled", "last_compile_seconds"]

#: the folder of the catenary's kernels under the cache root
CACHE_SUBDIR = "catenary-kernels"
#: the file that says a key's kernel has been compiled
MARKER = "compiled.json"


def cache_root() -> Path:
    """[folder] root of ocsim's user cache (see the module docstring)."""
    env = os.environ.get("OCSIM_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "ocsim"


def digest(sources: Mapping[str, bytes], numba_version: str) -> str:
    """h: every file of the kernels' package by name (sorted) and bytes, the numba version,
    Python's version and the machine (16 hex digits)."""
    h = hashlib.sha256()
    for name in sorted(sources):
        data = sources[name]
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    h.update(numba_version.encode())
    h.update(platform.python_version().encode())
    h.update(platform.machine().encode())
    return h.hexdigest()[:16]


def package_name(h: str) -> str:
    """The kernels' package name for key h (globally unique: FMI-NOTES 1)."""
    return f"ocsim_catenary_kernels_{h}"


def package_folder(root: Path, h: str) -> Path:
    """The folder of the kernels' package of key h under ``root``."""
    return Path(root) / CACHE_SUBDIR / h / package_name(h)


def is_compiled(root: Path, h: str) -> bool:
    """True when the kernel of key h has been compiled under ``root``: its marker is there
    (written after the whole first call, so a compile killed half-way does not count) and
    numba's cache holds index files. A cache filled by an ocsim of before the marker counts
    as not compiled once: that run says so, loads it in about a second and writes the
    marker."""
    folder = package_folder(root, h)
    return (folder.parent / MARKER).is_file() and any((folder / "__pycache__").glob("*.nbi"))


def mark_compiled(folder: Path, seconds: float, numba_version: str) -> Optional[Path]:
    """Write the marker beside the package ``folder`` (atomically; None if it cannot be
    written): ``seconds`` [s] the compile took."""
    marker = Path(folder).parent / MARKER
    data = {"seconds": round(float(seconds), 3), "numba": numba_version,
            "python": platform.python_version(), "machine": platform.machine(),
            "when": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    try:
        fd, tmp = tempfile.mkstemp(dir=marker.parent, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh)
        os.replace(tmp, marker)
    except OSError:
        return None
    return marker


def last_compile_seconds(root: Path) -> Optional[float]:
    """[s] the longest compile recorded under ``root`` (any key; the longest, so that a
    marker written after a mere load of an old cache does not make the estimate short), or
    None."""
    best = None
    for marker in (Path(root) / CACHE_SUBDIR).glob(f"*/{MARKER}"):
        try:
            seconds = float(json.loads(marker.read_text(encoding="utf-8"))["seconds"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        best = seconds if best is None else max(best, seconds)
    return best
