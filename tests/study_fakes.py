"""Cheap cases for the study tests: a fake model description (for the scenario checks of the
planner) and a fake runner (for the Dask workers) that writes an ordinary run folder's
``manifest.json`` and ``summary.json`` without any FMU.

The fake "run" of a case with wind speed U, angle γ and seed k gives a contact-force σ of
``sigma(U, gamma, seed)`` (a deterministic pseudo-random number, so that two executions of
the same case are bit-identical and tests can recompute every value); it sleeps
``parameters.sleep`` seconds first (to let a test kill the worker mid-case) and fails with a
SimulationError when U exceeds ``parameters.limit`` (a model failure of one case); its process
dies (SIGKILL, as in a segfault) when U equals ``parameters.crash_at``.
"""

from __future__ import annotations

import json
import textwrap
import time
import tomllib
from pathlib import Path

import numpy as np

from ocsim.cosim.errors import SimulationError
from ocsim.cosim.fmu_file import FmuDescription
from ocsim.cosim.variables import Variable

PARAMETERS = {"mean_speed": 20.0, "deflection_angle": 80.0, "sleep": 0.0, "limit": 1e9,
              "crash_at": -1.0}


def describe(key, path):
    vs = [Variable(n, i, "parameter", "Real", "fixed", start=v)
          for i, (n, v) in enumerate(PARAMETERS.items())]
    vs.append(Variable("seed", 50, "parameter", "Integer", "fixed", start=1))
    vs.append(Variable("force", 51, "output", "Real", "continuous"))
    return FmuDescription.from_variables(vs, model_name="fake", guid="{fake-guid}")


describe.no_file_needed = True


def sigma(U: float, gamma: float, seed: int) -> float:
    """[N] the fake σ: a wind effect plus seed noise."""
    rng = np.random.default_rng([int(seed), int(round(U * 1000)), int(round(gamma * 1000))])
    return 30.0 + 0.1 * U * np.sin(np.radians(gamma)) + float(rng.normal(0.0, 2.0))


def run(case_dir: Path) -> None:
    case_dir = Path(case_dir)
    doc = tomllib.loads((case_dir / "scenario.toml").read_text())
    p = {**PARAMETERS, **doc["instances"]["model"].get("parameters", {})}
    seed = doc["simulation"].get("seed", 1)
    (case_dir / "manifest.json").write_text(json.dumps({"status": "running"}))
    time.sleep(p["sleep"])
    if p["mean_speed"] == p["crash_at"]:   # the process dies as in a segfault of an FMU
        import os
        import signal

        os.kill(os.getpid(), signal.SIGKILL)
    if p["mean_speed"] > p["limit"]:
        (case_dir / "manifest.json").write_text(json.dumps({"status": "failed"}))
        raise SimulationError("model", "fmi2DoStep", 3, 0.5,
                              [f"`mean_speed` = {p['mean_speed']} exceeds `limit` = {p['limit']}"])
    s = sigma(p["mean_speed"], p["deflection_angle"], seed)
    summary = {"pantographs": {"pantograph1": {"mean": 150.0, "std": s,
                                               "spans_evaluated": [5, 6]}},
               "displacement_indices": {"b_p": s / 10, "b_v": s / 20, "b_g": s / 8},
               "sim_time_s": 1.0}
    (case_dir / "summary.json").write_text(json.dumps(summary))
    (case_dir / "manifest.json").write_text(json.dumps({"status": "completed"}))


RUNNER = "study_fakes:run"

BASE_SCENARIO = textwrap.dedent("""
    title = "fake base"
    [simulation]
    stop_time = 1.0
    step_size = 0.1
    seed = 1
    [fmus.model]
    path = "model.fmu"
    [instances.model]
    [instances.model.parameters]
    sleep = 0.0
    """)


def write_study(folder: Path, body: str, scenario: str = BASE_SCENARIO) -> Path:
    """``folder/base.toml`` (the fake scenario) and ``folder/study.toml`` with ``body``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(scenario)
    path = folder / "study.toml"
    path.write_text('scenario = "base.toml"\n' + textwrap.dedent(body))
    return path


def _interruptible(folder: Path) -> int:
    """A 10-case study of 3 s cases on 2 workers (``python tests/study_fakes.py DIR``; the
    Ctrl-C test interrupts it): exit 128 + signal with the message of StudyInterrupted."""
    import sys

    from ocsim.line.study.execute import StudyInterrupted, execute, plan_study
    from ocsim.line.study.spec import load_study

    body = """
        [set]
        "instances.model.parameters.sleep" = 3.0
        [[axes]]
        name = "U"
        parameter = "instances.model.parameters.mean_speed"
        values = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
        """
    plan = plan_study(load_study(write_study(folder / "s", body)), folder / "out",
                      describe=describe)
    try:
        execute(plan, workers=2, runner=RUNNER)
    except StudyInterrupted as exc:
        print(exc, file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(_interruptible(Path(sys.argv[1])))
