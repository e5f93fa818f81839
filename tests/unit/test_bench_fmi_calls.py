"""bench/fmi_calls.py on a short EN 50318 run (in a subprocess: it wraps the master's classes):
every call of the coupled step is listed once per step, with the master's own remainder."""
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_every_call_of_the_step_is_timed_once_per_step():
    proc = subprocess.run(
        [sys.executable, str(REPO / "bench" / "fmi_calls.py"),
         str(REPO / "scenarios" / "en50318_2002_300.toml"), "--stop-time", "0.02", "--skip", "0"],
        capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = dict(re.findall(r"^  (\S.*?\S)\s+(\d+)\s+[\d.]+\s+[\d.]+$", proc.stdout, re.M))
    steps = 20                                      # 0.02 s / the scenario's 1 ms exchange
    # the exchange's calls (the catenary's get: contact outputs with the recorded uplifts and
    # contact height; its get of the recorded slack count), none of the initialisation's
    for call in ("alg.step (all)", "catenary doStep", "pantograph1 doStep",
                 "catenary setReal(2)", "pantograph1 setReal(2)", "pantograph1 getReal(5)",
                 "catenary getReal(14)", "catenary getInteger(1)", "observer RecorderObserver"):
        assert int(rows[call]) == steps, (call, proc.stdout)
    assert len(rows) == 10, proc.stdout             # and no other call
    assert "master's own Python per step" in proc.stdout
