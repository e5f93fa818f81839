"""The FMU conventions shared by all ocsim FMUs (fmus/common/ocsim_fmi_common.py, with the
pythonfmu workarounds of fmus/common/ocsim_pythonfmu_workarounds.py), tested once on every FMU
whose sources exist: validation, failure handling, state save/restore, unique shipped module
names."""
import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from ocsim.line.build import FMU_SOURCES, validate

KINDS = [k for k, s in FMU_SOURCES.items() if s.available]

#: a parameter value that each FMU must reject at initialisation, and the text expected
BAD_PARAMETER = {
    "wind": ("mean_speed", -3.0, "`mean_speed` must be > 0"),
    "catenary": ("contact_tension", -1.0, "`contact_tension` must be positive"),
    "pantograph": ("speed", -1.0, "`speed`"),
}
#: an output to compare in the state tests
PROBE = {"wind": "wind_vy[3]", "catenary": "contact_z[1]", "pantograph": "contact_force"}


@pytest.mark.parametrize("kind", KINDS)
def test_fmu_validates_with_zero_problems(built_fmus, kind):
    assert validate(built_fmus(kind)) == []


@pytest.mark.parametrize("kind", KINDS)
def test_build_options_and_versions_are_recorded(built_fmus, kind):
    path = built_fmus(kind)
    with zipfile.ZipFile(path) as z:
        options = json.loads(z.read(f"resources/{kind}_build.json"))
        xml = z.read("modelDescription.xml").decode()
    assert options["versions"]["pythonfmu"] == "0.7.0"
    assert "Built with counts=" in xml and "pythonfmu" in xml
    for name, value in options["counts"].items():
        assert f"'{name}': {value}" in xml


def test_shipped_helper_and_model_names_are_unique_per_fmu(built_fmus):
    seen = {}
    for kind in KINDS:
        with zipfile.ZipFile(built_fmus(kind)) as z:
            names = {n.split("/")[1].removesuffix(".py") for n in z.namelist()
                     if n.startswith("resources/") and n.count("/") >= 1}
        names -= {"pythonfmu", "slavemodule.txt", f"{kind}_build.json"}
        assert f"ocsim_{kind}_fmi_common" in names and "ocsim_fmi_common" not in names
        assert f"ocsim_{kind}_pythonfmu_workarounds" in names
        assert f"ocsim_{kind}_fmu" in names and FMU_SOURCES[kind].package in names
        modules = {n for n in names if "." not in n}     # packages and .py modules
        assert all(n.startswith(f"ocsim_{kind}") for n in modules), modules   # ocsim's names
        assert "ocsim_pythonfmu_workarounds" not in names
        for other, their in seen.items():
            assert not names & their, f"{kind} and {other} ship the same module names"
        seen[kind] = names


def _step(inst, t, h):
    inst.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)


@pytest.mark.parametrize("kind", KINDS)
def test_state_save_restore_is_bit_identical(built_fmus, fmu_instance, kind):
    inst = fmu_instance(built_fmus(kind))
    inst.init()
    names = [v.name for v in inst.md.modelVariables if v.causality == "output" and v.type == "Real"]
    h = 0.01
    for k in range(3):
        _step(inst, k * h, h)
    state = inst.slave.getFMUstate()
    for k in range(3, 8):
        _step(inst, k * h, h)
    first = np.array(inst.get(names))
    inst.slave.setFMUstate(state)
    for k in range(3, 8):
        _step(inst, k * h, h)
    again = np.array(inst.get(names))
    np.testing.assert_array_equal(first, again)
    # through serialisation into a new instance
    blob = inst.slave.serializeFMUstate(state)
    other = fmu_instance(built_fmus(kind), "other")
    other.init()
    other.slave.setFMUstate(other.slave.deSerializeFMUstate(blob))
    for k in range(3, 8):
        _step(other, k * h, h)
    np.testing.assert_array_equal(first, np.array(other.get(names)))
    inst.slave.freeFMUstate(state)


@pytest.mark.parametrize("kind", KINDS)
def test_bad_parameter_fails_initialisation_with_a_logged_message(built_fmus, fmu_instance, kind):
    name, value, text = BAD_PARAMETER[kind]
    inst = fmu_instance(built_fmus(kind))
    inst.init(**{name: value})
    errors = inst.errors()
    assert any(text in m for m in errors), inst.messages
    assert any("initialisation" in m for m in errors)
    # every step after a failed initialisation fails (pythonfmu reports a False do_step as
    # fmi2Discard), never a crash, and the instance still frees
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
        _step(inst, 0.0, 0.01)
    assert any("refused" in m for m in inst.errors())


