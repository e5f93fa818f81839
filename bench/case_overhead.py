"""Where each second of a study case goes, from the worker starting to the case's row landing.

    python bench/case_overhead.py [--out DIR] [--cases 3]
        [--study studies/deflection_angle.toml:quick] [--study studies/pantograph_alpha0.toml]

For each study (``PATH`` or ``PATH:quick`` for its ``[quick]`` variant; default the quick
deflection-angle study, wind only, and the pantograph-in-wind study at its full 3.9 s) the
client side is done untimed (FMUs built, cases written: ``plan_study``), then a fresh Python
process plays a study worker: it imports what a worker imports and runs the first ``--cases``
cases one after the other with :func:`ocsim.line.study.case_folder.run_case`, exactly
as a Dask worker does (without Dask's own scheduling, a few milliseconds a task). The first
case of the process pays what a worker pays once (the FMUs' Python modules, the compiled
kernel); the later ones show what every case pays.

Timers wrap the functions that do each part (orchestrator and FMU model functions, found by
name in the process: the FMUs' modules are imported from the worktree's ``fmus/*`` when they
are on ``PYTHONPATH``, else the wrap is skipped and its row reads "-"). Rows:

- worker start-up: interpreter start until this script's first line; imports: numpy, scipy,
  fmpy, h5py, the orchestrator; FMU modules: ``wind_fmu``, ``catenary_fmu``,
  ``pantograph_fmu`` and their model packages (a worker imports them at its first instance);
- per case: loading the scenario (TOML, model descriptions), FMU extraction, instantiation,
  parameters, initialisation (the initial exchange, holding the models' construction:
  wind-model fit, catenary form-finding, structure, dynamics set-up with the gravity
  equilibrium and the kernel, mean-wind equilibrium, pantograph), stepping (the manifest's
  ``stepping_wall_s``), end of the run (recorder closing, manifest, freeing the instances),
  summary, and the rest (case.json, folders: the case wall minus everything above).

The machine is shared: compare rows and cases of one run; the load average is printed.
"""
from __future__ import annotations

import time

_T_SCRIPT = time.time()   # first line: the worker's start-up ends here

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent

#: (label, module, attribute path): functions timed in the worker, in the order printed;
#: an indented label is a part of the row above it (nested time)
TIMED = [
    ("load scenario", "ocsim.line.scenario", "load_scenario"),
    ("  model descriptions", "ocsim.line.fmu_files", "describe_fmu"),
    ("slave objects (FMPySlave.__init__)", "ocsim.cosim.fmpy_slave", "FMPySlave.__init__"),
    ("  FMU extraction", "ocsim.cosim.fmpy_slave", "acquire_extraction"),
    ("recorder set-up", "ocsim.cosim.execution", "_observers"),
    ("manifest (written 2 times)", "ocsim.cosim.execution", "write_manifest"),
    ("results integrity", "ocsim.cosim.execution", "results_integrity"),
    ("instantiate", "ocsim.cosim.fmpy_slave", "FMPySlave.instantiate"),
    ("parameters (set, enter init)", None, None),
    ("initialisation (initial exchange)", "ocsim.cosim.algorithm.fixed_step",
     "FixedStepAlgorithm.initialize"),
    ("  wind: correlations R(0..p)", "ocsim_wind.field", "correlation_matrices"),
    ("  wind: AR fit", "ocsim_wind.field", "fit_ar"),
    ("  wind: field (total)", "ocsim_wind.field", "WindField.__init__"),
    ("  catenary: form-finding", "ocsim_catenary.catenary", "form_find"),
    ("  catenary: structure", "ocsim_catenary.catenary", "build_structure"),
    ("  catenary: dynamics (fast)", "ocsim_catenary.linear_dynamics", "LinearDynamics.__init__"),
    ("  catenary: dynamics (nonlinear)", "ocsim_catenary.integrator", "Dynamics.__init__"),
    ("  catenary: model (total)", "ocsim_catenary.catenary", "CatenaryModel.__init__"),
    ("  catenary: wind equilibrium", "ocsim_catenary.catenary",
     "CatenaryModel.start_in_wind_equilibrium"),
    ("  pantograph: model", "pantograph_fmu", "PantographSlave.create_model"),
    ("stepping", None, None),
    ("end of run (recorder, manifest, free)", "ocsim.cosim.execution", "Execution.close"),
    ("summary", "ocsim.line.run", "write_summary"),
    ("rest (case.json, folders, Python)", None, None),
]


def _wrap(acc: dict, label: str, module: str, attr: str) -> bool:
    mod = sys.modules.get(module)
    if mod is None:
        try:
            __import__(module)
            mod = sys.modules[module]
        except ImportError:
            return False
    owner, name = mod, attr
    if "." in attr:
        cls, name = attr.split(".")
        owner = getattr(mod, cls)
    orig = getattr(owner, name)

    def timed(*args, **kwargs):
        t = time.perf_counter()
        try:
            return orig(*args, **kwargs)
        finally:
            acc[label] = acc.get(label, 0.0) + time.perf_counter() - t

    setattr(owner, name, timed)
    return True


