"""bench/recorder.py and bench/catenary_kernel.py --against run and print their figures (in
subprocesses: the kernel bench imports a checkout's packages by its own finder). The
--against mode compares this checkout with itself here: both sides must reach the same
contact height (the same model, the same inputs), which is what it checks of two trees."""
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _run(*argv):
    proc = subprocess.run([sys.executable, *map(str, argv)], capture_output=True, text=True,
                          timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_recorder_bench_prints_both_write_paths_per_chunk_size():
    out = _run(REPO / "bench" / "recorder.py", "--rows", "300", "--chunks", "16,64",
               "--repeat", "1", "--reals", "5")
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)$", out, re.M)
    assert [r[0] for r in rows] == ["16", "64"], out
    for _, low, high, ratio in rows:
        assert float(low) > 0 and float(high) > 0
        assert abs(float(ratio) - float(high) / float(low)) < 0.02 * float(ratio) + 0.01


def test_kernel_bench_against_a_checkout_imports_that_checkout():
    out = _run(REPO / "bench" / "catenary_kernel.py", "--against", REPO, "--chunk", "5",
               "--turns", "1")
    z = re.findall(r"^  (this|other)\s+(\S+)\s+CatenaryModel\.step.*contact_z ([-\d.e]+)\)", out,
                   re.M)
    assert [side for side, _, _ in z] == ["this", "other"], out
    assert all(Path(tree).resolve() == REPO for _, tree, _ in z), out
    assert z[0][2] == z[1][2], out                   # the same model stepped the same input
    assert "other / this: step" in out