#: an input whose NaN in initialisation the model rejects as a failure, not as a refused value
NAN_INPUT = {"catenary": "pantograph_x[1]", "pantograph": "wire_z"}


def _exit_initialisation_with(path, kind, name, value):
    """An FMPy slave of ``path`` left in initialisation with ``name`` = ``value``; returns
    the error of exitInitializationMode (None if it went through)."""
    from ocsim.cosim.errors import SimulationError
    from ocsim.cosim.fmpy_slave import FMPySlave

    s = FMPySlave(path, kind)
    s.instantiate()
    try:
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        s.set_real([s.variables[name].vr], [value])
        try:
            s.exit_initialization_mode()
        except SimulationError as exc:
            return exc
        return None
    finally:
        s.free()


@pytest.mark.parametrize("kind", KINDS)
def test_a_refused_parameter_is_told_by_its_log_category_not_its_text(built_fmus, kind):
    """The FMU logs its model's ParameterError in the log category it declares for refusals
    (the master's PARAMETER_REFUSED: one name on both sides), and the FMPy adapter raises
    ParameterRefused for it; a model error of another kind stays a plain SimulationError."""
    from ocsim.cosim.errors import PARAMETER_REFUSED, ParameterRefused

    path = built_fmus(kind)
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode()
    assert f'<Category name="{PARAMETER_REFUSED}"' in xml
    name, value, text = BAD_PARAMETER[kind]
    exc = _exit_initialisation_with(path, kind, name, value)
    assert isinstance(exc, ParameterRefused) and exc.time is None, exc
    assert text in str(exc) and PARAMETER_REFUSED not in str(exc)
    assert any(line.startswith(f"[ERROR] {PARAMETER_REFUSED}: ") for line in exc.log_lines)
    if kind in NAN_INPUT:
        exc = _exit_initialisation_with(path, kind, NAN_INPUT[kind], float("nan"))
        assert exc is not None and not isinstance(exc, ParameterRefused), exc
        assert f"`{NAN_INPUT[kind]}` must be finite" in str(exc)


@pytest.mark.parametrize("kind", KINDS)
def test_nan_input_or_parameter_gives_a_failed_step_not_a_crash(built_fmus, fmu_instance, kind):
    inst = fmu_instance(built_fmus(kind))
    inputs = [v.name for v in inst.md.modelVariables if v.causality == "input" and v.type == "Real"]
    if inputs:
        inst.init()
        inst.slave.setReal([inst.vr[inputs[0]]], [float("nan")])
        with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
            _step(inst, 0.0, 0.01)
        assert any(f"`{inputs[0]}` must be finite" in m for m in inst.errors()), inst.messages
    else:
        name = BAD_PARAMETER[kind][0]
        inst.init(**{name: float("nan")})
        assert any(f"`{name}` must be finite" in m for m in inst.errors()), inst.messages


SUBPROCESS_CHECK = r"""
import sys, json
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
paths = json.loads(sys.argv[1])
out = {}
for kind, path in paths.items():
    md = read_model_description(path)
    d = extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=kind)
    s.instantiate()
    out[kind] = str(d)
mods = {name: str(getattr(m, "__file__", None)) for name, m in sys.modules.items()}
print(json.dumps({"dirs": out, "modules": mods}))
"""


