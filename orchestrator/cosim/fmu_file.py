"""FMU files as the master needs them: the model description and ocsim's build options.

:func:`describe_fmu` reads a ``.fmu`` (``fmpy.read_model_description``) and the build options a
builder stored in ``resources/<kind>_build.json``; :class:`FmuSpec` is one FMU file of a
scenario (its key, kind, path, build counts and description). :func:`acquire_extraction` extracts
each FMU file once per process (keyed by its SHA-256) for all its instances; at most
:data:`UNUSED_KEPT` extractions no instance uses are kept (:func:`release_extraction`).
"""

from __future__ import annotations

import atexit
import copy
import dataclasses
import hashlib
import itertools
import json
import os
import re
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

from .variables import Variable, variables_from_model_description
from .work_dirs import EXTRACT_PREFIX, process_dir

__all__ = ["FmuDescription", "FmuSpec", "describe_fmu", "read_fmu_description", "fmu_digest", "acquire_extraction",
           "release_extraction"]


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


#: (real path, size, mtime_ns, inode) → the description read from that file version, so a
#: study worker reads each FMU file once, not once per case (at most this many kept; each
#: holds the parsed model description, ~1 MB for the seed Catenary.fmu)
DESCRIPTIONS_KEPT = 8
_descriptions: dict[tuple, FmuDescription] = {}


def describe_fmu(path: Path) -> FmuDescription:
    """:func:`read_fmu_description` of ``path``, read once per file version and process.

    A file version is its real path, size, modification time (ns) and inode, as for
    :func:`fmu_digest`: a rebuilt FMU (a new file, or the same file rewritten) is read again.
    Each call returns its own :class:`FmuDescription` (the variables' dict and the build
    options copied; the parsed ``model_description``, which nothing changes, shared)."""
    path = Path(path)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns, st.st_ino)
    except OSError:
        return read_fmu_description(path)     # fmpy names the problem
    with _lock:
        d = _descriptions.get(key)
    if d is None:
        d = read_fmu_description(path)
        with _lock:
            while len(_descriptions) >= DESCRIPTIONS_KEPT:
                del _descriptions[next(iter(_descriptions))]
            _descriptions[key] = d
    return dataclasses.replace(d, variables=dict(d.variables),
                               build_options=copy.deepcopy(d.build_options))


def read_fmu_description(path: Path) -> FmuDescription:
    """Read an FMU's model description (fmpy.read_model_description) and its ocsim build
    options (``resources/*_build.json`` written by ``ocsim.line.build``, if any).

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


# ---------------------------------------------------------------------------------------------
# one extraction per FMU file and process
# ---------------------------------------------------------------------------------------------

#: how many extractions that no instance uses are kept for the next instances of their FMU
#: files (a study worker's next case usually runs the same three); when one more falls unused,
#: the one unused the longest is removed: its binary loaded for it is unloaded and its folder
#: deleted (0: an extraction is removed when its last instance is freed)
UNUSED_KEPT = 3

_lock = threading.Lock()
_root: Path | None = None
_root_pid: int | None = None
#: digest → its extraction (folder, users, the binary held loaded)
_extractions: dict[str, "_Extraction"] = {}
#: every extraction folder made (also one replaced after a deletion) → its digest
_folders: dict[Path, str] = {}
#: (real path, size, mtime_ns, inode) → SHA-256, so an FMU file is hashed once per process
_digests: dict[tuple, str] = {}


@dataclasses.dataclass
class _Extraction:
    digest: str
    folder: Path
    users: int = 0
    library: Any = None   # a ctypes handle on the binary, held while the extraction is kept
    released: int = 0     # when its last user released it (an order, for UNUSED_KEPT)


_release_order = itertools.count(1)


def fmu_digest(path) -> str:
    """SHA-256 of the FMU file ``path`` (hex), computed once per file version and process."""
    path = Path(path)
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, st.st_ino)
    digest = _digests.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        digest = _digests[key] = h.hexdigest()
    return digest


def _extract_root() -> Path:
    """This process's folder of extractions (made at the first extraction; after a fork the
    child makes its own, so a parent's exit never removes what a child uses)."""
    global _root, _root_pid
    if _root is None or _root_pid != os.getpid():
        _root = process_dir(EXTRACT_PREFIX)    # stale folders of dead processes removed first
        _root_pid = os.getpid()
        _extractions.clear()
        _folders.clear()
        atexit.register(_remove_unused, _root, os.getpid())
    return _root


def _complete(folder: Path, model_identifier: str) -> bool:
    """The extraction is still there (a host or a temporary-file cleaner may have deleted it)."""
    return (folder / "modelDescription.xml").is_file() \
        and (not model_identifier or _binary(folder, model_identifier).is_file())


