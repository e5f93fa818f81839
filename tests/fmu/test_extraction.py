"""One extraction per FMU file and process (ocsim.cosim.fmu_file.acquire_extraction).

Each scenario below runs in a fresh process (``TMPDIR`` pointed at the test's folder, so the
extraction folders it makes and leaves are the test's to inspect), because what is checked
includes the process's exit and the binary it keeps loaded.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

#: the start of each script below: ``start(path, name)`` instantiates the pantograph FMU
#: ``path`` and runs 20 steps against a fixed wire (the instance and its contact force)
START = r"""
import json, shutil, sys
from pathlib import Path
from ocsim.cosim import fmu_file
from ocsim.cosim.fmpy_slave import FMPySlave

def start(path, name):
    s = FMPySlave(path, name)
    s.instantiate()
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_real([s.variables["wire_z"].vr, s.variables["wire_vz"].vr], [5.3, 0.0])
    s.exit_initialization_mode()
    for i in range(20):
        s.do_step(i * 0.001, 0.001)
    return s, float(s.get_real([s.variables["contact_force"].vr])[0])
"""

#: in a fresh process: instances of one FMU file, what they share, their outputs, a deletion
#: of the extraction between instances; prints one JSON line
SHARING = START + r"""
path = sys.argv[1]
out = {}

def run(name):
    s, value = start(path, name)
    s.terminate()
    s.free()
    return s._unzip_dir, value

a = FMPySlave(path, "a")
b = FMPySlave(path, "b")
out["same_folder"] = a._unzip_dir == b._unzip_dir
out["users_two"] = list(fmu_file.extraction_users().values())
a.free(); b.free()     # never instantiated: free releases the extraction all the same
out["users_none"] = list(fmu_file.extraction_users().values())
md = Path(a._unzip_dir) / "modelDescription.xml"
stamp = md.stat().st_mtime_ns
folder1, v1 = run("p1")
folder2, v2 = run("p2")
out["reused"] = folder1 == folder2 == a._unzip_dir and md.stat().st_mtime_ns == stamp
shutil.rmtree(folder2)                      # a host (or a tmp cleaner) deletes the folder
folder3, v3 = run("p3")
out["reextracted"] = folder3 != folder2 and Path(folder3).is_dir()
out["values"] = [v1, v2, v3]
out["root"] = str(Path(folder3).parent)
out["users_end"] = list(fmu_file.extraction_users().values())
print(json.dumps(out))
"""

#: in a fresh process: one instance instantiated and never freed (as after fmi2Fatal), then exit
LEFT_IN_USE = r"""
import sys
from ocsim.cosim.fmpy_slave import FMPySlave
s = FMPySlave(sys.argv[1], "kept")
s.instantiate()
print(s._unzip_dir)
"""


def _python(script: str, *args: str, tmp: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "TMPDIR": str(tmp), "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True,
                          timeout=600, env=env)


def _extraction_roots(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.glob("ocsim_fmus_*"))


def test_instances_share_one_extraction_reextracted_after_deletion(built_fmus, tmp_path):
    """Every instance of one FMU file in a process uses one extraction (never re-extracted
    while it is there), a deleted extraction is made again for the next instance, the
    outputs do not depend on which extraction an instance ran from, and the process's
    extraction folder is gone after it exits."""
    path = built_fmus("pantograph")
    proc = _python(SHARING, str(path), tmp=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["same_folder"] and out["users_two"] == [2] and out["users_none"] == [0]
    assert out["reused"], out
    assert out["reextracted"], out
    assert out["values"][0] == out["values"][1] == out["values"][2], out["values"]
    assert out["users_end"] == [0]
    assert not Path(out["root"]).exists(), "the process's extractions must be removed at exit"
    assert _extraction_roots(tmp_path) == []


def test_extraction_in_use_at_exit_is_kept_then_cleaned_as_stale(built_fmus, tmp_path):
    """An extraction an instance still uses at exit is not removed (its binary is mapped);
    the next process that extracts removes it, its process being gone."""
    path = built_fmus("pantograph")
    proc = _python(LEFT_IN_USE, str(path), tmp=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    kept = Path(proc.stdout.strip().splitlines()[-1])
    assert (kept / "modelDescription.xml").is_file(), "an extraction in use was removed"
    left = _extraction_roots(tmp_path)
    assert len(left) == 1 and kept.parent.name == left[0]
    proc = _python(SHARING, str(path), tmp=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not kept.exists(), "the dead process's extraction was not cleaned"
    assert _extraction_roots(tmp_path) == []


def test_digest_keys_the_extraction(built_fmus, tmp_path):
    """Two copies of one FMU file (same bytes, other paths) share one extraction; the digest
    is the file's SHA-256."""
    import hashlib
    import shutil

    from ocsim.cosim import fmu_file

    src = built_fmus("pantograph")
    copy = tmp_path / "copy.fmu"
    shutil.copyfile(src, copy)
    assert fmu_file.fmu_digest(copy) == fmu_file.fmu_digest(src) \
        == hashlib.sha256(src.read_bytes()).hexdigest()
    a = fmu_file.acquire_extraction(src)
    b = fmu_file.acquire_extraction(copy)
    try:
        assert a == b and (a / "modelDescription.xml").is_file()
        assert fmu_file.extraction_users()[fmu_file.fmu_digest(src)] >= 2
    finally:
        fmu_file.release_extraction(a)
        fmu_file.release_extraction(b)


