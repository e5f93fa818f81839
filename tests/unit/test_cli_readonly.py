"""Folders the user cannot write: `ocsim run --out`, `report --out`, `export-csv --out` and
`salvage --out` exit 2 with one message naming the folder, never a traceback.

CI runs as root, for whom permissions do not bite: the commands then run in a subprocess
without the capabilities that let root ignore them (``setpriv``; CAP_DAC_OVERRIDE and
CAP_DAC_READ_SEARCH dropped), or else as the unprivileged uid/gid 65534 when that user can run
this Python (here it cannot: the interpreter lives under /root, mode 0700); as an ordinary
user, the folders are simply made read-only. The test works in a world-readable folder of its
own under /tmp.
"""
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from test_cli_run import tiny

REPO = Path(__file__).resolve().parents[2]
EN300 = REPO / "scenarios" / "en50318_2002_300.toml"
NOBODY = 65534


#: capabilities by which root writes where permissions say no
DAC_CAPS = "-dac_override,-dac_read_search"


def _as_user() -> tuple[list[str], object, str]:
    """(command prefix, preexec_fn, reason if impossible): how to run a command for which
    file permissions bite. As root: without the capabilities that bypass them
    (``setpriv``, util-linux), else as uid/gid 65534 if that user can run this Python."""
    if os.geteuid() != 0:
        return [], None, ""
    setpriv = shutil.which("setpriv")
    if setpriv:
        return [setpriv, f"--inh-caps={DAC_CAPS}", f"--bounding-set={DAC_CAPS}"], None, ""

    def drop():
        os.setgroups([])
        os.setgid(NOBODY)
        os.setuid(NOBODY)

    probe = subprocess.run([sys.executable, "-c", "pass"], preexec_fn=drop, capture_output=True)
    if probe.returncode != 0:
        return [], None, ("running as root without setpriv, and uid 65534 cannot run "
                          f"{sys.executable}: no unprivileged way to run the CLI here")
    return [], drop, ""


def _writable_by_user(folder: Path, prefix, preexec) -> bool:
    probe = subprocess.run([*prefix, sys.executable, "-c",
                            "import sys, os; open(os.path.join(sys.argv[1], 'p'), 'w')",
                            str(folder)], preexec_fn=preexec, capture_output=True)
    return probe.returncode == 0


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A world-readable folder with the small FMUs built and one finished run in it."""
    root = Path(tempfile.mkdtemp(prefix="ocsim_readonly_"))
    try:
        root.chmod(0o755)
        fmus = root / "fmus"
        run = root / "run"
        proc = subprocess.run([sys.executable, "-m", "ocsim.cli", "run", str(EN300),
                               "--out", str(run), "--quiet", *tiny(fmus)], cwd=REPO,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-3000:]
        for p in [root, *root.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IRGRP | stat.S_IROTH
                    | (stat.S_IXGRP | stat.S_IXOTH if p.is_dir() else 0))
        readonly = root / "readonly"
        readonly.mkdir()
        readonly.chmod(0o555)
        yield root, fmus, run, readonly
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _ocsim(argv, prefix, preexec):
    env = {**os.environ, "HOME": "/tmp", "MPLCONFIGDIR": "/tmp", "OPENBLAS_NUM_THREADS": "1",
           "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([*prefix, sys.executable, "-m", "ocsim.cli", *argv], cwd=REPO,
                          env=env,
                          preexec_fn=preexec, capture_output=True, text=True, timeout=900)


@pytest.mark.parametrize("case", ["run into it", "run below it", "report", "export-csv",
                                  "salvage"])
def test_a_folder_the_user_cannot_write_is_exit_2_naming_it(world, case):
    root, fmus, run, readonly = world
    prefix, preexec, impossible = _as_user()
    if impossible:
        pytest.skip(impossible)
    if _writable_by_user(readonly, prefix, preexec):
        pytest.skip("this user can write a folder of mode 0555 (e.g. CAP_DAC_OVERRIDE without "
                    "being root): the read-only case cannot be produced here")
    argv, named = {
        "run into it": (["run", str(EN300), "--out", str(readonly), "--quiet", *tiny(fmus)],
                        readonly),
        "run below it": (["run", str(EN300), "--out", str(readonly / "new"), "--quiet",
                          *tiny(fmus)], readonly / "new"),
        "report": (["report", str(run), "--out", str(readonly / "plots")], readonly / "plots"),
        "export-csv": (["export-csv", str(run), "--out", str(readonly / "r.csv")],
                       readonly / "r.csv"),
        "salvage": (["salvage", str(run), "--out", str(readonly / "new")], readonly / "new"),
    }[case]
    before = sorted(p.name for p in run.iterdir())
    proc = _ocsim(argv, prefix, preexec)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-3000:])
    assert f"`{named}`" in proc.stderr, proc.stderr
    assert "Permission denied" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert sorted(p.name for p in run.iterdir()) == before     # the run folder untouched
    assert list(readonly.iterdir()) == []
