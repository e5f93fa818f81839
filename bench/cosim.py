"""Co-simulation cost of the issue-10 cases, today's catenary path against the fast one, and
the FMI overhead. Prints its figures; not a timed test.

    python bench/cosim.py [--cases en300,seed61,wind] [--stop-time S] [--repeat 1] [--no-pure]
                           [--converged-reference]

For each case of issue 10's table, in one run (so that both see the same machine load):

- today's path: the reference (``solver = "nonlinear"``) with the scenario's mesh and step as
  shipped before issue 10 (:data:`TODAY`; the EN 50318 scenarios now ship the fast path);
- the fast path: the same scenario with the overrides of :data:`FAST` (``solver = "fast"``,
  its mesh and step, chosen by the convergence tables of orchestrator/README.md §8), with its
  compiled step (``kernel = "compiled"``, numba, the default) as "fast" and with its numpy
  step (``kernel = "numpy"``) as "fast numpy"; "fast" and "fast numpy" end a step after one
  solve when the pseudo-force allows (``pseudo_force = "predictor"``, the guarded predictor
  of fmus/catenary/README.md §6.5), "fast iterate" is "fast" with the pseudo-force iterated
  in every step (``pseudo_force = "iterate"``, about two solves a step);
- both through the three FMUs (``ocsim run`` in a subprocess, which never imports the source
  tree's model packages, FMI-NOTES 1); wall time from the run's manifest (instantiation, the
  catenary's build, stepping and recording; not the post-processing);
- prints wall time per simulated second of each, the ratios today / fast (the speed-up),
  fast numpy / fast (what the compiled kernel gives), fast iterate / fast (what the guarded
  predictor gives) and, for the EN cases, "fast 0.5 ms exchange" / fast (what exchanging every
  1 ms instead of at every internal step gives, docs/journal/2026-12-15-exchange-step.md), the real-time factor, the largest
  contact-force difference between the two kernels (round-off), and the accuracy of the fast
  path against today's: contact-force σ, real
  max, real min, uplift and mean (EN 50318 statistics over spans 5–6) with the issue's
  tolerances, the EN 50318:2002 ranges of both; for the wind-only case the mean and standard
  deviation of the mid-span displacements of span 5 and the seed's eq. 16 indices.

FMI overhead (EN cases, unless ``--no-pure``): the same pure models coupled directly in one
process (no FMI, the master's Gauss–Seidel order) for every variant, interleaved with the FMU
runs; FMU / pure wall time, and a check that both give the same contact force (same models,
same coupling: round-off). On a shared machine the load can change by 2× within minutes:
compare figures of one repeat, or use ``--repeat 3`` with a short ``--stop-time``.
A ``--stop-time`` shorter than the scenario's leaves the evaluated spans unreached: the speed
figures hold, the accuracy figures are then not computed. Best of ``--repeat`` runs each.

``--converged-reference``: today's seed61 reference (0.25 m / 0.5 ms) is not converged on the
seed catenary (σ −2.2 %, real min +4.2 % against 0.125 m / 0.25 ms,
docs/journal/2026-12-15-seed61-fast-path.md), so the fast path's accuracy lines against it
print "MISSED" by that reference's own mesh error. With this option the case is also run once
(not repeated, not in the speed rows) as the reference at its converged mesh and step
(:data:`CONVERGED`: seed61 0.125 m / 0.25 ms, the override set of the seed §6.1 check), and the
accuracy lines are printed against it, for the fast path and for today's path (the latter is
that reference's own discretisation error). Each accuracy table names the reference it is
against. Cost: one more run, about six times the fast run's (docs/performance.md). The EN 50318
cases have no converged reference (their reference, today's 0.125 m / 0.25 ms, is the finest
step of the mesh study, docs/journal/2026-12-14-mesh-convergence.md; a converged one, 0.0625 m
/ 0.25 ms, was not run), and the wind-only case's is today's 1 m: for these the option changes
nothing and their accuracy lines say so.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

#: the cases of issue 10: scenario file, what the accuracy is judged on
CASES = {
    "en300": ("en50318_2002_300.toml", "contact"),
    "en250": ("en50318_2002_250.toml", "contact"),
    "seed61": ("wind_pantograph_300.toml", "contact"),
    "wind": ("wind_only.toml", "midspan"),
}
#: the fast path's overrides per case (mesh and step from the convergence tables of
#: orchestrator/README.md §8; the EN 50318 cases exchange every 1 ms, two internal steps of
#: 0.5 ms, docs/journal/2026-12-15-exchange-step.md; the wind cases at every internal step)
FAST = {
    "en300": {"instances.catenary.parameters.solver": "fast",
              "instances.catenary.parameters.element_length": 0.25,
              "instances.catenary.parameters.time_step": 0.0005,
              "instances.catenary.parameters.pseudo_force": "predictor",
              "instances.pantograph1.parameters.time_step": 0.0005,
              "simulation.step_size": 0.001},
    # seed61: 0.25 m / 0.5 ms, the scenario's setting since issue 10's seed §6.1 check (held against
    # the reference at its converged 0.125 m / 0.25 ms on seeds 1-4; docs/journal/2026-12-15-seed61-fast-path.md)
    "seed61": {"instances.catenary.parameters.solver": "fast",
               "instances.catenary.parameters.element_length": 0.25,
               "instances.catenary.parameters.time_step": 0.0005,
               "instances.catenary.parameters.pseudo_force": "predictor",
               "instances.catenary.parameters.aero_velocity": "linear"},
    "wind": {"instances.catenary.parameters.solver": "fast",
             "instances.catenary.parameters.element_length": 5.0,
             "instances.catenary.parameters.pseudo_force": "predictor"},
}
FAST["en250"] = FAST["en300"]
#: the fast path with its numpy step instead of the compiled kernel
FAST_NUMPY = {case: {**over, "instances.catenary.parameters.kernel": "numpy"}
              for case, over in FAST.items()}
#: the fast path with its pseudo-force iterated in every step (``pseudo_force = "iterate"``, as
#: shipped before the guarded predictor, fmus/catenary/README.md §6.5): about 2 solves a step
FAST_ITERATE = {case: {**over, "instances.catenary.parameters.pseudo_force": "iterate"}
                for case, over in FAST.items()}
#: the EN 50318 fast path exchanging at every internal step (0.5 ms), as shipped before stop 18
#: (docs/journal/2026-12-15-exchange-step.md): what the 1 ms exchange gives, measured in the same run
FAST_EXCHANGE_05 = {case: {**FAST[case], "simulation.step_size": 0.0005}
                    for case in ("en300", "en250")}
#: today's path (the reference) per case: the scenario as shipped before issue 10. The EN 50318
#: scenarios now ship the fast path, so their reference settings are written out here
_EN_TODAY = {"instances.catenary.parameters.solver": "nonlinear",
             "instances.catenary.parameters.element_length": 0.125,
             "instances.catenary.parameters.time_step": 0.00025,
             "instances.pantograph1.parameters.time_step": 0.00025,
             "simulation.step_size": 0.00025}
#: (the wind scenarios ship the fast path too since issue 10: the reference written out likewise; the
#: seed61 reference at 0.25 m / 0.5 ms is not converged -- its converged mesh is 0.125 m /
#: 0.25 ms, docs/journal/2026-12-15-seed61-fast-path.md -- but it is the path shipped before issue 10)
TODAY = {"en300": _EN_TODAY, "en250": _EN_TODAY,
         "seed61": {"instances.catenary.parameters.solver": "nonlinear",
                    "instances.catenary.parameters.element_length": 0.25,
                    "instances.catenary.parameters.time_step": 0.0005},
         "wind": {"instances.catenary.parameters.solver": "nonlinear",
                  "instances.catenary.parameters.element_length": 1.0}}
#: the reference at its converged mesh and step, for ``--converged-reference`` (the override
#: set of the seed §6.1 check, docs/journal/2026-12-15-seed61-fast-path.md: 0.0625 m / 0.125 ms moves the seed61 answer at
#: 0.125 m / 0.25 ms by <= 0.31 %); the wind FMU keeps its 5 ms step (step_multiple 20). Only
#: cases listed here have one: none is defined for the EN 50318 cases or wind only
CONVERGED = {
    "seed61": {"instances.catenary.parameters.solver": "nonlinear",
               "instances.catenary.parameters.element_length": 0.125,
               "instances.catenary.parameters.time_step": 0.00025,
               "instances.pantograph1.parameters.time_step": 0.00025,
               "simulation.step_size": 0.00025,
               "simulation.output_interval": 0.00025,
               "instances.wind.step_multiple": 20},
}
#: how the accuracy lines name each reference
TODAY_LABEL = {"en300": "today's reference, nonlinear 0.125 m / 0.25 ms (no converged one in "
                        "the mesh study)",
               "seed61": "today's reference, nonlinear 0.25 m / 0.5 ms (NOT converged on the "
                         "seed catenary)",
               "wind": "today's reference, nonlinear 1 m / 5 ms (no converged one defined)"}
TODAY_LABEL["en250"] = TODAY_LABEL["en300"]
CONVERGED_LABEL = {"seed61": "the converged reference, nonlinear 0.125 m / 0.25 ms (the seed "
                             "§6.1 check)"}
#: issue 10's tolerances of the fast path against today's, relative
TOLERANCE = {"std": 0.015, "max": 0.02, "min": 0.03, "uplift_max_mm": 0.02}
MIDSPAN_TOLERANCE = 0.02


def scenario_path(name: str) -> Path:
    return REPO / "scenarios" / name


def _toml(value) -> str:
    """A ``--set`` value in TOML: strings quoted, booleans lower case, numbers as repr."""
    return json.dumps(value) if isinstance(value, (str, bool)) else repr(value)


def fmu_run(case: str, overrides: dict, out: Path) -> dict:
    """One ``ocsim run`` of the case's scenario with ``overrides``; wall time, statistics."""
    cmd = [sys.executable, "-m", "ocsim.cli", "run", str(scenario_path(CASES[case][0])),
           "--quiet", "--out", str(out)]
    for k, v in overrides.items():
        cmd += ["--set", f"{k}={_toml(v)}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=str(REPO))
    if proc.returncode != 0:
        raise SystemExit(f"FMU run of {case} failed:\n{proc.stderr[-3000:]}")
    manifest = json.loads((out / "manifest.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    from ocsim.cosim.results import read_results

    res = read_results(out / "results.h5")
    r = {"wall": manifest["wall_time_s"], "sim": manifest["sim_time_s"], "summary": summary,
         "stepping": manifest.get("stepping_wall_s")}
    if "pantograph1.contact_force" in res.signals:
        r["force"] = np.asarray(res["pantograph1.contact_force"])
    if "catenary.midspan_cw_dy[5]" in res.signals:
        r["midspan"] = {"dy": np.asarray(res["catenary.midspan_cw_dy[5]"]),
                        "dz": np.asarray(res["catenary.midspan_cw_dz[5]"])}
    return r


def _scenario_doc(case: str, overrides: dict) -> dict:
    from ocsim.cosim.system import apply_overrides

    doc = tomllib.loads(scenario_path(CASES[case][0]).read_text())
    return apply_overrides(doc, overrides)


def pure_run(case: str, overrides: dict, stop_time: float) -> dict:
    """The EN 50318 case with the pure models coupled in one process as the master does (the
    catenary steps with the force and position at t_k; the pantograph then steps with the
    wire height and velocity at that position at t_{k+1}); the same contact force series."""
    from ocsim_catenary import CatenaryModel, build_for, get_parameter_set
    from ocsim_pantograph import Pantograph, PantographParams

    doc = _scenario_doc(case, overrides)
    h = doc["simulation"]["step_size"]
    cp = dict(doc["instances"]["catenary"]["parameters"])
    cp.update({k: v for k, v in doc.get("line", {}).items()})
    if "dropper_x[*]" in cp:
        cp["dropper_x"] = tuple(cp.pop("dropper_x[*]"))
    pp = doc["instances"]["pantograph1"]["parameters"]
    counts = dict(doc["fmus"]["catenary"]["counts"])
    n = int(round(stop_time / h))
    t0 = time.perf_counter()
    params = get_parameter_set(cp.pop("param_set", "seed-2018")).with_values(**cp)
    cat = CatenaryModel(params, build_for(params, **{k: v for k, v in counts.items()
                                                     if k != "droppers_per_span"}))
    pan = Pantograph(PantographParams(**pp))
    x = np.array([pp["x0"]])
    pan.initialize(float(cat.contact_z(x)[0]), float(cat.contact_vz(x)[0]))
    o = pan.outputs()
    F = np.empty(n + 1)
    F[0] = o["contact_force"]
    t_step = time.perf_counter()
    for k in range(n):
        cat.step(h, np.array([o["contact_force"]]), np.array([o["x"]]))
        z, vz, _ = cat.contact_outputs()
        pan.step(h, float(z[0]), float(vz[0]))
        o = pan.outputs()
        F[k + 1] = o["contact_force"]
        cat.support_uplift()
        cat.slack_droppers()
    end = time.perf_counter()
    return {"wall": end - t0, "sim": n * h, "force": F, "stepping": end - t_step}


def _best(runs):
    return min(runs, key=lambda r: r["wall"])


def _stats(r):
    return r["summary"].get("pantographs", {}).get("pantograph1", {})


def _speed_line(name, r):
    line = (f"  {name:10s}: {r['wall']:8.1f} s wall for {r['sim']:.3g} s simulated = "
            f"{r['wall'] / r['sim']:7.3f} s wall per simulated s (real-time factor "
            f"{r['sim'] / r['wall']:.3f})")
    if r.get("stepping"):
        line += (f"; stepping alone {r['stepping'] / r['sim']:7.3f} s per simulated s "
                 f"(initialisation {r['wall'] - r['stepping']:.1f} s)")
    return line


def reference_for(case: str, converged: bool) -> tuple[dict | None, str]:
    """The overrides of the extra reference run the accuracy is judged against (``None``: no
    extra run, today's run is the reference) and the label naming that reference."""
    if converged and case in CONVERGED:
        return CONVERGED[case], CONVERGED_LABEL[case]
    return None, TODAY_LABEL[case]


def report_contact(case, today, fast, against="today's reference", names=("today", "fast")):
    st, sf = _stats(today), _stats(fast)
    print(f"  accuracy of {names[1]} against {against}:")
    if "std" not in st or "std" not in sf:
        print("  accuracy: statistics not available (run too short for spans 5-6)")
        return
    print(f"  {'quantity':22s} {names[0]:>9.9s} {names[1]:>9.9s} {'diff':>8s}  tolerance")
    for key, label in (("mean", "mean Fm (N)"), ("std", "sigma (N)"), ("max", "real max (N)"),
                       ("min", "real min (N)"), ("uplift_max_mm", "uplift (mm)"),
                       ("stat_max", "Fm+3sigma (N)"), ("stat_min", "Fm-3sigma (N)")):
        d = sf[key] / st[key] - 1.0
        tol = TOLERANCE.get(key)
        verdict = "" if tol is None else (f"{tol:.1%} {'held' if abs(d) <= tol else 'MISSED'}")
        print(f"  {label:22s} {st[key]:9.2f} {sf[key]:9.2f} {d:+8.2%}  {verdict}")
    if case in ("en300", "en250"):
        from ocsim.line.en50318 import check_en50318

        speed = 300 if case == "en300" else 250
        for name, s in zip(names, (st, sf)):
            rows = check_en50318(s, speed)
            out = [f"{r['quantity']} {r['value']:.2f} not in [{r['low']}, {r['high']}]"
                   for r in rows if not r["inside"]]
            print(f"  EN 50318:2002 ranges at {speed} km/h, {name}: "
                  f"{'all held' if not out else 'missed: ' + '; '.join(out)}")


def report_midspan(today, fast, against="today's reference", name="fast"):
    print(f"  accuracy of {name} against {against}:")
    print(f"  {'mid-span of span 5':22s} {'today':>10s} {name:>10.10s} {'diff':>8s}  tolerance")
    for comp in ("dy", "dz"):
        for fn, lab in ((np.mean, "mean"), (np.std, "std")):
            a, b = fn(today["midspan"][comp]), fn(fast["midspan"][comp])
            d = b / a - 1.0
            ok = "held" if abs(d) <= MIDSPAN_TOLERANCE else "MISSED"
            print(f"  {comp + ' ' + lab + ' (mm)':22s} {1e3 * a:10.3f} {1e3 * b:10.3f} {d:+8.2%}  "
                  f"{MIDSPAN_TOLERANCE:.0%} {ok}")
    it, if_ = today["summary"].get("displacement_indices"), fast["summary"].get("displacement_indices")
    if it and if_:
        for k in ("b_p", "b_v", "b_g"):
            d = if_[k] / it[k] - 1.0
            ok = "held" if abs(d) <= MIDSPAN_TOLERANCE else "MISSED"
            print(f"  {'eq. 16 ' + k + ' (m s)':22s} {it[k]:10.4f} {if_[k]:10.4f} {d:+8.2%}  "
                  f"{MIDSPAN_TOLERANCE:.0%} {ok}")


def parse_args(argv=None):
    """The options, and the list of cases checked against :data:`CASES` (``a.cases_list``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="en300,seed61,wind",
                    help=f"comma-separated, of {', '.join(CASES)}")
    ap.add_argument("--stop-time", type=float, help="[s] default: each scenario's stop time")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-pure", action="store_true", help="skip the FMI-overhead runs")
    ap.add_argument("--converged-reference", action="store_true",
                    help="judge the accuracy against the reference at its converged mesh and "
                         "step (seed61: nonlinear 0.125 m / 0.25 ms), run once more "
                         "per case, not in the speed rows; costs ~6x the fast run. The EN "
                         "50318 and wind-only cases have none defined: unchanged")
    a = ap.parse_args(argv)
    a.cases_list = [c.strip() for c in a.cases.split(",") if c.strip()]
    for c in a.cases_list:
        if c not in CASES:
            ap.error(f"unknown case {c!r}; one of {', '.join(CASES)}")
    return a


def main(argv=None):
    a = parse_args(argv)
    cases = a.cases_list
    with open("/proc/loadavg") as fh:
        print(f"load average at start: {fh.read().split()[0]} (2 cores; other sessions may run)")
    with tempfile.TemporaryDirectory(prefix="ocsim_cosim_") as tmp:
        for case in cases:
            doc = tomllib.loads(scenario_path(CASES[case][0]).read_text())
            stop = a.stop_time or doc["simulation"]["stop_time"]
            base = {"simulation.stop_time": stop, **TODAY[case]}
            fast_over = {"simulation.stop_time": stop, **FAST[case]}
            print(f"\n== {case}: {doc.get('title', CASES[case][0])}, {stop:g} s simulated")
            print(f"  fast path overrides: " + ", ".join(
                f"{k.split('.')[-1]}={v}" for k, v in FAST[case].items()))
            # build the FMUs first (not timed)
            subprocess.run([sys.executable, "-c", "from ocsim.commands import _load; import "
                            f"pathlib; _load(pathlib.Path(r'{scenario_path(CASES[case][0])}'))"],
                           check=True, cwd=str(REPO), capture_output=True)
            pure = case in ("en300", "en250") and not a.no_pure
            variants = {"today": base, "fast numpy": {"simulation.stop_time": stop,
                                                      **FAST_NUMPY[case]},
                        "fast iterate": {"simulation.stop_time": stop, **FAST_ITERATE[case]},
                        "fast": fast_over}
            if case in FAST_EXCHANGE_05:
                variants["fast 0.5 ms exchange"] = {"simulation.stop_time": stop,
                                                    **FAST_EXCHANGE_05[case]}
            runs = {f"{kind}{name}": [] for name in variants for kind in ("", "pure ")}
            for i in range(a.repeat):      # interleaved: all see about the same load
                for name, over in variants.items():
                    runs[name].append(fmu_run(case, over, Path(tmp) / f"{case}_{name[-5:]}{i}"))
                    if pure:
                        runs[f"pure {name}"].append(pure_run(case, over, stop))
            best = {name: _best(runs[name]) for name in variants}
            for name in variants:
                print(_speed_line(name, best[name]))
            per = {name: r["wall"] / r["sim"] for name, r in best.items()}
            print(f"  speed-up today / fast = {per['today'] / per['fast']:.2f}; today / fast "
                  f"numpy = {per['today'] / per['fast numpy']:.2f}; compiled kernel: fast numpy "
                  f"/ fast = {per['fast numpy'] / per['fast']:.2f}; guarded predictor: fast "
                  f"iterate / fast = {per['fast iterate'] / per['fast']:.2f}")
            if "fast 0.5 ms exchange" in per:
                print(f"  1 ms exchange: fast 0.5 ms exchange / fast = "
                      f"{per['fast 0.5 ms exchange'] / per['fast']:.2f} (wall), "
                      f"{best['fast 0.5 ms exchange']['stepping'] / best['fast']['stepping']:.2f}"
                      f" (stepping alone)")
            today, fast = best["today"], best["fast"]
            if "force" in fast:
                print(f"  kernels agree: max |F(fast) - F(fast numpy)| = "
                      f"{np.max(np.abs(fast['force'] - best['fast numpy']['force'])):.3g} N")
                sf, sn = _stats(fast), _stats(best["fast numpy"])
                keys = [k for k in ("mean", "std", "max", "min", "uplift_max_mm") if k in sf]
                if keys:
                    print("  EN 50318 statistics, compiled / numpy kernel - 1: " + ", ".join(
                        f"{k} {sf[k] / sn[k] - 1.0:+.1e}" for k in keys))
            elif "midspan" in fast:
                d = max(np.max(np.abs(fast["midspan"][c] - best["fast numpy"]["midspan"][c]))
                        for c in ("dy", "dz"))
                print(f"  kernels agree: max mid-span |fast - fast numpy| = {d:.3g} m")
            ref_over, against = reference_for(case, a.converged_reference)
            if a.converged_reference and ref_over is None:
                print(f"  --converged-reference: none defined for {case}; the accuracy is "
                      f"against today's run")
            if ref_over is not None:     # once: its cost is for accuracy, not a speed row
                ref = fmu_run(case, {"simulation.stop_time": stop, **ref_over},
                              Path(tmp) / f"{case}_converged")
                print(_speed_line("converged", ref) + " (once, not in the speed-up)")
            if CASES[case][1] == "contact":
                if ref_over is None:
                    report_contact(case, today, fast, against)
                    report_contact(case, today, best["fast iterate"], against,
                                   names=("today", "fast iterate"))
                else:
                    report_contact(case, ref, fast, against, names=("reference", "fast"))
                    report_contact(case, ref, best["fast iterate"], against,
                                   names=("reference", "fast iterate"))
                    report_contact(case, ref, today, against + " (today's own mesh error)",
                                   names=("reference", "today"))
            else:
                report_midspan(today, fast, against)
                report_midspan(today, best["fast iterate"], against, name="fast iterate")
            if pure:
                for name in variants:
                    f, p = best[name], _best(runs[f"pure {name}"])
                    step = ""
                    if f.get("stepping"):
                        step = (f", stepping alone {f['stepping'] / p['stepping']:.3f} (pure "
                                f"{p['stepping'] / p['sim']:.3f} s per simulated s)")
                    print(f"  pure models, {name}: {p['wall'] / p['sim']:.3f} s wall per "
                          f"simulated s; FMI overhead FMU / pure = {f['wall'] / p['wall']:.3f}"
                          f"{step} (target <= 1.10); same contact force: max |FMU - pure| = "
                          f"{np.max(np.abs(f['force'] - p['force'])):.3g} N")


if __name__ == "__main__":
    main()
