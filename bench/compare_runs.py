"""Compare two run folders signal by signal: are they bit-identical?

    python bench/compare_runs.py RUN_A RUN_B

Prints, for every recorded signal of ``results.h5`` (and the time column), whether the two
runs hold the same array bit for bit (``numpy.array_equal``; NaN never occurs in results), the
largest absolute difference otherwise, and whether ``summary.json`` is equal apart from the
wall times. Exit 0 when everything is identical, 1 otherwise. Used to show that a refactor
changed no result (README.md, "Rebuilding after a change").
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ocsim.cosim.results import read_results, results_file


def _strip(summary: dict) -> dict:
    # wall times (whole run, start-up, stepping) are not results
    return {k: v for k, v in summary.items() if "wall" not in k}


def compare(a: Path, b: Path) -> bool:
    ra, rb = read_results(results_file(a)), read_results(results_file(b))
    same = list(ra.signals) == list(rb.signals)
    print(f"signals: {len(ra.signals)} in A, {len(rb.signals)} in B, same list: {same}")
    n_equal = 0
    for name in ["time"] + [s for s in ra.signals if s in rb.signals]:
        x = ra.time if name == "time" else ra[name]
        y = rb.time if name == "time" else rb[name]
        if x.shape == y.shape and np.array_equal(x, y):
            n_equal += 1
        else:
            same = False
            diff = (np.max(np.abs(np.asarray(x, float) - np.asarray(y, float)))
                    if x.shape == y.shape else f"shapes {x.shape} vs {y.shape}")
            print(f"  DIFFERS {name}: max |A - B| = {diff}")
    print(f"bit-identical arrays: {n_equal} of {len(ra.signals) + 1} (time column included)")
    sa = _strip(json.loads((a / "summary.json").read_text()))
    sb = _strip(json.loads((b / "summary.json").read_text()))
    print(f"summary.json equal (wall time aside): {sa == sb}")
    return same and sa == sb


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(0 if compare(Path(sys.argv[1]), Path(sys.argv[2])) else 1)
