"""The catenary's response to AR(p) and spectral wind over a seed ensemble, with paired differences.

    python bench/wind_methods.py [--scenario wind_only|wind_pantograph_300] [--seeds 1 ... 8]
                                 [--variants ar4 ar32 spectral] [--jobs 2] [--root TREE]
                                 [--out out/wind_methods] [--stop 80]

Runs ``scenarios/<scenario>.toml`` once per seed and variant through ``ocsim run`` (``python -m
ocsim.cli`` of the code tree ``--root``, default this checkout; another tree, e.g. an old
commit's worktree of before the installed names were ``ocsim``, is run as ``python -m
orchestrator.cli`` with ``PYTHONPATH`` set to that tree only, and its FMUs are built from its
own sources into its own ``build/``; a tree of after it needs its own environment) and prints, per variant, the ensemble mean and the
standard error across seeds, then the differences of every variant from the first one paired by
seed (mean ± standard error of the per-seed differences: the seeds are common random numbers
only in the sense that each variant draws its own realisation from the same seed, so pairing
removes no wind variance between methods, but it does between code versions of one method).

- ``wind_only``: statistics of span 5's mid-span (``midspan_cw_dy[5]``, ``midspan_cw_dz[5]``)
  after ``--skip`` s (the catenary starts from the still-air equilibrium): mean, σ, 1st/99th
  percentiles [mm]; eq. 16 b_p, b_v [m s] over the whole run.
- ``wind_pantograph_300``: the EN 50317 statistics of the 0–20 Hz contact force over spans 5–6
  (``summary.json``): mean, σ, statistical max/min [N].

Variants: ``ar<p>`` (method "ar", ar_order p), ``spectral``; ``--set KEY=VALUE`` adds an override
to every run (e.g. a wind parameter), ``--tag`` names the runs' folders apart. ``--baseline DIR``
also prints, per variant, the differences from the same variant and seed in another output
folder (e.g. the runs of an older commit: paired by seed). Prints figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ocsim.cosim.results import read_results, results_file

ROOT = Path(__file__).resolve().parents[1]

KEYS = {
    "wind_only": ["lat_mean", "lat_std", "lat_p01", "lat_p99", "vert_mean", "vert_std",
                  "vert_p01", "vert_p99", "b_p", "b_v", "wall"],
    "wind_pantograph_300": ["F_mean", "F_std", "F_stat_max", "F_stat_min", "wall"],
}


def _overrides(variant: str) -> list[str]:
    if variant == "spectral":
        return ["--set", 'instances.wind.parameters.method="spectral"']
    if variant.startswith("ar"):
        return ["--set", 'instances.wind.parameters.method="ar"',
                "--set", f"instances.wind.parameters.ar_order={int(variant[2:])}"]
    raise SystemExit(f"unknown variant {variant!r}: use ar<p> or spectral")


def run(root: Path, scenario: str, variant: str, seed: int, stop, sets, out: Path) -> Path:
    d = out / f"{variant}_seed{seed}"
    if not (d / "summary.json").exists():
        old_tree = root.resolve() != ROOT and not (root / "orchestrator" / "api.py").exists()
        cli = "orchestrator.cli" if old_tree else "ocsim.cli"    # the old tree's module name
        cmd = [sys.executable, "-m", cli, "run",
               str(root / f"scenarios/{scenario}.toml"), "--out", str(d),
               "--set", f"simulation.seed={seed}", *_overrides(variant)]
        if stop is not None:
            cmd += ["--set", f"simulation.stop_time={stop}"]
        for s in sets:
            cmd += ["--set", s]
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
        if root.resolve() != ROOT:
            env["PYTHONPATH"] = os.pathsep.join(
                str(root / p) for p in ("", "fmus/wind", "fmus/catenary", "fmus/pantograph"))
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, cwd=root, env=env)
        if proc.returncode != 0:
            return None        # a failed run (its manifest says why): left out, and said so
    return d


def statistics(scenario: str, d: Path, skip: float) -> dict:
    summary = json.loads((d / "summary.json").read_text())
    out = {"wall": summary["wall_time_s"]}
    if scenario == "wind_pantograph_300":
        (stats,) = summary["pantographs"].values()
        for k in ("mean", "std", "stat_max", "stat_min"):
            out[f"F_{k}"] = stats[k]
        return out
    r = read_results(results_file(d))
    keep = r.time >= skip
    for key, name in (("lat", "catenary.midspan_cw_dy[5]"), ("vert", "catenary.midspan_cw_dz[5]")):
        x = 1e3 * np.asarray(r[name])[keep]
        out[f"{key}_mean"] = x.mean()
        out[f"{key}_std"] = x.std()
        out[f"{key}_p01"] = np.percentile(x, 1)
        out[f"{key}_p99"] = np.percentile(x, 99)
    s = summary["displacement_indices"]
    out["b_p"], out["b_v"] = s["b_p"], s["b_v"]
    return out


def _mean_se(x) -> tuple[float, float]:
    x = np.asarray(x, float)
    return x.mean(), (x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", choices=sorted(KEYS), default="wind_only")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7, 8])
    ap.add_argument("--variants", nargs="+", default=["ar4", "ar32", "spectral"])
    ap.add_argument("--stop", type=float, default=None, help="stop time [s] (scenario's if not given)")
    ap.add_argument("--skip", type=float, default=10.0)
    ap.add_argument("--root", type=Path, default=ROOT, help="code tree to run (default: this one)")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="extra override")
    ap.add_argument("--tag", default="", help="suffix of the output folder")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (separate processes)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--baseline", type=Path, default=None,
                    help="output folder of runs to pair with (same variant and seed, complete)")
    a = ap.parse_args(argv)
    out = a.out or ROOT / "out" / f"wind_methods_{a.scenario}{a.tag}"
    jobs = [(v, s) for v in a.variants for s in a.seeds]
    with ThreadPoolExecutor(a.jobs) as pool:
        dirs = list(pool.map(lambda vs: run(a.root, a.scenario, vs[0], vs[1], a.stop, a.sets, out),
                             jobs))
    failed = [(v, s) for (v, s), d in zip(jobs, dirs) if d is None]
    for v, s in failed:
        error = json.loads((out / f"{v}_seed{s}" / "manifest.json").read_text()).get("error")
        print(f"FAILED: {v} seed {s}: {error}")
    # seeds where every variant completed: the ensembles stay paired
    seeds = [s for s in a.seeds if not any(fs == s for _, fs in failed)]
    if failed:
        print(f"statistics over the seeds where every variant completed: {seeds}")
    table = {v: [] for v in a.variants}
    for (v, s), d in zip(jobs, dirs):
        if s in seeds:
            table[v].append(statistics(a.scenario, d, a.skip))
    print(f"{a.scenario}.toml ({a.root}), seeds {seeds}, overrides {a.sets}; ensemble mean ± "
          "standard error across seeds; displacements [mm], b [m s], forces [N], wall [s]")
    ref = a.variants[0]
    heads = a.variants + [f"{v} − {ref}" for v in a.variants[1:]]
    print(f"{'quantity':>10} " + " ".join(f"{h:>20}" for h in heads))
    for k in KEYS[a.scenario]:
        cells = ["%8.2f ± %6.2f" % _mean_se([row[k] for row in table[v]]) for v in a.variants]
        cells += ["%+8.2f ± %6.2f" % _mean_se([r1[k] - r0[k] for r0, r1 in zip(table[ref], table[v])])
                  for v in a.variants[1:]]
        print(f"{k:>10} " + " ".join(f"{c:>20}" for c in cells))
    if a.baseline is not None:
        print(f"\npaired by seed: this − {a.baseline} (mean ± standard error of the differences)")
        print(f"{'quantity':>10} " + " ".join(f"{v:>20}" for v in a.variants))
        base = {v: [statistics(a.scenario, a.baseline / f"{v}_seed{s}", a.skip) for s in seeds]
                for v in a.variants}
        for k in KEYS[a.scenario]:
            cells = ["%+9.4f ± %7.4f" % _mean_se([r1[k] - r0[k] for r0, r1 in zip(base[v], table[v])])
                     for v in a.variants]
            print(f"{k:>10} " + " ".join(f"{c:>20}" for c in cells))


if __name__ == "__main__":
    main()
