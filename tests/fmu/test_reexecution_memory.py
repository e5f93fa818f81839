"""What pythonfmu 0.7.0 keeps of each instantiation, after ocsim's workaround (issue 12).

pythonfmu's ``findClass`` executes the slave file again at every instantiation and leaks, for
every class in the new locals, the list of its MRO and each entry's ``repr`` string and bytes;
and the resources path string it inserts into ``sys.path`` (the comment before
``ReexecutionGuard`` in ``fmus/common/ocsim_pythonfmu_workarounds.py``). The workaround makes the class
statement return a stand-in with a two-entry MRO of fixed ``repr`` strings, releases the
leaked list and the removed path strings. Measured here in a fresh process per FMU: the
memory the binary allocated inside ``fmi2Instantiate`` and still held after the instance is
freed (tracemalloc: no Python frame between FMPy's call and the allocation), and the number of lists the garbage collector tracks, over 30 cycles after 10
of warm-up. Before the workaround (the emptied copy of the class, ``main`` at fa1bd72):
959 B per instantiation for the pantograph FMU and one list more per cycle.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

from pathlib import Path

import pytest

from ocsim.line.build import FMU_SOURCES

REPO = Path(__file__).resolve().parents[2]

KINDS = [k for k, s in FMU_SOURCES.items() if s.available]

#: [B] what may stay allocated inside fmi2Instantiate per instantiation: the two bytes objects
#: pythonfmu makes and never frees (the marker's repr, the class name: 112 B), 2-3 more
#: small blocks (measured 165-270 B in all) and slack; before the workaround 959 B
INSTANTIATE_LIMIT = 500

CYCLES = r"""
import gc, inspect, json, os, sys, tracemalloc
import fmpy.fmi2
from bench.soak import cycle as soak_cycle

path, unzip, kind = sys.argv[1], sys.argv[2], sys.argv[3]

def cycle():
    soak_cycle(path, kind, unzip, 1)      # the soak's cycle (cheap settings), one step

# the line of FMPy's FMU2Slave.instantiate that calls fmi2Instantiate
lines, first = inspect.getsourcelines(fmpy.fmi2.FMU2Slave.instantiate)
lineno = first + next(i for i, l in enumerate(lines) if "fmi2Instantiate(" in l)
for _ in range(10):
    cycle()
gc.collect()
lists0 = sum(type(o) is list for o in gc.get_objects())
tracemalloc.start(3)
s0 = tracemalloc.take_snapshot()
n = 30
for _ in range(n):
    cycle()
gc.collect()
s1 = tracemalloc.take_snapshot()
tracemalloc.stop()
lists1 = sum(type(o) is list for o in gc.get_objects())
# what the binary allocated itself inside fmi2Instantiate: below FMPy's call of it, with no
# Python frame of the slave's code in between (that code's own caches are not pythonfmu's)
only = [tracemalloc.Filter(True, fmpy.fmi2.__file__, lineno=lineno, all_frames=True)]
diff = s1.filter_traces(only).compare_to(s0.filter_traces(only), "traceback")
direct = [d for d in diff if d.traceback[0].filename.startswith(os.path.dirname(fmpy.__file__))]
print(json.dumps({"instantiate_bytes": sum(d.size_diff for d in direct) / n,
                  "lists": lists1 - lists0, "cycles": n, "lineno": lineno}))
"""


@pytest.mark.parametrize("kind", KINDS)
def test_an_instantiation_keeps_almost_nothing_of_the_reexecution(built_fmus, kind, tmp_path):
    """Per instantiation at most ``INSTANTIATE_LIMIT`` bytes stay allocated inside
    fmi2Instantiate, and no list is left (pythonfmu's leaked MRO list is released)."""
    import fmpy

    from bench.soak import COUNTS

    path = built_fmus(kind, **COUNTS)
    unzip = fmpy.extract(str(path), str(tmp_path / "x"))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", CYCLES, str(path), unzip, kind],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["instantiate_bytes"] < INSTANTIATE_LIMIT, out
    assert out["lists"] < out["cycles"] // 4, out
