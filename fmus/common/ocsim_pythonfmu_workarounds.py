"""What pythonfmu 0.7.0 gets wrong, and how ocsim undoes it (FMI 2.0 co-simulation slaves).

The FMI conventions of the ocsim slaves are in ``ocsim_fmi_common.py``; this module holds only
the workarounds for pythonfmu 0.7.0 itself, each under the comment that says what pythonfmu
does and what is done about it:

- its re-execution of the slave file at every instantiation, and what that leaks
  (:class:`ReexecutionGuard`, the metaclass of ``OcsimSlave``, and
  :func:`release_leaked_mro_list`, called first in ``OcsimSlave.__init__``);
- its binary's exit order on Linux, which releases the interpreter-state pointer twice
  (heap corruption, glibc's "corrupted double-linked list" abort after a run's last line):
  :func:`reset_pythonfmu_state_at_exit`, called by every instance in a Python host;
- its spelling of non-finite start values in ``modelDescription.xml`` (:class:`XsdReal`).

Like the conventions module, this file is shipped into every FMU under a name of its own
(``ocsim_wind_pythonfmu_workarounds``, ``ocsim_catenary_pythonfmu_workarounds``,
``ocsim_pantograph_pythonfmu_workarounds``: ``ocsim build`` rewrites the imports), because all
pythonfmu FMUs in a process share one ``sys.modules``: two FMUs of different ocsim versions
must not run each other's copy. Its module-level state (the counts of the re-execution, the
binaries to reset at exit) is per FMU for the same reason. When pythonfmu is fixed, this
module is what goes.
"""
from __future__ import annotations

import os
import sys
from abc import ABCMeta
from pathlib import Path
from typing import Dict, Optional

from pythonfmu.variables import Real


# -- pythonfmu 0.7.0's re-execution of the slave file (issue 12) ---------------------------------
# Its ``PySlaveInstance`` constructor (``src/pythonfmu/PySlaveInstance.cpp``) inserts the
# resources folder at ``sys.path[0]`` and, in ``findClass``, imports the slave module (cached
# after the first time), then compiles and executes the slave file again with the module's dict
# as globals and a new dict as locals, looks at every class in those locals, and instantiates
# the *module's* class of the name it picked. What it keeps of each instantiation, and what is
# done about it here (``bench/soak.py`` measures it; ``ReexecutionGuard`` does it):
#
# - the class the re-execution makes is never used; ``findClass`` leaks the ``__mro__`` list
#   of every class in the locals (``PySequence_List`` without a decref) and, for every entry
#   of each list, its ``repr`` string and that string's UTF-8 bytes (never decref'd). So the
#   class statement, when it runs in the re-execution, makes no class: the guard returns a
#   stand-in made once (``_REEXECUTED_STANDIN``) whose MRO is itself and one marker class
#   whose ``repr`` is the fixed string ``findClass`` looks for (it picks the name of a class
#   with ``Fmi2Slave`` in its MRO). The stand-in's ``repr`` is ``""`` (no string and no bytes
#   are made for an empty one) and the marker's is a string made once: per instantiation one
#   bytes object of the marker's ``repr`` and one of the class name remain (pythonfmu's, 112 B);
#   the leaked two-entry list is released by the instance's ``__init__`` (pythonfmu calls it
#   right after ``findClass``; :func:`release_leaked_mro_list`). The classes the file
#   imported are taken out of the new locals, so ``findClass`` looks at the stand-in only;
# - it decrefs the module's dict, a borrowed reference, once per instantiation: the dict gets
#   one reference that no object owns (``Py_IncRef`` through ``ctypes``), so its count again
#   equals the number of pointers to it; nothing ever releases it (0 bytes). Not a reference
#   held by a Python object (a list entry, as once): such a holder is released at interpreter
#   exit at the latest, its release took the count through zero while the slave module and
#   its functions still pointed at the dict, and the freed dict was used afterwards: glibc's
#   "corrupted double-linked list" abort (or a segfault) at exit (tested by
#   ``tests/fmu/test_conventions.py``'s test of repeated instantiation);
# - the resources path string it inserts into ``sys.path`` is never decref'd
#   (``PyList_Insert(..., PyUnicode_FromString(...))``): the later copies of the resources
#   folder are removed from ``sys.path`` (the newest, first, stays: the imports resolve as
#   before), and a removed copy whose only other reference is that ownerless one is released.
#
# Each release through ``ctypes`` is guarded by the object's exact reference count: it is done
# only when the one reference not accounted for is pythonfmu's ownerless one.

#: how many ownerless references to a slave module's dict were given (one per instantiation:
#: pythonfmu drops one it does not own each time)
_REEXECUTION_INCREFS = 0
#: re-executions whose leaked MRO list is still to be released (:func:`release_leaked_mro_list`)
_MRO_LISTS_PENDING = 0


