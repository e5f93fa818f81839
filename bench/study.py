"""Cases per minute of one study on a Dask LocalCluster with 1 and with 2 workers, side by side.

    python bench/study.py [--cases 8] [--stop-time 20] [--out out/bench-study]

The study: scenarios/wind_only.toml (seed §4.1, the seed catenary in the wind) with a shorter
stop time, the mean wind speed swept over `--cases` / 2 values × 2 seeds. Each worker count
runs the same cases into its own folder (so nothing is skipped as complete); the FMUs are
built once before the timing. Wall time includes starting the cluster (the user's cost);
the time of the cases alone is printed too. The machine is shared: compare the two columns
of one run, not runs of different days.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from ocsim.line.build import build_fmu  # noqa: E402
from ocsim.line.study.execute import execute, plan_study  # noqa: E402
from ocsim.line.study.spec import load_study  # noqa: E402


def study_file(folder: Path, cases: int, stop_time: float) -> Path:
    speeds = [10.0 + 10.0 * i / max(1, cases // 2 - 1) for i in range(cases // 2)]
    path = folder / "bench_study.toml"
    path.write_text(f'''title = "bench: wind only, U swept, {stop_time:g} s"
scenario = "{REPO / 'scenarios' / 'wind_only.toml'}"
[set]
"simulation.stop_time" = {stop_time}
[[axes]]
name = "U"
parameter = "instances.wind.parameters.mean_speed"
unit = "m/s"
values = {speeds}
[ensemble]
seeds = 2
''')
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=8, help="cases (even, default %(default)s)")
    ap.add_argument("--stop-time", type=float, default=20.0, help="[s] simulated per case")
    ap.add_argument("--out", default=None, help="folder of the runs (default: a temporary one)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per worker count, alternating 1, 2, 1, 2 …; the fastest of each "
                         "is compared (a shared machine's load comes and goes)")
    args = ap.parse_args()
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ocsim_bench_study_"))
    root.mkdir(parents=True, exist_ok=True)
    path = study_file(root, args.cases, args.stop_time)
    study = load_study(path)
    results = {}
    for rep, workers in [(r, w) for r in range(args.repeat) for w in (1, 2)]:
        out = root / f"workers{workers}"
        shutil.rmtree(out, ignore_errors=True)
        plan = plan_study(study, out, builder=build_fmu)   # FMUs built (once) here, untimed
        t0 = time.perf_counter()
        counts = execute(plan, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        if counts["completed"] != len(plan.cases):
            print(f"{workers} worker(s): {counts['failed']} cases failed; see {out}/table.csv")
            return 1
        cases_wall = sum(i["wall_time_s"] for i in _infos(plan))
        print(f"run {rep + 1}, {workers} worker(s): {wall:.1f} s wall (load average "
              f"{os.getloadavg()[0]:.1f} at the end)", flush=True)
        if workers not in results or wall < results[workers][1]:
            results[workers] = (len(plan.cases), wall, cases_wall)
    print(f"study: {args.cases} cases of {args.stop_time:g} s simulated (wind only, seed "
          f"catenary), folder {root}")
    print(f"{'workers':>8s} {'cases':>6s} {'wall [s]':>9s} {'cases/min':>10s} "
          f"{'sum of case walls [s]':>22s} {'occupancy':>10s}")
    for w, (n, wall, cw) in results.items():
        # occupancy: the share of the workers' time spent inside cases (1 = never idle); below
        # the speed-up target with occupancy near 1 means slower cases (cores taken by other
        # jobs), not a study layer that leaves workers waiting
        print(f"{w:8d} {n:6d} {wall:9.1f} {60.0 * n / wall:10.2f} {cw:22.1f} {cw / (w * wall):10.2f}")
    speedup = results[1][1] / results[2][1]
    print(f"speed-up 2 workers / 1 worker: {speedup:.2f} (target >= 1.8; load average now "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores: other jobs take cores too)")
    return 0


def _infos(plan):
    from ocsim.line.study.case_folder import read_case

    return [read_case(pc.dir) for pc in plan.cases]


if __name__ == "__main__":
    sys.exit(main())
