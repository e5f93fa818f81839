"""Where a coupled run's step goes, call by call: wall-time medians and means of every FMI call
the master makes per step (each prepared get, set and doStep, by instance), of the whole
algorithm step and of each observer, in one in-process ``ocsim run``. Prints its figures; not
a timed test.

    python bench/fmi_calls.py SCENARIO [--stop-time S] [--skip N] [--set KEY=VALUE ...]

The master's prepared calls (``FMUSlave.reader``/``writer``/``do_step``) and the algorithm's
``step`` are wrapped with a ``perf_counter_ns`` pair each (≈ 0.2–1 µs per call, included in
the figures); only the calls made inside the algorithm's steps count (not those of the
initialisation), and the first ``--skip`` entries of each (the caches' warm-up) are left out. "alg.step" minus
the sum of the calls is the master's own Python per step. A call that is not made every step
(a decimated slave) shows its own count. The run is the scenario's, with the output in a
temporary folder; the numbers are per call on this machine at its current load (shared
machines: compare two checkouts alternated, not figures of two sessions).
"""
from __future__ import annotations

import argparse
import collections
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _instrument(times: dict) -> None:
    """Wrap the master's prepared FMI calls, the algorithm step and the observers' per-step
    hook so that each appends its wall time [ns] to ``times[label]``."""
    from ocsim.cosim import fmpy_slave, observers
    from ocsim.cosim.algorithm import fixed_step

    clock = time.perf_counter_ns
    cls = fmpy_slave.FMPySlave
    stepping = [False]          # inside the algorithm's step (not initialisation, not the end)

    def timed(label, f, always=False):
        record = times[label].append

        def call(*args):
            t0 = clock()
            r = f(*args)
            if always or stepping[0]:
                record(clock() - t0)
            return r
        return call

    def in_step(f):
        def call(*args):
            stepping[0] = True
            try:
                return f(*args)
            finally:
                stepping[0] = False
        return call

    reader, writer, do_step = cls.reader, cls.writer, cls.do_step
    cls.reader = lambda self, type_, vrs: timed(
        f"{self.name} get{type_}({len(vrs)})", reader(self, type_, vrs))
    cls.writer = lambda self, type_, vrs: timed(
        f"{self.name} set{type_}({len(vrs)})", writer(self, type_, vrs))
    cls.do_step = lambda self, t, h: timed(f"{self.name} doStep", do_step)(self, t, h)
    step = fixed_step.FixedStepAlgorithm.step
    fixed_step.FixedStepAlgorithm.step = lambda self: timed(
        "alg.step (all)", in_step(step), always=True)(self)
    for name in dir(observers):
        obs = getattr(observers, name)
        if isinstance(obs, type) and "step_complete" in vars(obs):
            orig = obs.step_complete
            obs.step_complete = (lambda o, label: lambda self, *a: timed(label, o, True)(self, *a))(
                orig, f"observer {obs.__name__}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario file (TOML)")
    ap.add_argument("--stop-time", type=float, default=1.0, help="[s] simulated (default 1)")
    ap.add_argument("--skip", type=int, default=50, help="first steps left out (default 50)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario override, as ocsim run --set")
    a = ap.parse_args(argv)
    times: dict = collections.defaultdict(list)
    _instrument(times)
    from ocsim.cli import main as ocsim

    with tempfile.TemporaryDirectory(prefix="ocsim_fmi_calls_") as tmp:
        out = Path(tmp) / "run"
        args = ["run", a.scenario, "--out", str(out), "--quiet",
                "--set", f"simulation.stop_time={a.stop_time}"]
        for s in a.set:
            args += ["--set", s]
        code = ocsim(args)
        if code:
            return code
        manifest = json.loads((out / "manifest.json").read_text())
    with open("/proc/loadavg") as fh:
        load = fh.read().split()[0]
    print(f"{a.scenario}, {a.stop_time:g} s simulated (load average {load}); wall "
          f"{manifest['wall_time_s']:.2f} s, stepping {manifest['stepping_wall_s']:.2f} s; per "
          f"call after the first {a.skip} steps [us]:")
    print(f"  {'call':42s} {'calls':>7s} {'median':>8s} {'mean':>8s}")
    calls = 0.0
    for label, values in sorted(times.items()):
        v = np.asarray(values[a.skip:], dtype=float) / 1000.0
        if v.size == 0:
            continue
        print(f"  {label:42s} {v.size:7d} {np.median(v):8.1f} {v.mean():8.1f}")
        if not label.startswith(("alg.", "observer")):
            calls += v.sum()
    whole = np.asarray(times["alg.step (all)"][a.skip:], dtype=float) / 1000.0
    if whole.size:
        print(f"  master's own Python per step (alg.step minus its calls, means): "
              f"{(whole.sum() - calls) / whole.size:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