class _FixedRepr(type):
    """Metaclass of the stand-in and its marker: the ``repr`` is a string made once, and the
    MRO is the class and its bases (no ``object``: its ``repr`` would be made anew each time
    ``findClass`` asks)."""

    def __repr__(cls):
        return cls.__dict__["_fixed_repr"]

    def mro(cls):
        return (cls,) + cls.__bases__


_FMI2SLAVE_MARKER = _FixedRepr("_Fmi2SlaveMarker", (),
                               {"_fixed_repr": "<class 'pythonfmu.Fmi2Slave'>"})
_REEXECUTED_STANDIN = _FixedRepr("_ReexecutedSlave", (_FMI2SLAVE_MARKER,), {"_fixed_repr": ""})


def _reexecuting(frame, module_name: Optional[str], name: str) -> bool:
    """This class statement runs in pythonfmu's re-execution of the slave file: a
    module-level frame whose locals are not its globals, the globals are the module's, and the
    module already has its class of this name (an ordinary import, a reload or a class made in
    a test is none of these)."""
    if frame is None or frame.f_code.co_name != "<module>" or frame.f_locals is frame.f_globals:
        return False
    module = sys.modules.get(module_name or "")
    return module is not None and frame.f_globals is vars(module) \
        and isinstance(getattr(module, name, None), ReexecutionGuard)


def _undo_reexecution(frame) -> None:
    """What pythonfmu's re-execution needs undone before ``findClass`` looks at its locals
    (comment above): the module dict's reference, the imported classes, ``sys.path``."""
    global _REEXECUTION_INCREFS, _MRO_LISTS_PENDING
    import ctypes

    ctypes.pythonapi.Py_IncRef(ctypes.py_object(frame.f_globals))
    _REEXECUTION_INCREFS += 1
    _MRO_LISTS_PENDING += 1
    # the classes the file imported into the new locals: ``findClass`` would leak an MRO list
    # and reprs for each; the module's globals hold the same names, so the rest of the file
    # (nothing follows the slave class in ours) still finds them
    for name in [n for n, v in frame.f_locals.items() if isinstance(v, type)]:
        del frame.f_locals[name]
    first = sys.path[0] if sys.path else None
    if not (first and os.path.isfile(os.path.join(first, "slavemodule.txt"))):
        return
    for i in range(len(sys.path) - 1, 0, -1):
        if sys.path[i] == first:
            entry = sys.path.pop(i)
            # the local name, the argument, and pythonfmu's ownerless reference: no other owner
            if sys.getrefcount(entry) == 3:
                ctypes.pythonapi.Py_DecRef(ctypes.py_object(entry))
            del entry


def release_leaked_mro_list() -> None:
    """Release the list ``findClass`` made of the stand-in's MRO and never decref'd (comment
    above). It was made just before this call, so it is looked for among the youngest objects
    first (the garbage collector's generation 0, then 1): a search of every object costs as
    much as the rest of an instantiation. Released only when pythonfmu's ownerless reference
    is its only one besides this search's. Nothing is searched when no re-execution is pending
    (an instance made outside an FMU, or at build time)."""
    global _MRO_LISTS_PENDING
    if not _MRO_LISTS_PENDING:
        return
    import ctypes
    import gc

    for generation in (0, 1, 2):
        found = False
        for o in gc.get_objects(generation):
            if type(o) is list and len(o) == 2 and o[0] is _REEXECUTED_STANDIN \
                    and o[1] is _FMI2SLAVE_MARKER:
                found = True
                _MRO_LISTS_PENDING = max(0, _MRO_LISTS_PENDING - 1)
                # the search's list, ``o``, the argument, and pythonfmu's ownerless one
                if sys.getrefcount(o) == 4:
                    ctypes.pythonapi.Py_DecRef(ctypes.py_object(o))
        if found:
            return


# -- pythonfmu 0.7.0's exit order (the abort at process exit) -------------------------------------
# Its binary keeps the interpreter state (``PyState``, a thread that would start and stop an
# interpreter of its own) in a global ``std::shared_ptr`` (``PySlaveInstance.cpp``). The C++
# destructor of that global is registered with ``__cxa_atexit``; ``finalizePythonInterpreter``,
# an ``__attribute__((destructor))`` function, resets it (``pyState = nullptr``). At process
# exit glibc runs the ``__cxa_atexit`` functions first and the ELF destructors after
# (``_dl_fini``), so the reset releases the control block the C++ destructor already freed:
# an atomic decrement of 4 bytes inside a freed 128-byte heap block (valgrind: "Invalid read
# of size 4 at finalizePythonInterpreter ... 8 bytes inside a block of size 128 free'd by
# __run_exit_handlers"). When that block had gone into one of malloc's linked bins, the
# decrement broke a link, and a later ``free`` (libgfortran's ``close_units``, at its own
# ELF destructor) aborted with "corrupted double-linked list" after the run's last output
# (CI, ``tests/fmu/test_extraction.py``; about one exit in three with
# ``PYTHONMALLOC=malloc_debug``). Unloading the binary before exit (``dlclose``) is safe: it
# runs the ELF destructor before the C++ one.
#
# A Python host runs its ``atexit`` functions before the C ones. So the first instance made
# from a binary registers one that calls the binary's ``finalizePythonInterpreter`` while the
# binary is still loaded: the pointer is then empty when the C++ destructor and the ELF
# destructor run, and both do nothing. In a Python host the ``PyState`` owns only a finished
# thread (pythonfmu starts no interpreter when one runs), so resetting it early costs
# nothing; an instantiation after it makes a new one. Not done when pythonfmu started the
# interpreter (a C or C++ host: then this interpreter's ``atexit`` functions run inside the
# ``PyState``'s destructor); such a host is safe if it unloads the FMU before it exits, which
# libcosim and ecos do when their execution is destroyed. Linux only (the order is glibc's).