def worker(case_dirs: list[str]) -> None:
    """The worker process: time the imports, then each case (one JSON line on stdout)."""
    t0 = float(os.environ["OCSIM_BENCH_T0"])
    out: dict = {"startup_s": _T_SCRIPT - t0}
    t = time.perf_counter()
    import fmpy  # noqa: F401
    import h5py  # noqa: F401
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401

    from ocsim.cosim import execution  # noqa: F401
    from ocsim.line import run, scenario  # noqa: F401
    from ocsim.line.study.case_folder import run_case
    out["imports_s"] = time.perf_counter() - t
    # the FMUs' modules from this repository (the FMUs were built from it): pythonfmu then
    # finds them imported, as at a worker's second case
    for sub in ("common", "wind", "catenary", "pantograph"):
        if str(REPO / "fmus" / sub) not in sys.path:
            sys.path.append(str(REPO / "fmus" / sub))
    t = time.perf_counter()
    for m in ("wind_fmu", "catenary_fmu", "pantograph_fmu"):
        try:
            __import__(m)
        except ImportError:
            pass
    out["fmu_modules_s"] = time.perf_counter() - t
    out["fmu_modules"] = sorted(m for m in ("wind_fmu", "catenary_fmu", "pantograph_fmu")
                                if m in sys.modules)
    acc: dict = {}
    wrapped = {label for label, mod, attr in TIMED if mod and _wrap(acc, label, mod, attr)}
    # the parameter phases: Execution.initialize minus the algorithm's initial exchange
    _wrap(acc, "_execution_initialize", "ocsim.cosim.execution", "Execution.initialize")
    _wrap(acc, "_instantiate", "ocsim.cosim.fmpy_slave", "FMPySlave.instantiate")
    cases = []
    for d in case_dirs:
        acc.clear()
        info = run_case(d)
        man = json.loads((Path(d) / "manifest.json").read_text())
        c = dict(acc)
        c["parameters (set, enter init)"] = (acc.get("_execution_initialize", 0.0)
                                            - acc.get("_instantiate", 0.0)
                                            - acc.get("initialisation (initial exchange)", 0.0))
        c["stepping"] = man.get("stepping_wall_s") or 0.0
        top = [label for label, *_ in TIMED if not label.startswith(" ") and label in c]
        c["case wall"] = info["wall_time_s"]
        c["rest (case.json, folders, Python)"] = info["wall_time_s"] - sum(
            c[label] for label in top if label != "rest (case.json, folders, Python)")
        c["status"] = info["status"]
        c["id"] = Path(d).name
        c["sim_time_s"] = man.get("sim_time_s")
        cases.append(c)
    out["cases"] = cases
    out["wrapped"] = sorted(wrapped)
    print("OCSIM_BENCH " + json.dumps(out), flush=True)


def run_study(spec: str, root: Path, n_cases: int) -> dict:
    from ocsim.line.build import build_fmu
    from ocsim.line.study.case_folder import prepare_case
    from ocsim.line.study.execute import plan_study
    from ocsim.line.study.spec import load_study

    path, _, variant = spec.partition(":")
    study = load_study(REPO / path if not Path(path).is_absolute() else Path(path),
                       quick=variant == "quick")
    out = root / (Path(path).stem + ("-quick" if variant == "quick" else ""))
    plan = plan_study(study, out, builder=build_fmu)      # FMUs built here, untimed
    chosen = plan.cases[:n_cases]
    for pc in chosen:
        prepare_case(pc.dir, pc.text, pc.case, pc.digest)
    env = {**os.environ, "OCSIM_BENCH_T0": repr(time.time())}
    proc = subprocess.run([sys.executable, __file__, "--worker", *[str(pc.dir.resolve())
                                                                   for pc in chosen]],
                          env=env, capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("OCSIM_BENCH ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"worker failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1][len("OCSIM_BENCH "):])


def _fmt(v) -> str:
    return "-" if v is None else f"{v:8.3f}"


def print_table(spec: str, res: dict) -> None:
    cases = res["cases"]
    print(f"\n## {spec}: one worker process, {len(cases)} cases in turn")
    print(f"worker start-up {res['startup_s']:.3f} s, imports {res['imports_s']:.3f} s, "
          f"FMU modules {res['fmu_modules_s']:.3f} s (once per worker)")
    head = f"{'part [s]':40s}" + "".join(f" {c['id'][:22]:>22s}" for c in cases)
    print(head)
    print("-" * len(head))
    for label, *_ in TIMED:
        vals = [c.get(label) for c in cases]
        if all(v is None for v in vals):
            continue
        print(f"{label:40s}" + "".join(f" {_fmt(v):>22s}" for v in vals))
    print(f"{'case wall':40s}" + "".join(f" {_fmt(c['case wall']):>22s}" for c in cases))
    share = [(c["case wall"] - c["stepping"]) / c["case wall"] for c in cases]
    print(f"{'overhead share (wall - stepping)/wall':40s}"
          + "".join(f" {100 * s:21.1f}%" for s in share))
    print(f"{'status':40s}" + "".join(f" {c['status']:>22s}" for c in cases))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", action="append", default=None,
                    help="study file, PATH or PATH:quick (repeatable)")
    ap.add_argument("--cases", type=int, default=3, help="cases per study run in turn")
    ap.add_argument("--out", default=None, help="folder of the runs (default: temporary)")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker)
        return 0
    sys.path.insert(0, str(REPO))
    studies = args.study or ["studies/deflection_angle.toml:quick",
                             "studies/pantograph_alpha0.toml"]
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ocsim_bench_case_"))
    root.mkdir(parents=True, exist_ok=True)
    results = {}
    for spec in studies:
        results[spec] = run_study(spec, root, args.cases)
        print_table(spec, results[spec])
    print(f"\nload average at the end {os.getloadavg()[0]:.1f} / {os.getloadavg()[1]:.1f} / "
          f"{os.getloadavg()[2]:.1f} (1/5/15 min) on {os.cpu_count()} cores; folder {root}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