def test_each_fmu_runs_its_own_shipped_code(built_fmus):
    """In a fresh process (which never imported the source tree), every FMU's helper and
    model package come from that FMU's own resources folder."""
    paths = {k: str(built_fmus(k)) for k in KINDS}
    proc = subprocess.run([sys.executable, "-c", SUBPROCESS_CHECK, json.dumps(paths)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    for kind in KINDS:
        source = FMU_SOURCES[kind]
        root = report["dirs"][kind]
        for module in (*source.helper_modules.values(), source.package):
            assert report["modules"][module].startswith(root), (module, report["modules"][module])
    assert "ocsim_fmi_common" not in report["modules"]
    assert "ocsim_pythonfmu_workarounds" not in report["modules"]


#: run in a fresh process (the test process may hold the source tree's slave modules): K
#: instantiate / initialise / step / free cycles of one FMU, then what the process kept, and
#: at exit the slave module dict's reference count when each module's globals are cleared
REEXECUTION = r"""
import ctypes, gc, json, os, sys, types
import fmpy
from ocsim.cosim.fmpy_slave import FMPySlave
path, unzip, kind, cycles = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
module = None
out = {"values": [], "functions": [], "classes": [], "dict_refs": [], "path_entries": []}
for k in range(cycles):
    s = FMPySlave(path, kind, unzip_dir=unzip)
    s.instantiate()
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    if kind == "pantograph":
        s.set_real([s.variables["wire_z"].vr, s.variables["wire_vz"].vr], [5.3, 0.0])
    s.exit_initialization_mode()
    probe = s.variables[sys.argv[5]].vr
    out["values"].append(float(s.get_real([probe])[0]))
    s.terminate()
    s.free()
    del s
    gc.collect()
    module = sys.modules[f"ocsim_{kind}_fmu"]
    out["functions"].append(sum(isinstance(o, types.FunctionType) for o in gc.get_objects()))
    out["classes"].append(sum(isinstance(o, type) for o in gc.get_objects()))
    out["dict_refs"].append(sys.getrefcount(vars(module)))
    out["path_entries"].append(sum(p.rstrip("/").endswith("resources") for p in sys.path))
helper = sys.modules[f"ocsim_{kind}_pythonfmu_workarounds"]    # the re-execution's counts

def counts():
    d = vars(module)
    refcount = sys.getrefcount(d) - 2                    # the argument and the local name
    pointers = 0                                         # (a loop: no cell holding d)
    for r in gc.get_referrers(d):
        for x in gc.get_referents(r):
            pointers += x is d
    return refcount, pointers

class Probe:
    # reports the slave dict's count when the globals holding it are cleared at exit; reads
    # it at the dict's address (the module's globals may be gone by then)
    def __init__(self, where):
        self.where = where
    def __del__(self, write=os.write, address=id(vars(module)), ssize=ctypes.c_ssize_t):
        write(2, ("exit-probe %s %d\n" % (self.where, ssize.from_address(address).value)).encode())

out["dict_refcount"], out["dict_pointers"] = counts()
out["increfs"] = getattr(helper, "_REEXECUTION_INCREFS", None)
vars(helper)["_zz_exit_probe"] = Probe("helper")    # cleared after the helper's other names
vars(module)["_zz_exit_probe"] = Probe("slave")
print(json.dumps(out), flush=True)
"""


@pytest.mark.parametrize("kind", KINDS)
def test_repeated_instantiation_keeps_no_copy_of_the_slave_module(built_fmus, kind, tmp_path):
    """pythonfmu 0.7.0 executes the slave file again at every instantiation and leaks what
    that makes (the comment before ocsim_pythonfmu_workarounds.ReexecutionGuard): after the first
    cycles the process must keep no further function objects (the copies' methods) and no
    further class (the copies),
    the module dict's reference count
    must stay (pythonfmu decrefs it once per instantiation; the copies' functions used to
    hold it up), the resources folder must be on sys.path once, and every cycle must give
    the same output.

    Issue 12 ("never a crash of the host"): the reference given back for the one pythonfmu
    drops must have no owner. When a list in the helper module held it, interpreter exit
    released the list and took the dict's count through zero while the slave module and its
    functions still pointed at it; the freed dict was used afterwards: glibc's "corrupted
    double-linked list" abort at exit (once in a full test run, once in about 20 runs of a
    libcosimpy host), or a segfault in the last garbage collection following a function's
    ``__globals__`` into the freed dict. Deterministic checks: the dict's count is never
    below the number of references the garbage collector sees, there is one ownerless
    reference per instantiation, and the count stays positive while the modules' globals
    are cleared at exit (the old code: 5 against 17 references, and -7 at exit, for the
    wind FMU)."""
    import fmpy

    path = built_fmus(kind)
    unzip = fmpy.extract(str(path), str(tmp_path / "x"))
    proc = subprocess.run([sys.executable, "-c", REEXECUTION, str(path), unzip, kind, "12",
                           PROBE[kind]], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(set(out["values"])) == 1, out["values"]
    # from the third cycle on (the first ones import modules and fill caches) nothing grows
    assert out["functions"][2:] == [out["functions"][2]] * 10, out["functions"]
    assert out["classes"][2:] == [out["classes"][2]] * 10, out["classes"]
    assert out["dict_refs"][2:] == [out["dict_refs"][2]] * 10, out["dict_refs"]
    assert out["path_entries"] == [1] * 12, out["path_entries"]
    # a reference without a count is one the dict's release frees under its holder's feet
    assert out["dict_refcount"] >= out["dict_pointers"] > 0, out
    assert out["increfs"] == 12, out                    # one per instantiation, no more
    probes = dict(line.split()[1:] for line in proc.stderr.splitlines()
                  if line.startswith("exit-probe "))
    assert set(probes) == {"helper", "slave"}, proc.stderr[-3000:]
    assert all(int(count) > 0 for count in probes.values()), probes
