"""Benchmark of the wind field: initialisation time and wall time per simulated second.

Prints, for N = 52, 102, 202, 402 points (S = 5, 10, 20, 40 spans of P = 5 points per wire;
N = 2(S P + 1) is even, so these stand for the 51/102/204/408 of the issue), the pure
model's initialisation (Wiener-Khinchin + block Yule-Walker) and the FMU's, and the wall
time per simulated second when the FMU is stepped at 1 ms and at 50 ms communication steps
with all 3N outputs read every step (one vectorised getReal). Ratios are computed within
this one run, since the machine is shared.

    python bench/wind.py [--sim-seconds 5] [--sizes 5 10 20 40]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def bench_model(spans: int):
    from ocsim_wind import WindBuild, WindField, WindParams

    build = WindBuild(spans=spans)
    t0 = time.perf_counter()
    field = WindField(WindParams(), build)
    init = time.perf_counter() - t0
    n = 2000
    t0 = time.perf_counter()
    field.fluctuation_samples(n)
    per_sample = (time.perf_counter() - t0) / n
    return build.n_points, init, per_sample


def bench_fmu(path: Path, sim_seconds: float, step: float):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    unzip = extract(str(path))
    vrs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    t0 = time.perf_counter()
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    init = time.perf_counter() - t0
    n = int(round(sim_seconds / step))
    t0 = time.perf_counter()
    for k in range(n):
        slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
        slave.getReal(vrs)
    wall = time.perf_counter() - t0
    slave.terminate()
    slave.freeInstance()
    return init, wall / (n * step)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=5.0,
                        help="simulated seconds per FMU run (default %(default)s)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20, 40],
                        help="numbers of spans to measure (default %(default)s)")
    args = parser.parse_args()

    from ocsim.line.build import build_fmu

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for spans in args.sizes:
            N, init_model, per_sample = bench_model(spans)
            path = build_fmu("wind", Path(tmp) / f"s{spans}", {"spans": spans})
            init_fmu, wall_1ms = bench_fmu(path, args.sim_seconds, 0.001)
            _, wall_50ms = bench_fmu(path, args.sim_seconds, 0.05)
            rows.append((spans, N, init_model, init_fmu, per_sample * 1e6, wall_1ms, wall_50ms))
            print(f"  measured S = {spans} (N = {N})", flush=True)

    ref = next((r for r in rows if r[1] == 102), rows[0])
    print("\nWindField: initialisation and stepping (wall seconds per simulated second)")
    print(f"{'S':>3s} {'N':>4s} {'init model [s]':>15s} {'init FMU [s]':>13s} "
          f"{'x init(102)':>11s} {'sample [us]':>11s} {'FMU 1 ms':>9s} {'FMU 50 ms':>10s} "
          f"{'x 1ms(102)':>10s}")
    for spans, N, im, ifmu, us, w1, w50 in rows:
        print(f"{spans:3d} {N:4d} {im:15.2f} {ifmu:13.2f} {im / ref[2]:11.2f} {us:11.1f} "
              f"{w1:9.3f} {w50:10.4f} {w1 / ref[5]:10.2f}")
    if len(rows) >= 2:
        Ns = np.array([r[1] for r in rows], float)
        inits = np.array([r[2] for r in rows])
        slope = np.polyfit(np.log(Ns), np.log(inits), 1)[0]
        steps = np.array([r[5] for r in rows])
        slope_s = np.polyfit(np.log(Ns), np.log(steps), 1)[0]
        print(f"\ngrowth with N: initialisation ~ N^{slope:.2f}, stepping at 1 ms ~ N^{slope_s:.2f}")
        print("real time means <= 1.0 wall s per simulated s")


if __name__ == "__main__":
    main()
