"""System tests: coupled runs of the shipped scenarios through the three FMUs.

The scenarios are copied into one temporary folder per test session, so the FMUs they build on
demand (``../build/fmus/...`` relative to each scenario) land in that session's folder and are
shared by every system test, and nothing is written into the repository.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ocsim.line.build import build_fmu
from ocsim.line.run import run_scenario
from ocsim.line.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def scenario_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("system")
    shutil.copytree(REPO / "scenarios", root / "scenarios")
    return root / "scenarios"


@pytest.fixture(scope="session")
def run(scenario_dir, tmp_path_factory):
    """``run("en50318_2002_300.toml", **overrides)`` → (scenario, RunResult, run folder); checks
    that the run reached its stop time (FMI-NOTES 9: a discarded step must not end a run
    silently)."""

    def go(name: str, out_name: str | None = None, **overrides):
        sc = load_scenario(scenario_dir / name, builder=build_fmu,
                           overrides={k.replace("__", "."): v for k, v in overrides.items()})
        out = tmp_path_factory.mktemp(out_name or Path(name).stem)
        res = run_scenario(sc, out, progress=False)
        assert res.steps == sc.n_steps
        assert abs(res.sim_time_s - (sc.stop_time - sc.start_time)) < 1e-9 * sc.stop_time
        return sc, res, out

    return go
