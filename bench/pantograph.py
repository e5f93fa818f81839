"""Wall time per simulated second of the pantograph at 1 ms communication steps: the pure model
and Pantograph.fmu through FMPy, for each preset; their ratio is the FMI overhead.

Run: python bench/pantograph.py [--seconds 5] [--repeat 3] [--fmu PATH]
Drives each preset with a 1 cm, 2 Hz sinusoidal wire (in contact), default internal step
(0.5 ms, so 2 RK4 steps per communication step). The FMU loop is what a master does per step:
one setReal of (wire_z, wire_vz), doStep, one getReal of the 4 Real outputs and one
getBoolean of in_contact. The FMU runs in a subprocess that never imported the source tree's
``ocsim_pantograph`` (FMI-NOTES 1: it would otherwise be served from ``sys.modules``).
Each figure is the fastest of ``--repeat`` runs, pure model and FMU measured back to back per
preset, since the machine may be shared. Without ``--fmu`` the FMU is built first (about 5 s).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

W0, AMPLITUDE, OMEGA = 5.3, 0.01, 4 * math.pi   # [m], [m], [rad/s]: 1 cm at 2 Hz


def wire(t: float) -> tuple[float, float]:
    """[m], [m/s] wire height and velocity at t [s]."""
    return W0 + AMPLITUDE * math.sin(OMEGA * t), AMPLITUDE * OMEGA * math.cos(OMEGA * t)


def bench_model(name: str, seconds: float, h: float = 1e-3) -> tuple[float, int]:
    """[s] wall time per simulated second of the pure model, and its RHS evaluations."""
    from ocsim_pantograph import Pantograph, PantographParams

    model = Pantograph(PantographParams(model=name))
    model.initialize(*wire(0.0))
    n = round(seconds / h)
    start = time.perf_counter()
    for k in range(1, n + 1):
        model.step(h, *wire(k * h))
    wall = time.perf_counter() - start
    return wall / seconds, model.nfev


def bench_fmu(path: str, name: str, seconds: float, h: float = 1e-3) -> float:
    """[s] wall time per simulated second of Pantograph.fmu through FMPy's FMU2Slave
    (call in a process that has not imported ``ocsim_pantograph``)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate(loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    slave.setString([vr["model"]], [name])
    slave.enterInitializationMode()
    inputs = [vr["wire_z"], vr["wire_vz"]]
    reals = [vr[n] for n in ("contact_force", "x", "head_z", "head_vz")]
    boolean = [vr["in_contact"]]
    slave.setReal(inputs, list(wire(0.0)))
    slave.exitInitializationMode()
    n = round(seconds / h)
    start = time.perf_counter()
    for k in range(n):
        slave.setReal(inputs, list(wire((k + 1) * h)))
        slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        slave.getReal(reals)
        slave.getBoolean(boolean)
    wall = time.perf_counter() - start
    slave.terminate()
    slave.freeInstance()
    return wall / seconds


def _fmu_in_subprocess(path: Path, name: str, seconds: float) -> float:
    proc = subprocess.run([sys.executable, __file__, "--fmu-worker", str(path), name,
                           repr(seconds)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"FMU benchmark of {name} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])["wall_per_second"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time per run [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (fastest kept)")
    parser.add_argument("--fmu", type=Path, help="a built Pantograph.fmu (default: build one)")
    parser.add_argument("--fmu-worker", nargs=3, metavar=("PATH", "PRESET", "SECONDS"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.fmu_worker:
        path, name, seconds = args.fmu_worker
        print(json.dumps({"wall_per_second": bench_fmu(path, name, float(seconds))}))
        return

    from ocsim_pantograph import PRESETS, PantographParams

    with tempfile.TemporaryDirectory(prefix="ocsim_bench_") as tmp:
        path = args.fmu
        if path is None:
            from ocsim.line.build import build_fmu
            path = build_fmu("pantograph", Path(tmp))
        print(f"1 ms communication step, {args.seconds:g} s simulated per run, fastest of "
              f"{args.repeat}; wall seconds per simulated second")
        print(f"{'preset':<20}{'time_step [s]':>14}{'rhs evals/sim s':>17}{'pure model':>12}"
              f"{'FMU (FMPy)':>12}{'FMU/model':>11}{'FMI per step [us]':>19}")
        for name in PRESETS:
            pure, fmu, nfev = math.inf, math.inf, 0
            for _ in range(args.repeat):
                p, nfev = bench_model(name, args.seconds)
                pure = min(pure, p)
                fmu = min(fmu, _fmu_in_subprocess(path, name, args.seconds))
            dt = PantographParams(model=name).time_step
            per_step_us = (fmu - pure) / 1000.0 * 1e6     # 1000 communication steps per s
            print(f"{name:<20}{dt:>14.1e}{nfev / args.seconds:>17.0f}{pure:>12.4f}"
                  f"{fmu:>12.4f}{fmu / pure:>11.2f}{per_step_us:>19.1f}")
    print("real time means <= 1.0 wall s per simulated s")


if __name__ == "__main__":
    main()
