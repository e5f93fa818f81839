"""Long run at constant memory: a wind-only scenario run for an hour of simulated time.

    OPENBLAS_NUM_THREADS=1 python bench/long_run.py [--stop-time 3600] [--every 5]
        [--scenario scenarios/wind_only.toml] [--out out/long_run] [--set KEY=VALUE ...]
        [--malloc-trim SECONDS]

Runs the scenario through the normal run path (``load_scenario`` with
``simulation.stop_time`` overridden, then ``run_scenario``: manifest, results.h5 written
chunk by chunk, summary) in this process, which is also the FMU host (FMPy loads the FMUs in
process; the RSS of any child process is added). An observer samples the resident set size
(``/proc/<pid>/statm``) every ``--every`` seconds of wall time together with the simulated
time reached, and the bench prints RSS against simulated time, the least-squares slope in
MB per simulated hour over the samples after the first tenth of the run (start-up: FMU
instantiation, the wind field's AR fit, the allocator's first chunks), and the size of
``results.h5``. A run that fails (an FMU error) still gets its figures up to the failure.

With each sample it also reads glibc's ``mallinfo2()`` (all arenas): the heap the C allocator
has taken from the system (``arena``: its brk/mmap'd arenas, plus ``hblkhd``: the blocks it
mmaps one by one), how much of that is in use (``uordblks`` + ``hblkhd``) and how much is free
but kept (``fordblks``). RSS growing with "in use" is memory something holds; growing with
"free" is the allocator keeping freed memory (fragmentation). ``--malloc-trim S`` calls
``malloc_trim(0)`` (give free memory back to the system) every S seconds of wall time, to
measure how much of the RSS that is; ``MALLOC_ARENA_MAX`` in the environment bounds the arenas.

Criterion (stated before measuring): constant memory means a slope below 1 MB per simulated
hour, so that a 24-hour run would grow by less than 24 MB; for scale the bench also prints
the rate at which results are written (a run that kept its results in memory would grow at
that rate).
"""
from __future__ import annotations

import argparse
import ctypes
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.soak import least_squares_slope, rss_mb  # noqa: E402

#: [MB per simulated hour] the slope below which memory counts as constant (module docstring)
SLOPE_LIMIT = 1.0


def children_rss_mb(pid: int) -> float:
    """[MB] RSS of the child processes of ``pid`` (none with FMPy; counted in case a host
    process is added)."""
    total = 0.0
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return 0.0
    for child in children:
        total += rss_mb(int(child)) + children_rss_mb(int(child))
    return total


class _Mallinfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _libc():
    try:
        libc = ctypes.CDLL(None)
        libc.mallinfo2.restype = _Mallinfo2
        libc.malloc_trim.argtypes = [ctypes.c_size_t]
        return libc
    except (OSError, AttributeError):   # not glibc >= 2.33
        return None


_LIBC = _libc()


def malloc_mb() -> tuple[float, float, float]:
    """[MB] glibc's heap (arenas + mmapped blocks), in use, free but kept (``mallinfo2``;
    NaN without glibc)."""
    if _LIBC is None:
        return (float("nan"),) * 3
    m = _LIBC.mallinfo2()
    return ((m.arena + m.hblkhd) / 1e6, (m.uordblks + m.hblkhd) / 1e6, m.fordblks / 1e6)


def make_sampler(every: float, print_every: int, trim_every: float = 0.0):
    from ocsim.cosim.observers import Observer

    class RssSampler(Observer):
        """(wall time [s], simulated time [s], RSS [MB], heap, in use, free [MB]) every
        ``every`` s of wall time; one in ``print_every`` printed as it is taken (a run stopped
        early keeps its figures); ``malloc_trim(0)`` every ``trim_every`` s if > 0."""

        def __init__(self):
            self.samples = []
            self._wall0 = self._last = self._trimmed = 0.0

        def _sample(self, t: float) -> None:
            pid = os.getpid()
            now = time.monotonic()
            self._last = now
            if trim_every > 0 and _LIBC is not None and now - self._trimmed >= trim_every:
                _LIBC.malloc_trim(0)
                self._trimmed = now
            self.samples.append((now - self._wall0, t, rss_mb(pid) + children_rss_mb(pid),
                                 *malloc_mb()))
            if (len(self.samples) - 1) % print_every == 0:
                print(_row(self.samples[-1]), flush=True)

        def simulation_initialized(self, execution):
            self._wall0 = time.monotonic()
            self._sample(execution.algorithm.time)

        def step_complete(self, execution, k, t):
            if k % 100 == 0 and time.monotonic() - self._last >= every:
                self._sample(t)

        def simulation_finished(self, execution, error):
            self._sample(execution.algorithm.time)

    return RssSampler()


