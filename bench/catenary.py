"""Benchmark of the pure catenary model (no FMI): prints its figures, is not a timed test.

Usage: python bench/catenary.py [--seconds 2] [--spans 10] [--repeat 3]

Prints, for the default seed catenary (10 spans, 1 m elements) at the default 1 ms internal step
and 1 ms communication step, with a 120 N contact force moving at 300 km/h:
- number of degrees of freedom, build time (mesh, form-finding, factorisation);
- wall time per simulated second without and with wind (20 m/s mean lateral wind at 5° attack
  plus a fluctuating part that changes every step, so the wind is a live input);
- Newton iterations per step and factorisations;
- the cost of one step against one sparse solve of the same size (banded Cholesky solve with
  the stored factor, and SuperLU for comparison);
- a profile (cProfile, internal time) of the wind case: what dominates;
- the same runs through the FMU (``--no-fmu`` skips): Catenary.fmu built with the default
  counts by ``ocsim.line.build``, driven by the master's FMPy adapter
  (``ocsim.cosim.fmpy_slave.FMPySlave``) at 1 ms communication steps; each step one vectorised
  ``fmi2SetReal`` (2 contact inputs, plus the 306 wind inputs in the wind case), one
  ``fmi2DoStep``, one ``fmi2GetReal`` of the 3 contact outputs; wall time per simulated
  second, its split (set / doStep / get) and the ratio FMU / pure model (the FMI overhead).
  The FMU runs in a subprocess, which never imports the source tree's ``ocsim_catenary``.
Timings are best-of ``--repeat`` to reduce the effect of other processes on the machine.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import io
import os
import platform
import pstats
import sys
import time
import timeit

import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SPEED, X0, FORCE = 300 / 3.6, 100.0, 120.0     # [m/s], [m], [N] of the moving contact force


def wind_series(n_pts: int, dt: float, n: int, mean: float = 20.0, attack_deg: float = 5.0):
    """Deterministic, time-varying total wind (n, N, 3): mean + 2 m/s fluctuation."""
    a = np.radians(attack_deg)
    rng = np.random.default_rng(1)
    phase = rng.uniform(0, 2 * np.pi, n_pts)
    t = np.arange(n)[:, None] * dt
    fluct = 2.0 * np.sin(2 * np.pi * 0.7 * t + phase)
    w = np.zeros((n, n_pts, 3))
    w[:, :, 1] = (mean + fluct) * np.cos(a)
    w[:, :, 2] = (mean + fluct) * np.sin(a)
    return w


def run(model, seconds: float, wind: np.ndarray | None, speed=SPEED, x0=X0):
    dt = model.params.time_step
    n = int(round(seconds / dt))
    t0 = time.perf_counter()
    for k in range(n):
        model.step(dt, [FORCE], [x0 + speed * k * dt], None if wind is None else wind[k])
    return time.perf_counter() - t0


def fmu_run(path: str, seconds: float, wind: np.ndarray | None, dt: float = 1e-3):
    """One run of Catenary.fmu through the master's FMPy adapter; returns wall times
    (total, set, doStep, get) in s. Integer step count: t = k*dt."""
    sys.path.insert(0, str(REPO))
    from ocsim.cosim.fmpy_slave import FMPySlave

    s = FMPySlave(path, "catenary")
    s.instantiate()
    vr = {v.name: v.vr for v in s.variables.values()}
    n = int(round(seconds / dt))
    n_pts = 0 if wind is None else wind.shape[1]
    inputs = np.array([vr["contact_force[1]"], vr["pantograph_x[1]"]]
                      + [vr[f"wind_v{a}[{i}]"] for a in "xyz" for i in range(1, n_pts + 1)],
                      dtype=np.uint32)
    outputs = np.array([vr["contact_z[1]"], vr["contact_vz[1]"], vr["contact_y[1]"]],
                       dtype=np.uint32)
    values = np.empty(inputs.size)
    values[0] = FORCE
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_real(inputs[1:2], [X0])
    s.exit_initialization_mode()
    t_set = t_step = t_get = 0.0
    clock = time.perf_counter
    t0 = clock()
    for k in range(n):
        a = clock()
        values[1] = X0 + SPEED * k * dt
        if wind is not None:
            values[2:] = wind[k].T.reshape(-1)          # vx[1..N], vy[1..N], vz[1..N]
        s.set_real(inputs, values)
        b = clock()
        s.do_step(k * dt, dt)
        c = clock()
        s.get_real(outputs)
        t_get += clock() - c
        t_step += c - b
        t_set += b - a
    total = clock() - t0
    s.terminate()
    s.free()
    return total, t_set, t_step, t_get


def fmu_worker(path: str, seconds: float, repeat: int, n_pts: int, dt: float) -> int:
    """Subprocess entry: best-of-``repeat`` FMU runs without and with wind, JSON on stdout."""
    n = int(round(seconds / dt))
    wind = wind_series(n_pts, dt, n)
    out = {}
    for label, w in (("no wind", None), ("wind", wind)):
        out[label] = min((fmu_run(path, seconds, w, dt) for _ in range(repeat)),
                         key=lambda r: r[0])
    print(json.dumps(out))
    return 0


def fmu_figures(args, n_pts: int, dt: float, pure: dict) -> None:
    """Build Catenary.fmu (default counts, ``--spans``), run it in a subprocess, print."""
    sys.path.insert(0, str(REPO))
    from ocsim.line.build import build_fmu

    with tempfile.TemporaryDirectory(prefix="ocsim_bench_") as tmp:
        t0 = time.perf_counter()
        path = build_fmu("catenary", Path(tmp), {"spans": args.spans})
        t_build = time.perf_counter() - t0
        cmd = [sys.executable, str(Path(__file__).resolve()), "--fmu-worker", str(path),
               "--seconds", str(args.seconds), "--repeat", str(args.repeat),
               "--points", str(n_pts)]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
    if proc.returncode != 0:
        print(f"FMU run failed:\n{proc.stderr.strip()[-3000:]}")
        return
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"FMU (Catenary.fmu, {args.spans} spans, built and validated in {t_build:.1f} s; "
          f"FMPy through ocsim.cosim.fmpy_slave.FMPySlave, 1 ms communication step):")
    for label, (total, t_set, t_step, t_get) in res.items():
        n_set = 2 + (3 * n_pts if label == "wind" else 0)
        ratio = total / (pure[label] * args.seconds / dt)
        print(f"{label:8s}: {total / args.seconds:.3f} s wall per simulated s (real-time "
              f"factor {args.seconds / total:.2f}); per step: set {n_set} inputs "
              f"{t_set / args.seconds * 1e3:.0f} us, doStep {t_step / args.seconds * 1e3:.0f} "
              f"us, get 3 outputs {t_get / args.seconds * 1e3:.0f} us")
        print(f"          FMU / pure model = {ratio:.3f} (FMI overhead "
              f"{(ratio - 1) * 100:+.1f} %)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per run")
    ap.add_argument("--spans", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-fmu", action="store_true", help="skip the FMU-level figures")
    ap.add_argument("--fmu-worker", metavar="FMU", help=argparse.SUPPRESS)
    ap.add_argument("--points", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.fmu_worker:
        return fmu_worker(args.fmu_worker, args.seconds, args.repeat, args.points, 1e-3)

    import scipy.sparse.linalg as spla
    from ocsim_catenary import CatenaryBuild, CatenaryModel, CatenaryParams

    params = CatenaryParams()
    build = CatenaryBuild(spans=args.spans)
    t0 = time.perf_counter()
    base = CatenaryModel(params, build)
    t_build = time.perf_counter() - t0
    dt = params.time_step
    n = int(round(args.seconds / dt))
    wind = wind_series(base.build.wind_points, dt, n)

    print(f"ocsim catenary benchmark — python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"model: seed-2018, {args.spans} spans, element_length {params.element_length} m, "
          f"time_step {dt * 1e3:g} ms")
    print(f"degrees of freedom: {base.n_dof} ({base.n_free_dof} free), bars "
          f"{base.structure.elem_a.size} ({base.structure.n_cable} cable, "
          f"{base.structure.elem_a.size - base.structure.n_cable} droppers), band half-width "
          f"{base.structure.bandwidth}")
    print(f"build (mesh + form-finding + statics check + factorisation): {t_build * 1e3:.1f} ms")

    results = {}
    for label, w in (("no wind", None), ("wind", wind)):
        best, counters = np.inf, None
        for _ in range(args.repeat):
            m = copy.deepcopy(base)
            el = run(m, args.seconds, w)
            if el < best:
                best, counters = el, m.counters()
        steps = n
        results[label] = best / steps
        print(f"{label:8s}: {best / args.seconds:.3f} s wall per simulated s "
              f"({best / steps * 1e3:.3f} ms per 1 ms step; real-time factor "
              f"{args.seconds / best:.2f}); residual evaluations per step "
              f"{counters['nfev'] / steps:.2f}, factorisations {counters['nlu']}")

    # one sparse solve of the same size
    d = base.dynamics
    r = np.random.default_rng(0).standard_normal(base.n_dof)
    t_band = min(timeit.repeat(lambda: d._solve(r), number=200, repeat=5)) / 200
    lu = spla.splu(d.effective_matrix(d.u).tocsc())
    t_slu = min(timeit.repeat(lambda: lu.solve(r), number=200, repeat=5)) / 200
    print(f"one solve with the stored factor: banded Cholesky {t_band * 1e6:.1f} us, "
          f"SuperLU {t_slu * 1e6:.1f} us")
    for label, t_step in results.items():
        print(f"step / solve ratio ({label}): {t_step / t_band:.1f} x banded solve, "
              f"{t_step / t_slu:.1f} x SuperLU solve")

    # profile of the wind case
    m = copy.deepcopy(base)
    prof = cProfile.Profile()
    prof.enable()
    run(m, min(args.seconds, 1.0), wind)
    prof.disable()
    s = io.StringIO()
    st = pstats.Stats(prof, stream=s).sort_stats("tottime")
    total = sum(v[2] for v in st.stats.values())
    rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:8]
    print("profile, wind case (internal time share):")
    for (fname, line, func), v in rows:
        print(f"  {100 * v[2] / total:5.1f} %  {func} ({os.path.basename(fname)}:{line})")
    if not args.no_fmu:
        fmu_figures(args, base.build.wind_points, dt, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
