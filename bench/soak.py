"""Soak: many instantiate / initialise / step / free cycles of each FMU in one process.

    OPENBLAS_NUM_THREADS=1 python bench/soak.py [--cycles 1000] [--steps 10]
        [--kinds wind catenary pantograph] [--extraction cached|fresh|one] [--unused-kept N]

Each cycle is what a master does with an FMU: instantiate with logging on, set up, set
parameters, initialise, step, terminate, free; every cycle uses the same instance name (a
study worker runs case after case with the scenario's instance names). The FMUs are built
once with small counts (2 spans) into a temporary folder. ``--extraction`` says where each cycle's
instance finds the extracted FMU: ``cached`` (default) as a run does now, the FMU file's
extraction shared per process (``FMPySlave`` without ``unzip_dir``); ``fresh`` a new extraction
per cycle, removed after it, as every run did before (one per run, so one per case on a study
worker); ``one`` a single extraction made by the bench and passed as ``unzip_dir``. ``--unused-kept N``
sets ``fmu_file.UNUSED_KEPT`` (with ``cached``: 0 removes the extraction and unloads its binary
after every cycle, and the next cycle extracts it again).

Prints per FMU the resident set size (RSS, ``/proc/self/statm``) after cycles 100, 250, 500
and 1000 (those reached) and the least-squares slope of RSS against the cycle number over the
cycles >= 100 (RSS read after every cycle; the first 100 are allocator and cache warm-up).
Criterion: no growth means a slope below ``SLOPE_LIMIT`` = 1 kB per cycle, i.e. less than
1 MB over 1000 instantiations (a study worker instantiates each FMU once per case). The exit
status is 1 if an FMU grows.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

#: [kB per cycle] the slope below which an FMU counts as not growing (module docstring)
SLOPE_LIMIT = 1.0
#: cycles after which the RSS is printed
REPORT_AT = (100, 250, 500, 1000)
COUNTS = {"spans": 2, "wind_points_per_span": 2, "droppers_per_span": 2, "pantographs": 1}
#: per kind: parameters that keep one cycle cheap (a coarse mesh), and the step [s]
SETTINGS = {
    "wind": ({"span_length": 50.0}, 0.1),
    "catenary": ({"element_length": 2.0, "time_step": 0.001}, 0.001),
    "pantograph": ({}, 0.001),
}


def rss_mb(pid: int | str = "self") -> float:
    """[MB] resident set size of process ``pid`` (``/proc/<pid>/statm``)."""
    with open(f"/proc/{pid}/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def least_squares_slope(x, y) -> float:
    """Slope of the least-squares line through the points (x, y)."""
    n = len(x)
    if n < 2:
        return float("nan")
    mx, my = sum(x) / n, sum(y) / n
    sxx = sum((a - mx) ** 2 for a in x)
    return sum((a - mx) * (b - my) for a, b in zip(x, y)) / sxx if sxx > 0 else float("nan")


def cycle(path: Path, kind: str, unzip: str | None, steps: int) -> None:
    from ocsim.cosim.fmpy_slave import FMPySlave

    params, h = SETTINGS[kind]
    s = FMPySlave(path, kind, unzip_dir=unzip)
    s.instantiate()
    s.setup_experiment(0.0)
    for name, value in params.items():
        s.set_real([s.variables[name].vr], [value])
    s.enter_initialization_mode()
    if kind == "pantograph":
        s.set_real([s.variables["wire_z"].vr, s.variables["wire_vz"].vr], [5.3, 0.0])
    s.exit_initialization_mode()
    for i in range(steps):
        s.do_step(i * h, h)
    s.terminate()
    s.free()


def fresh_cycle(path: Path, kind: str, steps: int, tmp: Path) -> None:
    """One cycle with its own extraction, removed after it (a run before the shared one)."""
    import shutil

    import fmpy

    unzip = fmpy.extract(str(path), tempfile.mkdtemp(prefix=f"{kind}_", dir=tmp))
    try:
        cycle(path, kind, unzip, steps)
    finally:
        shutil.rmtree(unzip, ignore_errors=True)


def main(argv=None) -> int:
    import fmpy

    from ocsim.line.build import build_fmu

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--kinds", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument("--extraction", choices=("cached", "fresh", "one"), default="cached")
    ap.add_argument("--unused-kept", type=int, default=None, metavar="N",
                    help="fmu_file.UNUSED_KEPT (default: as shipped)")
    args = ap.parse_args(argv)
    if args.unused_kept is not None:
        from ocsim.cosim import fmu_file

        fmu_file.UNUSED_KEPT = args.unused_kept
    tmp = Path(tempfile.mkdtemp(prefix="ocsim_soak_"))
    first = min(100, args.cycles)
    from ocsim.cosim import fmu_file

    print(f"extraction: {args.extraction}; unused extractions kept: {fmu_file.UNUSED_KEPT}")
    print(f"{'FMU':11s} {'cycles':>7s} {'RSS [MB]':>9s} {'s/cycle':>8s}")
    grows = []
    for kind in args.kinds:
        path = build_fmu(kind, tmp / kind, COUNTS)
        unzip = fmpy.extract(str(path), str(tmp / f"{kind}_x")) if args.extraction == "one" else None
        ks, rss = [], []
        t0 = time.perf_counter()
        for k in range(1, args.cycles + 1):
            if args.extraction == "fresh":
                fresh_cycle(path, kind, args.steps, tmp)
            else:
                cycle(path, kind, unzip, args.steps)
            if k >= first:
                ks.append(k)
                rss.append(rss_mb())
            if k in REPORT_AT or k == args.cycles:
                print(f"{kind:11s} {k:7d} {rss_mb():9.1f} {(time.perf_counter() - t0) / k:8.4f}",
                      flush=True)
        slope = least_squares_slope(ks, rss) * 1e3      # MB -> kB per cycle
        verdict = "no growth" if slope < SLOPE_LIMIT else "GROWS"
        if slope >= SLOPE_LIMIT:
            grows.append(kind)
        print(f"{kind:11s} slope over cycles {first}-{args.cycles}: {slope:+.2f} kB/cycle "
              f"(criterion: below {SLOPE_LIMIT:g}): {verdict}; RSS {rss[0]:.1f} -> "
              f"{rss[-1]:.1f} MB\n", flush=True)
    return 1 if grows else 0


if __name__ == "__main__":
    sys.exit(main())
