"""The coupled system in other FMI masters: the archive of ``ocsim export-ssp`` run as a plain
coupling in libcosim (libcosimpy 0.0.6, from the SSD and from OspSystemStructure.xml) and in
ecos (ecospy 0.7.2) gives ocsim's own Jacobi run.

Glossary: h communication step, k step count (t_k = t0 + k·h), F contact force [N].

All three masters here are Jacobi-type fixed-step algorithms (every slave steps from the
outputs at t_k), so with FMUs whose outputs are right in initialisation mode (FMI-NOTES 2,
issue 9) they must agree with ocsim's `jacobi` to round-off. Each master runs in its own
process (pythonfmu FMUs share the host's interpreter, FMI-NOTES 1).

Where the force is read: ecos 0.7.2 ends every `step()` with transfer, set of the new inputs
and a second get of every output (`simulation.cpp`), so its `pantograph1.contact_force`, a
direct-feedthrough output, is the force of the state at t_{k+1} against the wire at t_{k+1},
not the one it passed on (against the wire held over the step, what ocsim and libcosim
record). For ecospy the tests read the force as exchanged, the catenary's input
`catenary.contact_force[1]`, and the pantograph's `head_z` (no feedthrough).

These tests caught the fault of issue 9: before the FMUs' outputs were right in initialisation
mode, the catenary's `contact_z` (and the wind FMU's `wind_v*`) were their start values there,
so under libcosim and ecos the pantograph initialised against a wire at 0 m and never touched
it (mean F ≈ 0 N against ≈ 89 N), while the masters reported success.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ocsim.cosim.ssp import export_ssp

REPO = Path(__file__).resolve().parents[2]
pytest.importorskip("libcosimpy")
pytest.importorskip("ecospy")

MASTERS = ["libcosim", "libcosim-osp", "ecospy"]
FORCE = "pantograph1.contact_force"
#: the force as passed on to the catenary (its input): ecos reads outputs again after setting
#: the new inputs, so there FORCE is the feedthrough against the wire at t_{k+1} (module doc)
EXCHANGED_FORCE = "catenary.contact_force[1]"
HEAD = "pantograph1.head_z"
#: round-off only: the masters pass the same numbers to the same FMUs; ecos accumulates its
#: time (t += h) and libcosim rounds it to integer nanoseconds, which the pantograph and
#: catenary do not use (they integrate with step_size), so differences must stay at round-off
RTOL = 1e-9


def run_master(master: str, archive: Path, signals, out: Path) -> dict:
    """Run ``archive`` in ``master`` in a subprocess; the recorded samples."""
    npz = out / f"{master}.npz"
    proc = subprocess.run(
        [sys.executable, "-m", "ocsim.cosim.interop", master, str(archive),
         "--signals", *signals, "--out", str(npz)],
        cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, f"{master} failed:\n{proc.stdout}\n{proc.stderr[-3000:]}"
    with np.load(npz) as d:
        return {k: d[k] for k in d.files}


def check_reached_stop(res: dict, sc) -> None:
    n = sc.n_steps
    assert res["step"][-1] == n
    # libcosim counts integer nanoseconds (exact); ecos adds h n times (n·eps·t of drift)
    assert abs(res["time"][-1] - sc.stop_time) <= 4 * n * np.finfo(float).eps * sc.stop_time


def master_signals(master: str) -> list:
    """What to record in ``master``: ecos' FORCE is sampled after its input update."""
    return [EXCHANGED_FORCE, HEAD] if master == "ecospy" else [FORCE]


def compare_force(res: dict, ref_force: np.ndarray, master: str, ref_head=None) -> None:
    """The master's exchanged force (and, for ecos, ``head_z``) against ocsim's Jacobi run."""
    k = res["step"]
    ref = np.asarray(ref_force)[k]
    got = res[EXCHANGED_FORCE if master == "ecospy" else FORCE]
    if master == "ecospy" and ref_head is not None:
        np.testing.assert_allclose(res[HEAD], np.asarray(ref_head)[k], rtol=RTOL, atol=0,
                                   err_msg=f"{master}: {HEAD}")
    # atol: in contact loss F = 0 in both, where a relative error has no meaning
    atol = RTOL * np.abs(ref).max()
    bad = np.abs(got - ref) > RTOL * np.abs(ref) + atol
    assert not bad.any(), (
        f"{master}: contact force differs from ocsim's Jacobi run at {bad.sum()} of {len(k)} "
        f"steps, first at k = {k[bad][0]}: {got[bad][0]!r} N against {ref[bad][0]!r} N; mean "
        f"{got.mean():.6g} N against {ref.mean():.6g} N")


