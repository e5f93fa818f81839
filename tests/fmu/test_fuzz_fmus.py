"""Property-based fuzzing of every parameter and input of each built FMU through FMPy
(issue 12): NaN, +-inf, zero, negative, huge, tiny, out-of-range Integers, nonsense Strings.
Each example must fail with a logged error naming the variable (logged in initialisation for
a parameter, then a refused doStep) or succeed with finite outputs, within 20 s; values that no
range admits must fail. The FMUs are built once for this module (small counts); each FMU is
fuzzed by ``fuzz_driver.py`` in its own process (FMI-NOTES.md 1: the test process may have
imported the model packages from the source tree), which also keeps a crash of the host from
taking pytest down: the test sees the signal.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ocsim.line.build import build_fmu

DRIVER = Path(__file__).with_name("fuzz_driver.py")
#: small counts: 1 span keeps the wind field's fit and the catenary's mesh cheap
COUNTS = {"spans": 1, "wind_points_per_span": 2, "droppers_per_span": 5, "pantographs": 1}
KINDS = ["wind", "catenary", "pantograph"]


@pytest.fixture(scope="module")
def fuzz_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fuzz_fmus")
    return {kind: build_fmu(kind, out / kind, COUNTS) for kind in KINDS}


def _fuzz(path, kind, examples, timeout):
    proc = subprocess.run([sys.executable, str(DRIVER), kind, str(path), str(examples)],
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["kind"] == kind and report["examples"] >= examples // 2, report
    # both outcomes occur, so the property is exercised on both sides
    assert report["failed_as_required"] > 0 and report["accepted"] > 0, report
    assert report["slowest"] < 20.0, report
    return report


@pytest.mark.parametrize("kind", KINDS)
def test_fmu_refuses_hostile_parameters_and_inputs_with_a_logged_error(fuzz_fmus, kind):
    _fuzz(fuzz_fmus[kind], kind, 30, timeout=300)


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_fmu_refuses_hostile_parameters_and_inputs_many_examples(fuzz_fmus, kind):
    _fuzz(fuzz_fmus[kind], kind, 400, timeout=1800)