def _row(sample) -> str:
    w, t, r, heap, used, free = sample
    return f"{w:9.0f} {t:10.1f} {r:9.1f} {heap:9.1f} {used:9.1f} {free:9.1f}"


def main(argv=None) -> int:
    from ocsim.line.run import run_scenario
    from ocsim.line.scenario import load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "wind_only.toml")
    ap.add_argument("--stop-time", type=float, default=3600.0, help="[s] simulated time")
    ap.add_argument("--every", type=float, default=5.0, help="[s] wall time between samples")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "long_run")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, as `ocsim run --set` (e.g. a solver setting)")
    ap.add_argument("--print-every", type=int, default=12,
                    help="print one sample in this many (all are used for the slope)")
    ap.add_argument("--malloc-trim", type=float, default=0.0, metavar="SECONDS",
                    help="call glibc's malloc_trim(0) every SECONDS of wall time (0: never)")
    args = ap.parse_args(argv)

    from ocsim.commands import parse_overrides
    from ocsim.cosim.errors import SimulationError
    from ocsim.line.build import build_fmu

    overrides = {**parse_overrides(args.set), "simulation.stop_time": args.stop_time}
    scenario = load_scenario(args.scenario, builder=build_fmu, overrides=overrides)
    sampler = make_sampler(args.every, args.print_every, args.malloc_trim)
    rss_loaded = rss_mb(os.getpid())
    print(f"{args.scenario.name}: stop_time {args.stop_time:g} s; RSS after loading the "
          f"scenario {rss_loaded:.1f} MB; MALLOC_ARENA_MAX="
          f"{os.environ.get('MALLOC_ARENA_MAX', '(unset)')}; malloc_trim every "
          f"{args.malloc_trim:g} s", flush=True)
    print(f"{'wall [s]':>9s} {'sim t [s]':>10s} {'RSS [MB]':>9s} {'heap':>9s} {'in use':>9s} "
          f"{'free':>9s}   (heap, in use, free: glibc mallinfo2 [MB])", flush=True)
    wall0 = time.perf_counter()
    failure = None
    try:
        steps = run_scenario(scenario, args.out, progress=False,
                             extra_observers=[sampler]).steps
    except SimulationError as exc:
        failure, steps = exc, None
    wall = time.perf_counter() - wall0
    rss_end = rss_mb(os.getpid())
    samples = sampler.samples
    w, t = samples[-1][:2]
    print(_row(samples[-1]))
    if failure is not None:
        print(f"THE RUN FAILED at t = {t:g} s ({wall:.0f} s of wall time): {failure}")
    else:
        print(f"{steps} steps in {wall:.0f} s of wall time")
    kept = [(s[1], s[2]) for s in samples if s[1] >= 0.1 * args.stop_time]
    slope_h = least_squares_slope([t for t, _ in kept], [r for _, r in kept]) * 3600.0
    rss = [s[2] for s in samples]
    h5 = args.out / "results.h5"
    size = h5.stat().st_size / 1e6 if h5.exists() else float("nan")
    print(f"samples: {len(samples)} ({len(kept)} after t = {0.1 * args.stop_time:g} s); "
          f"RSS min {min(rss):.1f}, max {max(rss):.1f} MB; after the summary {rss_end:.1f} MB")
    first, last = samples[0], samples[-1]
    print(f"t = {first[1]:g} -> {last[1]:g} s: RSS {last[2] - first[2]:+.1f} MB; glibc heap "
          f"{last[3] - first[3]:+.1f}, in use {last[4] - first[4]:+.1f}, free but kept "
          f"{last[5] - first[5]:+.1f} MB")
    print(f"slope over t >= {0.1 * args.stop_time:g} s: {slope_h:+.2f} MB per simulated hour "
          f"(criterion: below {SLOPE_LIMIT:g}): {'constant' if slope_h < SLOPE_LIMIT else 'GROWS'}")
    print(f"results.h5: {size:.1f} MB ({size / args.stop_time * 3600:.0f} MB per simulated "
          f"hour written)")
    return 0 if slope_h < SLOPE_LIMIT and failure is None else 1


if __name__ == "__main__":
    sys.exit(main())
