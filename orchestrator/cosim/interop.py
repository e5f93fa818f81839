"""Run an exported SSP archive (``ocsim export-ssp``) in another master and record signals.

Used by the interop tests and the top-level README ("Using the FMUs in another master")::

    python -m ocsim.cosim.interop libcosim system.ssp --signals pantograph1.contact_force --out lc.npz
    python -m ocsim.cosim.interop libcosim-osp system.ssp --signals ... --out lc_osp.npz
    python -m ocsim.cosim.interop ecospy system.ssp --signals ... --out ecos.npz

Each run is a plain coupling of the archive as written: the master loads the system, applies
the parameter set, initialises and steps with its own fixed-step algorithm. Run it in its own
process (pythonfmu FMUs share the host's interpreter, FMI-NOTES 1). The ``.npz`` holds
``step`` (communication step counts k ≥ 1), ``time`` (the master's own time after each
step, [s]) and one array per signal ``instance.variable`` sampled after each step (for ecospy
also k = 0, the values right after initialisation).

libcosim (libcosimpy): ``CosimExecution.from_ssp_file`` on the archive (base step from the
SSD's OSP annotation) or ``from_osp_config_file`` on the extracted OspSystemStructure.xml;
a last-value observer read after every ``step()``. ecos (ecospy): ``EcosSimulation(step_size,
ssp_path)``, ``init(parameter_set="scenario")``, ``step()``.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Sequence
from xml.etree import ElementTree as ET

import numpy as np

from .ssp import NAMESPACES, OSP_NAME, PARAMETER_SET, SSD_NAME

__all__ = ["experiment", "run_libcosim", "run_ecospy", "main"]

NS = 1_000_000_000   # libcosim counts time in integer nanoseconds


def experiment(archive) -> dict:
    """Start, stop and base step [s] of an archive's default experiment."""
    with zipfile.ZipFile(archive) as zf:
        root = ET.fromstring(zf.read(SSD_NAME))
    exp = root.find("ssd:DefaultExperiment", NAMESPACES)
    alg = exp.find(".//osp:FixedStepAlgorithm", NAMESPACES)
    return {"start_time": float(exp.get("startTime", 0.0)), "stop_time": float(exp.get("stopTime")),
            "step_size": float(alg.get("baseStepSize"))}


def _steps(start: float, stop: float, h: float) -> int:
    n = round((stop - start) / h)
    if abs(n * h - (stop - start)) > 1e-9 * max(1.0, stop):
        raise ValueError(f"stop time {stop!r} is not a whole number of steps {h!r} after {start!r}")
    return n


def run_libcosim(archive, signals: Sequence[str], *, stop_time: float | None = None,
                 osp: bool = False) -> dict:
    """Run ``archive`` in libcosim; ``osp`` loads its OspSystemStructure.xml instead of the SSD."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    exp = experiment(archive)
    stop = exp["stop_time"] if stop_time is None else stop_time
    n = _steps(exp["start_time"], stop, exp["step_size"])
    with tempfile.TemporaryDirectory(prefix="ocsim_libcosim_") as tmp:
        if osp:
            with zipfile.ZipFile(archive) as zf:
                zf.extractall(tmp)
            ex = CosimExecution.from_osp_config_file(str(Path(tmp) / OSP_NAME))
        else:
            ex = CosimExecution.from_ssp_file(str(archive))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        refs = {}
        for sig in signals:
            inst, var = sig.split(".", 1)
            idx = ex.slave_index_from_instance_name(inst)
            vrs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
            refs[sig] = (idx, vrs[var])
        out = {s: np.empty(n) for s in signals}
        times = np.empty(n)
        for k in range(n):
            if not ex.step():
                raise RuntimeError(f"libcosim: step {k + 1} failed")
            times[k] = ex.status().current_time / NS
            for s, (idx, vr) in refs.items():
                out[s][k] = obs.last_real_values(idx, [vr])[0]
        del ex
    return {"step": np.arange(1, n + 1), "time": times, **out}


def run_ecospy(archive, signals: Sequence[str], *, stop_time: float | None = None,
               parameter_set: str = PARAMETER_SET) -> dict:
    """Run ``archive`` in ecos (ecospy); includes k = 0, the values after initialisation."""
    from ecospy import EcosSimulation

    exp = experiment(archive)
    stop = exp["stop_time"] if stop_time is None else stop_time
    n = _steps(exp["start_time"], stop, exp["step_size"])
    sim = EcosSimulation(step_size=exp["step_size"], ssp_path=str(archive))
    try:
        if sim.init(exp["start_time"], parameter_set) is False:
            raise RuntimeError("ecos: init failed")
        ids = {s: s.replace(".", "::", 1) for s in signals}
        out = {s: np.empty(n + 1) for s in signals}
        times = np.empty(n + 1)
        times[0] = sim.get_time()
        for s, i in ids.items():
            out[s][0] = sim.get_real(i)
        for k in range(1, n + 1):
            times[k] = sim.step(1)
            for s, i in ids.items():
                out[s][k] = sim.get_real(i)
        sim.terminate()
    finally:
        sim.free()
    return {"step": np.arange(0, n + 1), "time": times, **out}


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m ocsim.cosim.interop",
                                description="Run an `ocsim export-ssp` archive in libcosim or ecos "
                                            "and save the signals after every step as .npz")
    p.add_argument("master", choices=["libcosim", "libcosim-osp", "ecospy"])
    p.add_argument("archive", help="system.ssp written by `ocsim export-ssp`")
    p.add_argument("--signals", nargs="+", required=True, metavar="INSTANCE.VARIABLE",
                   help="Real outputs to record, e.g. pantograph1.contact_force")
    p.add_argument("--stop-time", type=float, help="[s] default: the SSD's stopTime")
    p.add_argument("--out", required=True, help=".npz file to write")
    args = p.parse_args(argv)
    if not Path(args.archive).is_file():
        print(f"error: archive `{args.archive}` not found", file=sys.stderr)
        return 2
    from .execution import BLAS_THREADS, blas_threads

    with blas_threads(BLAS_THREADS):   # the FMUs compute in this interpreter: as in ocsim's runs
        if args.master == "ecospy":
            res = run_ecospy(args.archive, args.signals, stop_time=args.stop_time)
        else:
            res = run_libcosim(args.archive, args.signals, stop_time=args.stop_time,
                               osp=args.master == "libcosim-osp")
    np.savez(args.out, **res)
    print(f"{args.master}: {len(res['step'])} samples to t = {res['time'][-1]!r} s -> {args.out}")
    return 0


if __name__ == "__main__":
    code = main()
    # libcosimpy's objects crashed once at interpreter exit ("corrupted double-linked list",
    # SIGABRT) after every result had been written (seen 1 in ~20 runs of the decimated-wind
    # test): the runner's work ends with the .npz, so it leaves without running destructors
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
