"""A first run that says what it does (issue 22): with an empty kernel cache the catenary's
numba compile is announced before it starts (what, why, about how long, once per machine,
where it is cached), as plain lines without a terminal and as a bar on one; ``ocsim build``
compiles it, so a run then finds it ready and says nothing. The cache is pointed at a
temporary folder (``OCSIM_CACHE_DIR``, read by ``catenary_model/kernel_cache.py``)."""
from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ocsim.line import kernel_notice
from ocsim.line.kernel_notice import KernelNotice, KernelState, pending_kernels
from ocsim.line.run import run_scenario
from ocsim.line.scenario import load_scenario

SCENARIO = textwrap.dedent("""
    title = "catenary alone on the fast path"
    [simulation]
    stop_time = 0.01
    step_size = 0.001
    [fmus.catenary]
    path = "fmus/Catenary.fmu"
    counts = { spans = 2, droppers_per_span = 5, wind_points_per_span = 5, pantographs = 1 }
    [instances.catenary.parameters]
    solver = "fast"
    "contact_force[1]" = 0.0
    "pantograph_x[1]" = 10.0
    [record]
    signals = ["catenary.contact_z[1]"]
    """)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``ocsim build --only catenary`` with an empty cache: (folder, cache, stderr)."""
    root = tmp_path_factory.mktemp("kernel")
    cache = root / "cache"
    env = {**os.environ, "OCSIM_CACHE_DIR": str(cache)}
    proc = subprocess.run([sys.executable, "-m", "ocsim.cli", "build", "--only", "catenary",
                           "--spans", "2", "--out", str(root / "fmus")], env=env,
                          capture_output=True, text=True, cwd=root, timeout=900)
    assert proc.returncode == 0, proc.stderr
    (root / "scenario.toml").write_text(SCENARIO)
    return root, cache, proc.stderr


def test_the_compile_is_announced_before_it_starts_with_an_empty_cache(built):
    root, cache, err = built
    said = [line for line in err.splitlines() if line.startswith("ocsim: ")]
    assert len(said) == 2, err
    first, last = said
    assert first.startswith("ocsim: compiling the catenary's fast-path kernel (numba; "
                            "Catenary.fmu): the first run on this machine compiles it, about ")
    assert "once per machine" in first and "later runs load it in about a second" in first
    assert re.search(rf"cached in {re.escape(str(cache))}/catenary-kernels/[0-9a-f]{{16}};", first)
    assert re.fullmatch(rf"ocsim: catenary kernel compiled in \d+\.\d s; cached in "
                        rf"{re.escape(str(cache))}/catenary-kernels/[0-9a-f]{{16}}", last)
    assert "\r" not in err                      # no terminal: plain lines, no bar
    (marker,) = cache.glob("catenary-kernels/*/compiled.json")
    assert json.loads(marker.read_text())["seconds"] > 0
    assert any(marker.parent.glob("ocsim_catenary_kernels_*/__pycache__/*.nbi"))


def test_after_the_build_a_first_run_finds_the_kernel_ready_and_says_nothing(built):
    root, cache, _ = built
    env = {**os.environ, "OCSIM_CACHE_DIR": str(cache)}
    proc = subprocess.run([sys.executable, "-m", "ocsim.cli", "run", "scenario.toml", "--out",
                           "run", "--quiet"], env=env, capture_output=True, text=True, cwd=root,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "compiling" not in proc.stderr and "building" not in proc.stderr, proc.stderr
    manifest = json.loads((root / "run" / "manifest.json").read_text())
    assert manifest["startup_wall_s"] > 0 and manifest["stepping_wall_s"] > 0


def test_compiling_a_compiled_kernel_again_does_nothing_and_says_nothing(built, monkeypatch,
                                                                        capsys):
    root, cache, _ = built
    monkeypatch.setenv("OCSIM_CACHE_DIR", str(cache))
    state = kernel_notice.compile_kernel(root / "fmus" / "Catenary.fmu")
    assert state.compiled and state.folder.parent == cache / "catenary-kernels"
    assert capsys.readouterr().err == ""


def test_a_run_says_whether_it_will_compile_from_the_fmu_and_the_cache(built, monkeypatch,
                                                                       tmp_path, capsys):
    root, cache, _ = built
    monkeypatch.setenv("OCSIM_CACHE_DIR", str(tmp_path / "empty"))
    sc = load_scenario(root / "scenario.toml")
    (state,) = pending_kernels(sc)
    assert not state.compiled and state.folder.is_relative_to(tmp_path / "empty")
    assert state.fmu == sc.fmus["catenary"].path
    monkeypatch.setenv("OCSIM_CACHE_DIR", str(cache))
    assert pending_kernels(sc) == []
    # the run's own notice: said before the initialisation, ended by it (here the kernel is
    # cached, so the state is forced to "not compiled" to see the wiring)
    monkeypatch.setattr(kernel_notice, "pending_kernels", lambda scenario: [state])
    run_scenario(sc, tmp_path / "run", progress=False)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("ocsim: ")]
    assert lines[0].startswith("ocsim: compiling the catenary's fast-path kernel")
    assert lines[1].startswith("ocsim: catenary kernel compiled in ")


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_on_a_terminal_the_notice_is_a_bar_of_the_elapsed_time(tmp_path):
    state = KernelState(Path("Catenary.fmu"), "0" * 16, tmp_path / "k", False, 3.0)
    stream = _Terminal()
    notice = KernelNotice(state, progress=None, stream=stream).start()
    import time

    time.sleep(1.2)
    notice.stop()
    text = stream.getvalue()
    assert text.startswith("ocsim: compiling the catenary's fast-path kernel (numba; "
                           "Catenary.fmu): the first run on this machine compiles it, about 3 s")
    assert "compiling the catenary kernel: " in text and "/3 s (estimate)" in text
    assert "\r" in text                           # redrawn in place
    assert re.search(r"ocsim: catenary kernel compiled in 1\.\d s", text)
    plain = io.StringIO()                         # not a terminal: the two lines only
    KernelNotice(state, progress=None, stream=plain).start().stop()
    assert len(plain.getvalue().splitlines()) == 2 and "\r" not in plain.getvalue()


def test_building_on_demand_compiles_the_kernel_as_ocsim_build_does(monkeypatch, tmp_path):
    """The builder of ``ocsim run`` / ``ocsim.run`` and studies (the README's main command
    builds its FMUs on demand) compiles the catenary's kernel right after building it."""
    from ocsim import api
    from ocsim.line import build

    done = []
    monkeypatch.setattr(build, "build_fmu", lambda kind, out, counts, aero_tables=():
                        tmp_path / f"{kind}.fmu")
    monkeypatch.setattr(kernel_notice, "compile_kernel", lambda path: done.append(path.name))
    for kind in ("wind", "catenary", "pantograph"):
        api.reporting_builder(kind, tmp_path, {})
    assert done == ["catenary.fmu"]