def _binary(folder: Path, model_identifier: str) -> Path:
    """The FMU binary of this platform in the extraction ``folder``."""
    import fmpy

    return folder / "binaries" / fmpy.platform / f"{model_identifier}{fmpy.sharedLibraryExtension}"


def acquire_extraction(path, model_identifier: str = "") -> Path:
    """The folder where the FMU file ``path`` is extracted, shared by every instance of that
    file (same SHA-256) in this process; extracted at the first call, and again if the folder
    was deleted since. The binary ``binaries/<platform>/<model_identifier>.so`` is loaded once
    and kept loaded, so later instances reuse it instead of mapping a new copy. Every call is
    paired with :func:`release_extraction`; the folders are removed at process exit, except
    one an instance still uses (then by the next process, as a stale folder)."""
    import ctypes

    import fmpy

    digest = fmu_digest(path)
    with _lock:
        root = _extract_root()
        ex = _extractions.get(digest)
        if ex is None or not _complete(ex.folder, model_identifier):
            root.mkdir(parents=True, exist_ok=True)
            folder = root / digest[:16]
            if ex is not None or folder.exists():
                # deleted (partly) under us: extract afresh into a new folder, never over the
                # old files (rewriting a binary that is mapped would crash its instances)
                folder = Path(tempfile.mkdtemp(prefix=f"{digest[:16]}_", dir=root))
            fmpy.extract(str(path), str(folder))
            users = ex.users if ex is not None else 0
            ex = _extractions[digest] = _Extraction(digest, folder, users)
            _folders[folder] = digest
            lib = _binary(folder, model_identifier)
            if model_identifier and lib.is_file():
                try:
                    ex.library = ctypes.CDLL(str(lib))
                except OSError:
                    ex.library = None   # FMPy's own load then reports why
        ex.users += 1
        return ex.folder


def release_extraction(folder) -> None:
    """One instance no longer uses the extraction ``folder`` (see :func:`acquire_extraction`).
    When that was its last user, the extraction is kept for later instances of its FMU file,
    and the one unused the longest is removed if more than :data:`UNUSED_KEPT` are unused.

    Removing one is safe for FMPy's loaded copies of the binary: an extraction is removed only
    when every instance made from it has released it, and ``FMPySlave.free`` releases only
    after ``fmi2FreeInstance`` (FMPy closes its own handle on the library right after that) or
    for an instance never made; one left allocated after fmi2Fatal is never released. Closing
    the handle held here unmaps the binary only when no other handle is open (``dlclose``
    counts them), so a library is never unmapped under an instance. The Python modules the
    FMU imported stay imported from the removed folder (pythonfmu imports them once per
    process), as when a host deletes an extraction (``tests/fmu/test_extraction.py``)."""
    with _lock:
        ex = _extractions.get(_folders.get(Path(folder), ""))
        if ex is None or ex.users == 0:
            return
        ex.users -= 1
        if ex.users == 0:
            ex.released = next(_release_order)
            unused = sorted((e for e in _extractions.values() if e.users == 0),
                            key=lambda e: e.released)
            for old in unused[:max(0, len(unused) - UNUSED_KEPT)]:
                _remove(old)


def _remove(ex: "_Extraction") -> None:
    """Unload the binary held for the unused extraction ``ex`` and delete its folders (also one
    replaced after a deletion); under ``_lock``."""
    import fmpy

    del _extractions[ex.digest]
    if ex.library is not None:
        handle, ex.library = ex.library._handle, None
        fmpy.freeLibrary(handle)
    for folder in [f for f, d in _folders.items() if d == ex.digest]:
        del _folders[folder]
        shutil.rmtree(folder, ignore_errors=True)


def extraction_folders() -> dict[str, Path]:
    """Digest → the folder of its extraction, for each extraction kept now (tests, benches)."""
    with _lock:
        return {d: ex.folder for d, ex in _extractions.items()}


def extraction_users() -> dict[str, int]:
    """Digest → number of instances using its extraction now (for tests and benches)."""
    with _lock:
        return {d: ex.users for d, ex in _extractions.items()}


def _remove_unused(root: Path, pid: int) -> None:
    """At exit: remove this process's extractions no instance uses (an instance left
    allocated, e.g. after fmi2Fatal, keeps its folder; the next process removes it)."""
    if os.getpid() != pid:
        return
    with _lock:
        kept = [ex.folder for ex in _extractions.values() if ex.users > 0]
    if not kept:
        shutil.rmtree(root, ignore_errors=True)
        return
    for child in root.iterdir():
        if child not in kept:
            shutil.rmtree(child, ignore_errors=True)
