"""Speed of the catenary's solver paths side by side (pure model, no FMI): prints its figures,
is not a timed test.

    python bench/catenary_solvers.py [--repeat 2] [--chunk 0.1] [--configs 0,2,3]

EN 50318:2002 catenary of the 300 km/h scenario (10 spans), a contact force 120 ± 40 N (10 Hz)
moving at 300 km/h from x = 50 m, for each configuration of :data:`CONFIGS` (solver, element
length, step, kernel): today's path (``nonlinear``, 0.125 m, 0.25 ms) and the fast path on
several meshes and steps, with its numpy step and its compiled (numba) step. The configurations advance in turns by ``--chunk`` simulated seconds, so
that all of them see the same machine load; prints wall time per simulated second (and this
process's CPU time per step, less sensitive to other processes), the ratio to the first,
nonlinear-force evaluations per step and factorisations.
"""
from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CONFIGS = [("nonlinear", 0.125, 0.00025, "numpy"), ("fast", 0.125, 0.00025, "numpy"),
           ("fast", 0.25, 0.0005, "numpy"), ("fast", 0.125, 0.00025, "compiled"),
           ("fast", 0.25, 0.0005, "compiled"), ("fast", 0.5, 0.0005, "compiled")]


def scenario_params(path: Path):
    """CatenaryParams of a scenario's catenary instance (its `param_set` plus its values and
    the [line] geometry), as the FMU would set them."""
    import dataclasses

    from ocsim_catenary import CatenaryParams, get_parameter_set

    doc = tomllib.loads(path.read_text())
    cp = {**doc["instances"]["catenary"]["parameters"], **doc.get("line", {})}
    base = get_parameter_set(cp.pop("param_set", "seed-2018"))
    if "dropper_x[*]" in cp:
        cp["dropper_x"] = tuple(cp.pop("dropper_x[*]"))
    names = {f.name for f in dataclasses.fields(CatenaryParams)}   # not the start inputs
    return dataclasses.replace(base, **{k: v for k, v in cp.items() if k in names})


def main(argv=None):
    from ocsim_catenary import CatenaryModel, build_for

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2, help="turns per configuration")
    ap.add_argument("--chunk", type=float, default=0.1, help="[s] simulated per turn")
    ap.add_argument("--configs", help="comma-separated indices into CONFIGS (default all; "
                    "the first one chosen is the reference of the ratios)")
    a = ap.parse_args(argv)
    configs = CONFIGS if not a.configs else [CONFIGS[int(i)] for i in a.configs.split(",")]
    base = scenario_params(REPO / "scenarios" / "en50318_2002_300.toml")
    models = {}
    for solver, el, h, kernel in configs:
        p = base.with_values(solver=solver, element_length=el, time_step=h, kernel=kernel)
        models[(solver, el, h, kernel)] = CatenaryModel(
            p, build_for(p, spans=10, wind_points_per_span=5, pantographs=1))
    with open("/proc/loadavg") as fh:
        print(f"load average at start: {fh.read().split()[0]} (2 cores; other sessions may run)")
    speed = 300 / 3.6
    wall = dict.fromkeys(models, 0.0)
    cpu = dict.fromkeys(models, 0.0)      # this process's CPU time: less sensitive to the load
    for _ in range(a.repeat):
        for c, m in models.items():
            h = c[2]
            k0 = m.n_steps
            t0, c0 = time.perf_counter(), time.process_time()
            for k in range(k0, k0 + int(round(a.chunk / h))):
                m.step(h, np.array([120.0 + 40.0 * np.sin(2 * np.pi * 10 * k * h)]),
                       np.array([50.0 + speed * k * h]))
            wall[c] += time.perf_counter() - t0
            cpu[c] += time.process_time() - c0
    today = wall[configs[0]] / models[configs[0]].time
    cpu0 = cpu[configs[0]] / models[configs[0]].time
    for c, m in models.items():
        per = wall[c] / m.time
        print(f"{c[0]:9s} {c[3] if c[0] == 'fast' else '':8s} element {c[1]:5.3f} m step "
              f"{c[2] * 1e3:4.2f} ms dof {m.n_dof:6d}: {per:7.3f} s wall per simulated s "
              f"({per * c[2] * 1e3:6.3f} ms per step; CPU {cpu[c] / m.n_steps * 1e3:6.3f} ms per "
              f"step), ratio to first {today / per:6.2f} (CPU {cpu0 / (cpu[c] / m.time):6.2f}), "
              f"force evaluations/step {m.dynamics.nfev / m.n_steps:.2f}, factorisations "
              f"{m.dynamics.nlu}")


if __name__ == "__main__":
    main()