#: the binaries (paths) instances were made from in this process, to be reset at exit
_PYTHONFMU_BINARIES: Dict[str, None] = {}
#: :func:`_reset_pythonfmu_states` is registered with ``atexit``
_PYTHONFMU_AT_EXIT = False


def _python_host() -> bool:
    """The interpreter was started by the host (its main thread is the process's first thread),
    not by pythonfmu's ``PyState`` thread (a C or C++ host)."""
    import threading

    return threading.main_thread().native_id == os.getpid()


def reset_pythonfmu_state_at_exit(resources: Optional[str]) -> None:
    """Register the binaries of the FMU extracted around ``resources`` for
    :func:`_reset_pythonfmu_states` at exit (the comment above); once per binary. A new one
    also drops those unloaded since (a host that extracts every instance afresh registers
    one path per instance: the registry stays as long as the list of binaries loaded)."""
    global _PYTHONFMU_AT_EXIT
    if not resources or not sys.platform.startswith("linux") or not _python_host():
        return
    binaries = Path(resources).parent / "binaries"
    new = [str(b) for b in sorted(binaries.glob("*/*.so")) if str(b) not in _PYTHONFMU_BINARIES]
    if not new:
        return
    for path in [p for p in _PYTHONFMU_BINARIES if _loaded_library(p, keep=False) is None]:
        del _PYTHONFMU_BINARIES[path]
    _PYTHONFMU_BINARIES.update(dict.fromkeys(new))
    if not _PYTHONFMU_AT_EXIT:
        import atexit

        atexit.register(_reset_pythonfmu_states)
        _PYTHONFMU_AT_EXIT = True


def _loaded_library(path: str, keep: bool = True):
    """The library loaded from ``path`` (matched by the name it was loaded under: a deleted
    file still matches), or None when it is not loaded; never loads it. ``keep=False`` gives
    the handle back at once (the library's load count is unchanged)."""
    import ctypes

    try:
        lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    except OSError:
        return None
    if not keep:
        import _ctypes

        _ctypes.dlclose(lib._handle)
    return lib


def _reset_pythonfmu_states() -> None:
    """At exit: empty pythonfmu's interpreter-state pointer in every registered binary still
    loaded (a binary unloaded before exit ran its ELF destructor in the right order)."""
    for path in _PYTHONFMU_BINARIES:
        lib = _loaded_library(path)
        reset = getattr(lib, "finalizePythonInterpreter", None) if lib is not None else None
        if reset is not None:
            reset.restype = None
            reset()


class ReexecutionGuard(ABCMeta):
    """Metaclass of ``OcsimSlave`` (the comment above): in pythonfmu's re-execution of the
    slave file the class statement makes no class but returns the stand-in."""

    def __new__(mcls, name, bases, namespace, **kwargs):
        frame = sys._getframe(1)
        if _reexecuting(frame, namespace.get("__module__"), name):
            _undo_reexecution(frame)
            cell = namespace.get("__classcell__")   # zero-argument super() in the body
            if cell is not None:
                cell.cell_contents = _REEXECUTED_STANDIN
            return _REEXECUTED_STANDIN
        return super().__new__(mcls, name, bases, namespace, **kwargs)


class XsdReal(Real):
    """A Real whose non-finite start values are written in the XML Schema spelling of
    xs:double (``NaN``, ``INF``, ``-INF``): pythonfmu writes Python's ``nan``/``inf``, which
    ``fmpy.validation.validate_fmu`` rejects. A NaN start is how an FMU says "unset, use the
    model's own value" (e.g. the pantograph presets)."""

    _SPELLING = {"nan": "NaN", "inf": "INF", "-inf": "-INF"}

    def to_xml(self):
        node = super().to_xml()
        for child in node:
            start = child.attrib.get("start")
            if start is not None and start.lower() in self._SPELLING:
                child.attrib["start"] = self._SPELLING[start.lower()]
        return node