@pytest.fixture(scope="module")
def coupled(run, tmp_path_factory):
    """``coupled(scenario, **overrides)`` → (scenario, ocsim Jacobi force, archive, head_z
    or None), cached."""
    cache = {}

    def get(name, **overrides):
        key = (name, tuple(sorted(overrides.items())))
        if key not in cache:
            sc, res, out = run(name, simulation__algorithm="jacobi", **overrides)
            from ocsim.cosim.results import read_results

            rec = read_results(out / "results.h5")
            archive = tmp_path_factory.mktemp("ssp") / "system.ssp"
            export_ssp(sc, archive)
            cache[key] = (sc, np.asarray(rec[FORCE]), archive,
                          np.asarray(rec[HEAD]) if HEAD in rec.signals else None)
        return cache[key]

    return get


@pytest.mark.parametrize("master", MASTERS)
def test_en50318_300_in_master_equals_ocsim_jacobi(coupled, master, tmp_path):
    sc, force, archive, head = coupled("en50318_2002_300.toml", simulation__stop_time=0.2)
    res = run_master(master, archive, master_signals(master), tmp_path)
    check_reached_stop(res, sc)
    compare_force(res, force, master, head)


@pytest.mark.slow
@pytest.mark.parametrize("master", MASTERS)
def test_en50318_300_full_in_master_equals_ocsim_jacobi(coupled, master, tmp_path):
    sc, force, archive, head = coupled("en50318_2002_300.toml")
    res = run_master(master, archive, master_signals(master), tmp_path)
    check_reached_stop(res, sc)
    compare_force(res, force, master, head)


@pytest.mark.parametrize("master", MASTERS)
def test_wind_pantograph_in_master_equals_ocsim_jacobi(coupled, master, tmp_path):
    # wind undecimated: libcosim holds a decimated output until the next common multiple of
    # both step counts (see orchestrator/cosim/SSP.md), ocsim and ecos pass it on at once
    sc, force, archive, head = coupled("wind_pantograph_300.toml", simulation__stop_time=0.1,
                                 instances__wind__step_multiple=1)
    res = run_master(master, archive, master_signals(master), tmp_path)
    check_reached_stop(res, sc)
    compare_force(res, force, master, head)


def test_wind_pantograph_decimated_wind_in_ecospy_equals_ocsim_jacobi(coupled, tmp_path):
    """As shipped (wind step multiple 10 → osp:StepSizeHint 5 ms). ecos transfers every
    output after every base step, as ocsim does; prediction from ecos' source (its
    fixed_step_algorithm and simulation::step), not yet seen passing (issue 9)."""
    sc, force, archive, head = coupled("wind_pantograph_300.toml", simulation__stop_time=0.1)
    assert sc.instances["wind"].step_multiple == 10
    res = run_master("ecospy", archive, master_signals("ecospy"), tmp_path)
    check_reached_stop(res, sc)
    compare_force(res, force, "ecospy", head)


WIND_ONLY = """
title = "wind only, decimated"
[simulation]
stop_time = 0.2
step_size = 0.0005
seed = 3
algorithm = "jacobi"
[fmus.wind]
path = "../build/fmus/seed/WindField.fmu"
counts = { spans = 10, wind_points_per_span = 5 }
[instances.wind]
step_multiple = 10
[instances.wind.parameters]
mean_speed = 20.0
deflection_angle = 80.0
attack_angle = 20.0
[record]
signals = ["wind.wind_vx[1]", "wind.wind_vy[40]", "wind.wind_vz[102]"]
"""


@pytest.mark.parametrize("master", ["libcosim", "libcosim-osp"])
def test_decimated_wind_in_libcosim_equals_ocsim(scenario_dir, tmp_path, master):
    from ocsim.line.build import build_fmu
    from ocsim.line.run import run_scenario
    from ocsim.cosim.results import read_results
    from ocsim.line.scenario import load_scenario

    path = scenario_dir / "wind_only_decimated.toml"
    path.write_text(WIND_ONLY, encoding="utf-8")
    sc = load_scenario(path, builder=build_fmu)
    res = run_scenario(sc, tmp_path / "ocsim", progress=False)
    assert res.steps == sc.n_steps
    ref = read_results(tmp_path / "ocsim" / "results.h5")
    archive = tmp_path / "wind.ssp"
    export_ssp(sc, archive)
    signals = [f"wind.{v.name}" for _, v in sc.record]
    got = run_master(master, archive, signals, tmp_path)
    check_reached_stop(got, sc)
    own = got["step"] % 10 == 0          # the wind FMU's own step times t = 10·j·h
    assert own.sum() == sc.n_steps // 10
    for s in signals:
        r = np.asarray(ref[s])[got["step"][own]]
        # the field is a function of time; libcosim's time is k·500000 ns / 1e9, ocsim's
        # t0 + k·h: the same double for these k, so the values are bit-identical
        np.testing.assert_array_equal(got[s][own], r, err_msg=f"{master}: {s}")
