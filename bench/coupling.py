"""Discretisation and co-simulation coupling studies of the EN 50318:2002 case through the FMUs.

Every case is ``ocsim run scenarios/en50318_2002_<speed>.toml`` with ``--set`` overrides, in its
own process (``--jobs`` at a time), and reads the run's summary.json: contact force filtered
0–20 Hz over spans 5 and 6. Prints one table per study. Long (minutes to an hour): not in CI.

    python bench/coupling.py mesh [--speed 300] [--jobs 2]
        element_length 1, 0.5, 0.25, 0.125, 0.0625 m at the scenario's step (Gauss–Seidel), then
        time_step = communication step 1, 0.5, 0.25 ms at the scenario's element_length.
    python bench/coupling.py fast [--speed 300] [--jobs 2]
        the fast catenary path (``solver = "fast"``): element_length 0.5, 0.25, 0.125 m at
        0.5 ms, then time_step = communication step 1, 0.5, 0.25 ms at 0.25 m; Δ against
        today's path as shipped (``solver = "nonlinear"``, the scenario's mesh and step).
    python bench/coupling.py coupling [--speed 300] [--jobs 2]
        Jacobi, Gauss–Seidel and iterative coupling at communication steps 2, 1, 0.5, 0.25 ms,
        with the internal steps of both FMUs fixed at 0.25 ms (so only the coupling changes);
        errors against the iterative scheme at 0.25 ms; and Gauss–Seidel with 0.5 ms steps
        throughout (communication and both internal steps). ``--element-length`` runs it on another mesh (cheaper).
    python bench/coupling.py exchange [--speed 300] [--jobs 2]
        the shipped fast path (its mesh and 0.5 ms internal steps in both FMUs) exchanging
        every 0.5, 1 and 2 ms, Gauss–Seidel and Jacobi; Δ against today's path (the reference,
        as ``fast``): what the communication step of the scenario costs in accuracy
        (docs/journal/2026-12-15-exchange-step.md).

Options: ``--out DIR`` keeps the run folders (default: a temporary folder), ``--only NAME``
runs the cases whose label contains NAME.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CAT = "instances.catenary.parameters."
PAN = "instances.pantograph1.parameters."
KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "contact_loss_percent")
#: today's (reference) catenary path of the EN 50318 scenarios before issue 10: the studies of
#: the reference run on it whatever the shipped scenario selects (it now ships the fast path)
REFERENCE = {CAT + "solver": "nonlinear", CAT + "element_length": 0.125,
             CAT + "time_step": 0.00025, PAN + "time_step": 0.00025,
             "simulation.step_size": 0.00025}
#: iterative coupling: converged when contact force, x, wire height and velocity change less
#: than 1e-9 + 1e-7·|value| between two iterates (1e-5 N on 100 N; far below the step effects)
ITERATIVE = {"algorithm_options.rtol": 1e-7, "algorithm_options.atol": 1e-9,
             "algorithm_options.max_iterations": 30}


def scenario(speed: int) -> Path:
    return REPO / "scenarios" / f"en50318_2002_{speed}.toml"


def run_case(label: str, speed: int, overrides: dict, out: Path) -> dict:
    """One `ocsim run` in a subprocess; returns the statistics, wall time and counters."""
    cmd = [sys.executable, "-m", "ocsim.cli", "run", str(scenario(speed)), "--quiet",
           "--out", str(out)]
    for k, v in overrides.items():
        cmd += ["--set", f"{k}={json.dumps(v)}"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=str(REPO))
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])
        return {"label": label, "error": " | ".join(last[-3:])[:300], "wall": wall}
    summary = json.loads((out / "summary.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    stats = summary["pantographs"]["pantograph1"]
    return {"label": label, "stats": stats, "wall": wall,
            "run_wall": manifest.get("wall_time_s"), "sim": manifest.get("sim_time_s"),
            "counters": manifest.get("counters", {})}


def run_all(cases, speed, out_root: Path, jobs: int) -> list[dict]:
    def one(i_case):
        i, (label, ov) = i_case
        r = run_case(label, speed, ov, out_root / f"case{i:02d}")
        print(f"  done: {label:40s} {'FAILED ' + r['error'] if 'error' in r else ''}"
              f" ({r['wall']:.0f} s)", file=sys.stderr, flush=True)
        return r

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, enumerate(cases)))


def _row(r: dict, ref: dict | None) -> str:
    label = f"{r['label']:34s}"
    if "error" in r:
        return f"{label} failed: {r['error']}"
    s = r["stats"]
    line = (f"{label} {s['mean']:8.2f} {s['std']:7.2f} {s['max']:7.2f} {s['min']:7.2f} "
            f"{s['stat_min']:8.2f} {s['uplift_max_mm']:7.2f} {s['contact_loss_percent']:5.2f}")
    if ref is not None and "stats" in ref:
        rs = ref["stats"]
        line += (f" {100 * (s['std'] / rs['std'] - 1):+7.2f}% {100 * (s['max'] / rs['max'] - 1):+7.2f}%"
                 f" {100 * (s['min'] / rs['min'] - 1):+7.2f}%")
    else:
        line += " " * 27
    line += f" {r['run_wall'] / r['sim']:7.1f}"
    return line


HEADER = (f"{'case':34s} {'mean':>8s} {'σ':>7s} {'max':>7s} {'min':>7s} {'Fm−3σ':>8s} "
          f"{'uplift':>7s} {'loss':>5s} {'Δσ':>8s} {'Δmax':>8s} {'Δmin':>8s} {'wall/sim':>7s}")


def mesh_study(speed, out_root, jobs, only):
    base = {"step_size": REFERENCE["simulation.step_size"],
            "element_length": REFERENCE[CAT + "element_length"]}
    h = base["step_size"]
    cases = []
    for el in (1.0, 0.5, 0.25, 0.125, 0.0625):
        cases.append((f"element {el:g} m, h {h * 1e3:g} ms",
                      {**REFERENCE, CAT + "element_length": el}))
    for ts in (0.001, 0.0005, 0.00025):
        cases.append((f"element {base['element_length']:g} m, h {ts * 1e3:g} ms",
                      {**REFERENCE, CAT + "element_length": base["element_length"],
                       CAT + "time_step": ts,
                       "simulation.step_size": ts, "simulation.output_interval": ts,
                       PAN + "time_step": min(ts, 0.0005)}))
    cases = [c for c in cases if only in c[0]]
    results = run_all(cases, speed, out_root, jobs)
    print(f"\nDiscretisation study, EN 50318:2002 {speed} km/h, Gauss–Seidel, through the FMUs "
          f"(Δ against the finest case of each block)")
    print(HEADER)
    meshes = [r for r in results if r["label"].endswith(f"h {h * 1e3:g} ms") and
              r["label"].startswith("element") and "error" not in r]
    ref_mesh = min(meshes, key=lambda r: float(r["label"].split()[1])) if meshes else None
    for r in results[:5] if not only else results:
        print(_row(r, ref_mesh))
    steps = [r for r in results[5:] if "error" not in r]
    ref_step = steps[-1] if steps else None
    print()
    for r in results[5:]:
        print(_row(r, ref_step))
    return results


def fast_study(speed, out_root, jobs, only):
    def steps(ts):
        return {CAT + "time_step": ts, "simulation.step_size": ts,
                "simulation.output_interval": ts, PAN + "time_step": ts}

    cases = [("today (reference path)", REFERENCE)]
    for el in (0.5, 0.25, 0.125):
        cases.append((f"fast, element {el:g} m, h 0.5 ms",
                      {CAT + "solver": "fast", CAT + "element_length": el, **steps(0.0005)}))
    for ts in (0.001, 0.0005, 0.00025):
        cases.append((f"fast, element 0.25 m, h {ts * 1e3:g} ms",
                      {CAT + "solver": "fast", CAT + "element_length": 0.25, **steps(ts)}))
    cases = [c for c in cases if only in c[0] or c[0].startswith("today")]
    results = run_all(cases, speed, out_root, jobs)
    ref = results[0] if "error" not in results[0] else None
    print(f"\nFast catenary path, EN 50318:2002 {speed} km/h, Gauss–Seidel, through the FMUs "
          f"(Δ against today's path as shipped)")
    print(HEADER)
    for r in results:
        print(_row(r, ref))
    return results


def coupling_study(speed, out_root, jobs, only, element_length=None, internal=0.00025):
    fixed = {**REFERENCE, CAT + "time_step": internal, PAN + "time_step": internal}
    if element_length:
        fixed[CAT + "element_length"] = element_length
    cases = []
    for h in (0.002, 0.001, 0.0005, 0.00025):
        common = {**fixed, "simulation.step_size": h, "simulation.output_interval": h}
        cases.append((f"jacobi, h {h * 1e3:g} ms", {**common, "simulation.algorithm": "jacobi"}))
        cases.append((f"gauss-seidel, h {h * 1e3:g} ms",
                      {**common, "simulation.algorithm": "gauss-seidel"}))
        cases.append((f"iterative, h {h * 1e3:g} ms",
                      {**common, "simulation.algorithm": "iterative", **ITERATIVE}))
    el = {CAT + "element_length": element_length} if element_length else {}
    cases.append(("gauss-seidel, h 0.5 ms, internal 0.5 ms",
                  {**el, "simulation.step_size": 0.0005, "simulation.output_interval": 0.0005,
                   CAT + "time_step": 0.0005, PAN + "time_step": 0.0005}))
    cases = [c for c in cases if only in c[0]]
    results = run_all(cases, speed, out_root, jobs)
    ref = next((r for r in results if r["label"] == "iterative, h 0.25 ms" and "error" not in r), None)
    mesh = element_length or REFERENCE[CAT + "element_length"]
    print(f"\nCoupling study, EN 50318:2002 {speed} km/h, element_length {mesh:g} m, internal steps "
          f"{internal * 1e3:g} ms in both FMUs (last row: 0.5 ms steps throughout); "
          "Δ against the iterative scheme at 0.25 ms")
    def per_step(r):
        it = r.get("counters", {}).get("iterations")
        if not (it and r.get("sim")):
            return ""
        h = float(r["label"].split("h ")[1].split()[0].rstrip(",")) * 1e-3
        return f"  {it / round(r['sim'] / h):5.2f}"

    _print_rows(results, ref, "  iter/step", per_step)
    return results


def exchange_study(speed, out_root, jobs, only, internal=0.0005):
    fast = {CAT + "solver": "fast", CAT + "element_length": 0.25, CAT + "time_step": internal,
            PAN + "time_step": internal}
    cases = [("today (reference path)", REFERENCE)]
    for algorithm in ("gauss-seidel", "jacobi"):
        for h in (0.0005, 0.001, 0.002):
            cases.append((f"fast, {algorithm}, exchange {h * 1e3:g} ms",
                          {**fast, "simulation.algorithm": algorithm, "simulation.step_size": h,
                           "simulation.output_interval": h}))
    cases = [c for c in cases if only in c[0] or c[0].startswith("today")]
    results = run_all(cases, speed, out_root, jobs)
    ref = results[0] if "error" not in results[0] else None
    print(f"\nCommunication step of the fast path, EN 50318:2002 {speed} km/h, element_length "
          f"0.25 m, internal steps {internal * 1e3:g} ms in both FMUs, through the FMUs "
          "(Δ against today's path, the reference: nonlinear 0.125 m / 0.25 ms)")
    def uplift(r):
        if not ref or "error" in r or r is ref:
            return ""
        up, up_ref = r["stats"]["uplift_max_mm"], ref["stats"]["uplift_max_mm"]
        return f"  {(up / up_ref - 1) * 100:+7.2f}%"

    _print_rows(results, ref, "  Δuplift", uplift)
    return results


def _print_rows(results, ref, extra_header: str, extra) -> None:
    """The table: the header with one more column, then each row with ``extra(row)``."""
    print(HEADER + extra_header)
    for r in results:
        print(_row(r, ref) + extra(r))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", choices=["mesh", "fast", "coupling", "exchange"])
    ap.add_argument("--speed", type=int, choices=[250, 300], default=300)
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    ap.add_argument("--out", help="keep the run folders here")
    ap.add_argument("--only", default="", help="only cases whose label contains this")
    ap.add_argument("--element-length", type=float,
                    help="coupling study: catenary element_length [m] (default: the scenario's)")
    a = ap.parse_args(argv)
    # build the FMUs once, before the parallel runs race to build them
    subprocess.run([sys.executable, "-c", "from ocsim.commands import _load; import sys; "
                    f"_load(__import__('pathlib').Path(r'{scenario(a.speed)}'))"],
                   check=True, cwd=str(REPO))
    with tempfile.TemporaryDirectory(prefix="ocsim_coupling_") as tmp:
        out_root = Path(a.out) if a.out else Path(tmp)
        out_root.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        if a.study == "mesh":
            mesh_study(a.speed, out_root, a.jobs, a.only)
        elif a.study == "fast":
            fast_study(a.speed, out_root, a.jobs, a.only)
        elif a.study == "exchange":
            exchange_study(a.speed, out_root, a.jobs, a.only)
        else:
            coupling_study(a.speed, out_root, a.jobs, a.only, a.element_length)
        print(f"\n(total {time.perf_counter() - t0:.0f} s wall, {a.jobs} runs at a time; wall/sim = "
              "run wall time per simulated second)")


if __name__ == "__main__":
    main()
