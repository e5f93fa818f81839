"""Where the fast path's step goes, numpy step against compiled kernel (pure model, no FMI):
prints its figures, is not a timed test.

    python bench/catenary_kernel.py [--steps 300] [--calls 300] [--wind-only]

EN 50318:2002 catenary of the 300 km/h scenario at the fast path's setting (0.25 m, 0.5 ms,
14 406 DOF), a contact force 120 ± 40 N moving at 300 km/h. Prints

- the numpy step's profile (cProfile over ``--steps`` steps, the top entries by own time);
- this process's CPU time per call of each compiled part (banded solve, against LAPACK's
  ``dpbtrs`` on the same factor; pseudo-force; matrix-free M x and K0 x), of the whole
  compiled step and of ``CatenaryModel.step`` with each kernel (interleaved): CPU time, not
  wall, so that other processes on the machine move the figures less (cache sharing still
  does).

``--wind-only``: instead, ``CatenaryModel.step`` with each kernel on the wind-only scenario's
catenary at the fast path's 5 m elements (606 DOF, 5 ms steps), a varying lateral wind of
≈ 20 m/s at every wind point, started in its static equilibrium (interleaved, CPU time).
"""
from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))


def cpu_us(f, n):
    f()
    t0 = time.process_time()
    for _ in range(n):
        f()
    return (time.process_time() - t0) / n * 1e6


