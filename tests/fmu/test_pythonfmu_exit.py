"""pythonfmu 0.7.0's exit order: its interpreter-state pointer must be empty before the C exit
handlers run (``ocsim_pythonfmu_workarounds``'s comment before
``reset_pythonfmu_state_at_exit``).

Without the reset the binary's ``finalizePythonInterpreter`` (an ELF destructor) releases a
``std::shared_ptr`` whose C++ destructor (a ``__cxa_atexit`` function, run earlier) freed it
already: a write into freed heap that made exits abort with "corrupted double-linked list"
(CI, ``tests/fmu/test_extraction.py``). Each script runs in a fresh process with a plain FMPy
host (not ocsim's master), because what is checked is that process's exit.
"""
from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from test_extraction import START

#: a plain FMPy host: instantiate the pantograph FMU, initialise against a fixed wire, step,
#: free; the instance's binary stays loaded (FMPy closes its handle, the first copy of a
#: pythonfmu binary is never unloaded: glibc marks it NODELETE for its unique C++ symbols)
RUN = r"""
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=folder, instanceName="exit",
              modelIdentifier=md.coSimulation.modelIdentifier)
s.instantiate()
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.setReal([vr["wire_z"], vr["wire_vz"]], [5.3, 0.0])
s.exitInitializationMode()
for i in range(20):
    s.doStep(i * 0.001, 0.001)
force = s.getReal([vr["contact_force"]])[0]
s.terminate()
s.freeInstance()
"""

#: reads the binary's ``pyState`` global (a ``std::shared_ptr``: object and control-block
#: pointers, 16 bytes) in the last Python atexit function to run, i.e. just before the C
#: exit handlers; its address is the load base (from ``fmi2Instantiate``) plus the value of
#: its symbol in the binary's ``.symtab`` (pythonfmu's binary is not stripped)
PROBE = r"""
import atexit, ctypes, glob, os, struct, sys

def symbols(path, names):
    data = open(path, "rb").read()
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    found = {}
    for sh in sections:
        if sh[1] != 2:          # SHT_SYMTAB
            continue
        strtab = sections[sh[6]]
        for off in range(sh[4], sh[4] + sh[5], 24):
            st_name, _, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", data, off)
            start = strtab[4] + st_name
            name = data[start:data.index(b"\0", start)].decode()
            if name in names:
                found[name] = st_value
    return found

def probe():
    (lib_path,) = glob.glob(os.path.join(folder, "binaries", "*", "*.so"))
    names = ("_ZN12_GLOBAL__N_17pyStateE", "fmi2Instantiate")
    found = symbols(lib_path, names)
    if set(found) != set(names):
        print("symbols not found:", sorted(set(names) - set(found)))
        return
    lib = ctypes.CDLL(lib_path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    base = ctypes.cast(lib.fmi2Instantiate, ctypes.c_void_p).value - found["fmi2Instantiate"]
    ptr, block = struct.unpack("<QQ", ctypes.string_at(base + found[names[0]], 16))
    print("pyState", ptr, block)
    sys.stdout.flush()

atexit.register(probe)      # first registered: runs after the slave's reset
""" + RUN


def _run(script: str, path, **env) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", **env}
    return subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True,
                          text=True, timeout=300, env=env)


def test_pythonfmu_state_pointer_is_empty_before_the_c_exit_handlers(built_fmus):
    """In a Python host the instance's reset at exit empties the binary's ``pyState`` (both
    pointers zero) before the C exit handlers: its C++ destructor and the ELF destructor
    then release nothing. The old code left it set (the PyState alive) to be released twice.
    """
    proc = _run(PROBE, built_fmus("pantograph"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(("pyState", "symbols"))]
    assert lines == ["pyState 0 0"], (
        f"{lines}: pythonfmu's interpreter-state pointer is still set when the C exit "
        "handlers run (or the pinned pythonfmu binary changed: re-check the exit order)")


#: ocsim's master (``FMPySlave``, which keeps its own handle on the binary), with the start of
#: ``tests/fmu/test_extraction.py``'s scripts: the host and the heap layout the abort was seen in
MASTER_RUN = START + r"""
s, force = start(sys.argv[1], "exit")
s.terminate()
s.free()
print(force)
"""


def test_exits_do_not_corrupt_the_heap(built_fmus, tmp_path):
    """Twelve exits of ocsim's master with every Python allocation on glibc's heap
    (``PYTHONMALLOC=malloc_debug``) all end with status 0. Before the reset 22 of 40 such
    exits aborted with "corrupted double-linked list" (twelve passing by chance then: below
    0.01 %). The rate depends on the heap's layout, which this script fixes: the same steps
    without its imports and function, or in a plain FMPy host, aborted once in 50 or less,
    which is why the probe above is the deterministic check."""
    path = built_fmus("pantograph")
    with ThreadPoolExecutor(2) as pool:
        procs = list(pool.map(
            lambda _: _run(MASTER_RUN, path, PYTHONMALLOC="malloc_debug", TMPDIR=str(tmp_path)),
            range(12)))
    failed = [(p.returncode, p.stderr[-300:]) for p in procs if p.returncode != 0]
    assert not failed, failed


#: a host that extracts every instance afresh (four folders) and frees each instance (FMPy then
#: unloads that copy of the binary, except the first: NODELETE); prints the registry of binaries
#: to reset at exit, as JSON, and which of them are loaded
FRESH = r"""
import json, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

path = sys.argv[1]
md = read_model_description(path)
folders = []
for i in range(4):
    folders.append(str(extract(path, tempfile.mkdtemp())))
    s = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], instanceName=f"fresh{i}",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.freeInstance()
m = sys.modules["ocsim_pantograph_pythonfmu_workarounds"]
print(json.dumps({"folders": folders, "registry": list(m._PYTHONFMU_BINARIES),
                  "loaded": [m._loaded_library(p, keep=False) is not None
                             for p in m._PYTHONFMU_BINARIES]}))
"""


def test_registry_of_binaries_keeps_the_loaded_ones_only(built_fmus, tmp_path):
    """Each new binary drops the registered ones unloaded since: after four fresh extractions
    the registry holds the first binary (still loaded) and the last one (unloaded at its free,
    dropped at the next registration), not one path per instance."""
    import json

    proc = _run(FRESH, built_fmus("pantograph"), TMPDIR=str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    folders, registry = out["folders"], out["registry"]
    assert len(registry) == 2, registry
    assert registry[0].startswith(folders[0] + os.sep) and out["loaded"][0]
    assert registry[1].startswith(folders[-1] + os.sep)
