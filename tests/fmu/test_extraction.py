"""One extraction per FMU file and process (orchestrator.cosim.fmu_file.acquire_extraction).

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

#: in a fresh process: instances of one FMU file, what they share, their outputs, a deletion
#: of the extraction between instances; prints one JSON line
SHARING = r"""
import json, shutil, sys
from pathlib import Path
from orchestrator.cosim import fmu_file
from orchestrator.cosim.fmpy_slave import FMPySlave

path = sys.argv[1]
out = {}

def run(name):
    s = FMPySlave(path, name)
    s.instantiate()
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_real([s.variables["wire_z"].vr, s.variables["wire_vz"].vr], [5.3, 0.0])
    s.exit_initialization_mode()
    for i in range(20):
        s.do_step(i * 0.001, 0.001)
    value = float(s.get_real([s.variables["contact_force"].vr])[0])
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
from orchestrator.cosim.fmpy_slave import FMPySlave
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

    from orchestrator.cosim import fmu_file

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