def main(argv=None):
    from scipy.linalg.lapack import dpbtrs

    from catenary_model import CatenaryModel, build_for
    from catenary_model.kernel_loader import load_kernels
    from catenary_solvers import scenario_params

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300, help="steps per model and turn")
    ap.add_argument("--calls", type=int, default=300, help="calls per compiled part")
    ap.add_argument("--wind-only", action="store_true", help="the wind-only case instead")
    a = ap.parse_args(argv)
    if a.wind_only:
        return wind_only(a.steps)
    base = scenario_params(REPO / "scenarios" / "en50318_2002_300.toml")
    models = {}
    for kernel in ("numpy", "compiled"):
        p = base.with_values(solver="fast", element_length=0.25, time_step=0.0005, kernel=kernel)
        models[kernel] = CatenaryModel(p, build_for(p, spans=10, wind_points_per_span=5,
                                                    pantographs=1))
    with open("/proc/loadavg") as fh:
        print(f"load average at start: {fh.read().split()[0]} (2 cores; other sessions may run)")
    h, speed = 0.0005, 300 / 3.6

    def run(m, n):
        k0 = m.n_steps
        for k in range(k0, k0 + n):
            m.step(h, np.array([120.0 + 40.0 * np.sin(2 * np.pi * 10 * k * h)]),
                   np.array([50.0 + speed * k * h]))

    for m in models.values():
        run(m, 100)                       # leave the start transient
    prof = cProfile.Profile()
    prof.enable()
    run(models["numpy"], a.steps)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(12)
    print(f"numpy step, cProfile over {a.steps} steps:")
    print("\n".join(line for line in out.getvalue().splitlines()[4:] if line.strip()))

    m = models["compiled"]
    d, kd, k = m.dynamics, m.dynamics._kdata, load_kernels()
    n = m.n_dof
    rng = np.random.default_rng(1)
    r = rng.random(n)
    u = 1e-3 * rng.random(n)
    out_n = np.empty(n)
    rem = np.empty(kd["d_a"].size)
    taut = np.zeros(rem.size, dtype=bool)
    f = m.external_load(np.array([120.0]), np.array([50.0]))
    parts = {
        "banded solve (compiled)": lambda: k.banded_solve(kd["fac"], kd["fac_d2"], r.copy()),
        "banded solve (dpbtrs)": lambda: dpbtrs(d._cb, r, lower=1),
        "pseudo-force p(u)": lambda: k.pseudo_force(
            u, taut, kd["x0"], kd["c_a"], kd["c_b"], kd["c_l0"], kd["c_k"], kd["c_fe0"],
            kd["c_blk"], kd["d_a"], kd["d_b"], kd["d_l0"], kd["d_k"], kd["d_n0"], kd["d_n0e0"],
            kd["d_ke"], kd["d_blk"], out_n, rem),
        "M x (matrix-free)": lambda: k.mass_product(r, kd["mass"], kd["c_a"], kd["c_b"],
                                                     kd["c_mc"], kd["fixed"], out_n),
        "K0 x (matrix-free)": lambda: k.stiffness_product(
            r, kd["c_a"], kd["c_b"], kd["c_blk"], kd["d_a"], kd["d_b"], kd["d_blk0"],
            kd["s_dof"], kd["s_k"], kd["fixed"], out_n),
        "M x (csr, numpy path)": lambda: d._m @ r,
        "K0 x (csr, numpy path)": lambda: d._k0 @ r,
        "whole compiled step (kernel call)": lambda: d._call_kernel(k, f, None),
    }
    print(f"\nCPU time per call ({a.calls} calls each), EN mesh n = {n}:")
    for name, fn in parts.items():
        print(f"  {name:34s} {cpu_us(fn, a.calls):8.1f} us")
    cpu = dict.fromkeys(models, 0.0)
    for _ in range(2):                                   # interleaved turns
        for kernel, mm in models.items():
            t0 = time.process_time()
            run(mm, a.steps // 2)
            cpu[kernel] += time.process_time() - t0
    per = {kk: cpu[kk] / (2 * (a.steps // 2)) * 1e6 for kk in cpu}
    print(f"  {'CatenaryModel.step, numpy':34s} {per['numpy']:8.1f} us")
    print(f"  {'CatenaryModel.step, compiled':34s} {per['compiled']:8.1f} us   "
          f"(numpy / compiled = {per['numpy'] / per['compiled']:.2f})")


def wind_only(steps):
    import tomllib

    from catenary_model import CatenaryModel, build_for
    from catenary_solvers import scenario_params

    path = REPO / "scenarios" / "wind_only.toml"
    base = scenario_params(path)
    counts = tomllib.loads(path.read_text())["fmus"]["catenary"]["counts"]
    models = {}
    for kernel in ("numpy", "compiled"):
        p = base.with_values(solver="fast", element_length=5.0, kernel=kernel)
        m = CatenaryModel(p, build_for(p, **{k: v for k, v in counts.items()
                                              if k != "droppers_per_span"}))
        models[kernel] = m
    n = models["numpy"].build.wind_points
    wind = np.zeros((n, 3))
    wind[:, 0], wind[:, 1], wind[:, 2] = 3.0, 19.0, 2.0
    for m in models.values():
        m.start_in_wind_equilibrium(wind)
    with open("/proc/loadavg") as fh:
        print(f"load average at start: {fh.read().split()[0]} (2 cores; other sessions may run)")
    cpu = dict.fromkeys(models, 0.0)
    for turn in range(2):
        for kernel, m in models.items():
            h = m.params.time_step
            t0 = time.process_time()
            for k in range(turn * steps, (turn + 1) * steps):
                m.step(h, np.zeros(1), np.zeros(1),
                       wind + 2.0 * np.sin(0.3 * k + np.arange(n))[:, None])
            cpu[kernel] += time.process_time() - t0
    m = models["compiled"]
    print(f"wind only, {m.n_dof} DOF, {m.params.time_step * 1e3:g} ms steps, "
          f"{m.dynamics.nfev / m.n_steps:.2f} force evaluations per step:")
    for kernel in models:
        print(f"  CatenaryModel.step, {kernel:8s} {cpu[kernel] / (2 * steps) * 1e6:8.1f} us CPU")
    print(f"  numpy / compiled = {cpu['numpy'] / cpu['compiled']:.2f}; largest |u| difference "
          f"{np.max(np.abs(m.dynamics.u - models['numpy'].dynamics.u)):.2e} m")


if __name__ == "__main__":
    main()