#: in a fresh process with ``fmu_file.UNUSED_KEPT`` = argv[4]: instances of three FMU files (A,
#: and B, C = A with one more zip entry each: same code, other digests) one after the other, and
#: two instances of B at once; whether each extraction's folder exists and its binary is mapped
#: (``/proc/self/maps``, also a deleted file's mapping) after each step; prints one JSON line.
#: C runs first: the first copy of pythonfmu's binary loaded in a process stays loaded to the
#: end whoever closes it (it defines the binary's STB_GNU_UNIQUE symbols, and glibc never
#: unloads an object that does), so only the later copies can show an unload
RELEASE = START + r"""
fmu_file.UNUSED_KEPT = int(sys.argv[4])
a, b, c = sys.argv[1], sys.argv[2], sys.argv[3]
out = {"values": []}

def state(folder):
    maps = Path("/proc/self/maps").read_text()
    return [Path(folder).is_dir(), str(folder) in maps]

def started(path, name):
    s, value = start(path, name)
    out["values"].append(value)
    return s

def run(path, name):
    s = started(path, name)
    s.terminate()
    s.free()
    return s._unzip_dir

fc = run(c, "c1")
out["c_after_c"] = state(fc)
fa = run(a, "a1")
out["a_after_a"], out["c_after_a"] = state(fa), state(fc)
fb = run(b, "b1")
out["a_after_b"], out["b_after_b"] = state(fa), state(fb)
fa2 = run(a, "a2")
out["a2_after_a2"], out["b_after_a2"] = state(fa2), state(fb)
s1, s2 = started(b, "b2"), started(b, "b3")
fb2 = s1._unzip_dir
out["two_users"] = s2._unzip_dir == fb2
s1.terminate(); s1.free()
out["b2_one_user_left"] = state(fb2)
s2.terminate(); s2.free()
out["b2_none_left"] = state(fb2)
out["kept"] = len(fmu_file.extraction_folders())
out["users_end"] = sorted(fmu_file.extraction_users().values())
print(json.dumps(out))
"""


def _other_file(path: Path, tmp: Path, name: str) -> Path:
    """A copy of the FMU file ``path`` with one more zip entry (same code, other SHA-256)."""
    import shutil
    import zipfile

    other = tmp / f"{name}.fmu"
    shutil.copyfile(path, other)
    with zipfile.ZipFile(other, "a") as zf:
        zf.writestr("documentation/other.txt", f"another file, another digest: {name}\n")
    return other


def _release_run(path: Path, kept: int, tmp: Path) -> dict:
    proc = _python(RELEASE, str(path), str(_other_file(path, tmp, "b")),
                   str(_other_file(path, tmp, "c")), str(kept), tmp=tmp)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_unused_extractions_beyond_the_kept_number_are_removed_and_unloaded(built_fmus,
                                                                            tmp_path):
    """With one unused extraction kept: the extraction unused the longest is removed when
    another falls unused (its folder deleted, its binary no longer mapped), an FMU file whose
    extraction was removed is extracted again for its next instance with the same outputs, and
    an extraction in use is never removed; the process's folder is gone after it exits."""
    out = _release_run(built_fmus("pantograph"), 1, tmp_path)
    assert out["c_after_c"] == [True, True], out            # kept (one unused), binary held
    assert out["a_after_a"] == [True, True], out
    assert out["c_after_a"] == [False, True], out           # removed; the first copy stays
    assert out["a_after_b"] == [False, False], out          # A unused the longest: removed
    assert out["b_after_b"] == [True, True], out
    assert out["a2_after_a2"] == [True, True] and out["b_after_a2"] == [False, False], out
    assert out["two_users"] and out["b2_one_user_left"] == [True, True], out
    assert out["b2_none_left"] == [True, True], out         # B now kept, A removed
    assert out["kept"] == 1 and out["users_end"] == [0], out
    assert len(set(out["values"])) == 1, out["values"]
    assert _extraction_roots(tmp_path) == []


def test_with_none_kept_an_extraction_goes_with_its_last_instance(built_fmus, tmp_path):
    """With ``UNUSED_KEPT = 0`` an extraction is removed and its binary unloaded when its last
    instance is freed, not before (two instances of one file at once); the next instance
    extracts again and computes the same."""
    out = _release_run(built_fmus("pantograph"), 0, tmp_path)
    assert out["c_after_c"] == [False, True], out           # removed; the first copy stays
    for key in ("a_after_a", "a_after_b", "b_after_b", "a2_after_a2", "b_after_a2",
                "b2_none_left"):
        assert out[key] == [False, False], (key, out)
    assert out["two_users"] and out["b2_one_user_left"] == [True, True], out
    assert out["kept"] == 0 and out["users_end"] == [], out
    assert len(set(out["values"])) == 1, out["values"]
    assert _extraction_roots(tmp_path) == []
