"""Where the fast path's step goes, numpy step against compiled kernel (pure model, no FMI):
prints its figures, is not a timed test.

    python bench/catenary_kernel.py [--steps 300] [--calls 300] [--wind-only]
    python bench/catenary_kernel.py --against TREE [--chunk 250] [--turns 8] [--seed61]
                                    [--wind-every N]
    python bench/catenary_kernel.py --in-step [--steps 1000] [--seed61] [--wind-every N]

EN 50318:2002 catenary of the 300 km/h scenario at the fast path's setting (0.25 m, 0.5 ms,
14 406 DOF), a contact force 120 ± 40 N moving at 300 km/h. Prints

- the numpy step's profile (cProfile over ``--steps`` steps, the top entries by own time);
- this process's CPU time per call of each compiled part (banded solve, against LAPACK's
  ``dpbtrs`` on the same factor; pseudo-force; matrix-free M x and K0 x), of the whole
  compiled step and of ``CatenaryModel.step`` with each kernel (interleaved): CPU time, not
  wall, so that other processes on the machine move the figures less (cache sharing still
  does).

``--against TREE``: instead, this checkout's compiled ``CatenaryModel.step`` against another
checkout's (e.g. a checkout of the commit before a change), each in its own process (a worker: the
same script with ``--worker TREE``), the two stepping the same input in turns of ``--chunk``
steps (interleaved, so that the machine's load moves both alike); CPU time per step of the
whole ``CatenaryModel.step`` and of the kernel call inside it, and the last contact height of
each (same trajectory to round-off). With ``--seed61``: the seed §6.1 scenario's catenary
(``scenarios/wind_pantograph_300.toml``: 0.25 m, 0.5 ms, 12 006 DOF, 4 000 wind elements) in a
wind of ≈ 20 m/s varying along the line and in time, started in its static equilibrium; each
worker also times its ``kernels.aero_force`` alone (``--calls`` calls per turn, at the velocity
and wind of its last step: the first iterate's arguments). ``--wind-every N``: the wind
changes every N steps only (the same values in a new array in between, as the master sets a
decimated wind field's held values: the shipped scenario's ``step_multiple`` is 10).

``--in-step``: instead, where the compiled step's time goes *inside* the step, in the running
simulation (the parts measured alone run with their data in the cache, which the whole step's
working set does not leave them): a copy of the kernels' ``step.py`` (``fast_step`` and its
fixed point) with a CPU clock read (numba ``objmode``, ~1 µs each) between its parts, over
``--steps`` steps.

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
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300, help="steps per model and turn")
    ap.add_argument("--calls", type=int, default=300, help="calls per compiled part")
    ap.add_argument("--wind-only", action="store_true", help="the wind-only case instead")
    ap.add_argument("--against", metavar="TREE", help="A/B against another checkout instead")
    ap.add_argument("--chunk", type=int, default=250, help="--against: steps per turn")
    ap.add_argument("--turns", type=int, default=8, help="--against: turns per checkout")
    ap.add_argument("--in-step", action="store_true", help="the parts inside the step instead")
    ap.add_argument("--seed61", action="store_true",
                    help="--against, --in-step: the seed §6.1 mesh with wind instead")
    ap.add_argument("--wind-every", type=int, default=1, metavar="N",
                    help="--seed61: the wind changes every N steps (a new array with the held "
                         "values in between, as a master sets a decimated wind field's; the "
                         "shipped scenario's step_multiple is 10); default 1: every step")
    ap.add_argument("--worker", metavar="TREE", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker, a.seed61, a.calls, a.wind_every)
    if a.against:
        return against(a.against, a.chunk, a.turns, a.seed61, a.calls, a.wind_every)
    if a.in_step:
        return in_step(a.steps, a.seed61, a.wind_every)
    if a.wind_only:
        return wind_only(a.steps)
    from scipy.linalg.lapack import dpbtrs      # after --worker: it imports another package

    from ocsim_catenary import CatenaryModel, build_for
    from ocsim_catenary.kernel_loader import load_kernels
    from catenary_solvers import scenario_params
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
    d, k = m.dynamics, load_kernels()
    kd = {**d.compiled.data, "fixed": np.ascontiguousarray(d._fixed)}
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
            u, taut, kd["x0"], kd["c_st"], kd["c_a"], kd["c_b"], kd["c_rec"], kd["d_a"],
            kd["d_b"], kd["d_l0"], kd["d_k"], kd["d_n0"], kd["d_n0e0"], kd["d_ke"], kd["d_blk"],
            out_n, rem),
        "M x (matrix-free)": lambda: k.mass_product(
            r, kd["mass"], kd["c_st"], kd["c_a"], kd["c_b"], kd["c_mc"], kd["fixed"], out_n),
        "K0 x (matrix-free)": lambda: k.stiffness_product(
            r, kd["c_st"], kd["c_a"], kd["c_b"], kd["c_rec"], kd["d_a"], kd["d_b"], kd["d_blk0"],
            kd["s_dof"], kd["s_k"], kd["g_dof"], kd["g_blk"], kd["fixed"], out_n),
        "M x (csr, numpy path)": lambda: d._m @ r,
        "K0 x (csr, numpy path)": lambda: d._k0 @ r,
        "whole compiled step (kernel call)": lambda: d.compiled.call(d, f, None),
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

    from ocsim_catenary import CatenaryModel, build_for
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


def _en_model(tree: Path):
    """The EN 50318 catenary at the fast path's setting, from the package of ``tree``."""
    from ocsim_catenary import CatenaryModel, build_for
    from catenary_solvers import scenario_params

    base = scenario_params(tree / "scenarios" / "en50318_2002_300.toml")
    p = base.with_values(solver="fast", element_length=0.25, time_step=0.0005,
                         kernel="compiled")
    return CatenaryModel(p, build_for(p, spans=10, wind_points_per_span=5, pantographs=1))


def _en_input(k, h=0.0005, speed=300 / 3.6):
    return (np.array([120.0 + 40.0 * np.sin(2 * np.pi * 10 * k * h)]),
            np.array([50.0 + speed * k * h]))


def _seed61_model(tree: Path):
    """The seed §6.1 scenario's catenary (its fast path, 0.25 m / 0.5 ms) from the package of
    ``tree``, started in the static equilibrium under :func:`_seed61_wind` at t = 0."""
    import tomllib

    from ocsim_catenary import CatenaryModel, build_for
    from catenary_solvers import scenario_params

    path = tree / "scenarios" / "wind_pantograph_300.toml"
    p = scenario_params(path).with_values(kernel="compiled")
    counts = tomllib.loads(path.read_text())["fmus"]["catenary"]["counts"]
    m = CatenaryModel(p, build_for(p, **{k: v for k, v in counts.items()
                                          if k != "droppers_per_span"}))
    m.start_in_wind_equilibrium(_seed61_wind(0, m.build.wind_points))
    return m


def _seed61_wind(k, n, h=0.0005):
    """[m/s] wind at the ``n`` wind points at step ``k``: ≈ 20 m/s at γ = 80°, α0 = 20°, ± 2 m/s
    varying along the line and in time."""
    w = np.empty((n, 3))
    w[:, 0], w[:, 1], w[:, 2] = 3.4, 19.7, 6.8
    return w + 2.0 * np.sin(2 * np.pi * 0.5 * k * h + 0.7 * np.arange(n))[:, None]


#: the installed packages and their folders in a checkout (pyproject.toml's package-dir)
TREE_PACKAGES = {"ocsim": "orchestrator", "ocsim_catenary": "fmus/catenary/catenary_model",
                 "ocsim_wind": "fmus/wind/wind_model",
                 "ocsim_pantograph": "fmus/pantograph/pantograph_model"}


def _import_from(tree: Path) -> None:
    """Make this process import ocsim's packages from the checkout ``tree`` (whatever the
    Python environment has installed, an editable install of another checkout included): a
    finder first on ``sys.meta_path`` for the packages' top-level names, and the FMUs'
    common modules and ``bench/`` first on ``sys.path``."""
    import importlib.abc
    import importlib.util

    roots = {name: tree / rel for name, rel in TREE_PACKAGES.items()}

    class TreeFinder(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            root = roots.get(name)
            if root is None:
                return None
            return importlib.util.spec_from_file_location(
                name, root / "__init__.py", submodule_search_locations=[str(root)])

    sys.meta_path.insert(0, TreeFinder())
    sys.path[:0] = [str(tree / "fmus" / "common"), str(tree / "bench")]


def worker(tree, seed61=False, calls=0, wind_every=1):
    """--against's worker: the model of ``tree``; on each line 'N' of stdin, N steps, printing
    CPU seconds of the steps and of the kernel calls, and the contact height (with ``seed61``,
    and CPU seconds per ``aero_force`` call alone)."""
    tree = Path(tree).resolve()
    _import_from(tree)
    m = _seed61_model(tree) if seed61 else _en_model(tree)
    import ocsim_catenary
    from ocsim_catenary.kernel_loader import load_kernels

    assert Path(ocsim_catenary.__file__).resolve().is_relative_to(tree), ocsim_catenary.__file__

    k = load_kernels()
    kernel, spent, last = k.fast_step, [0.0], {}

    def timed(*args):
        last["v"], last["wind"] = args[1], args[7]
        t0 = time.process_time()
        r = kernel(*args)
        spent[0] += time.process_time() - t0
        return r

    k.fast_step = timed
    dyn = m.dynamics
    # the kernels' data: behind LinearDynamics.compiled, or (a checkout before it) _kdata
    kd = dyn.compiled.data if hasattr(dyn, "compiled") else dyn._kdata
    aero_args = [kd[x] for x in ("w_a", "w_b", "w_ny", "w_half_coef", "w_group", "t_alpha",
                                 "t_cd", "t_cl", "t_off", "t_const", "s_speed", "s_cd", "s_off",
                                 "s_ref")]
    fa = np.empty(m.n_dof)
    nw = m.build.wind_points
    print("ready", flush=True)
    for line in sys.stdin:
        spent[0] = 0.0
        t0 = time.process_time()
        for i in range(m.n_steps, m.n_steps + int(line)):
            if seed61:
                m.step(0.0005, *_en_input(i), _seed61_wind(i - i % wind_every, nw))
            else:
                m.step(0.0005, *_en_input(i))
        step_s = time.process_time() - t0
        aero_s = 0.0
        if seed61 and calls:
            v, wind = last["v"], last["wind"]
            k.aero_force(v, wind, *aero_args, fa)
            t0 = time.process_time()
            for _ in range(calls):
                k.aero_force(v, wind, *aero_args, fa)
            aero_s = (time.process_time() - t0) / calls
        print(step_s, spent[0], repr(float(m.contact_z()[0])), aero_s, flush=True)


def against(tree, chunk, turns, seed61=False, calls=300, wind_every=1):
    import os
    import subprocess

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    trees = {"this": REPO, "other": Path(tree).resolve()}
    extra = ["--seed61", "--calls", str(calls), "--wind-every", str(wind_every)] if seed61 \
        else []
    procs = {name: subprocess.Popen([sys.executable, __file__, "--worker", str(t), *extra],
                                    env=env,
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for name, t in trees.items()}
    for proc in procs.values():
        assert proc.stdout.readline().strip() == "ready"
    total = {name: [0.0, 0.0, 0.0] for name in procs}
    z = {}
    for _ in range(turns):
        for name, proc in procs.items():
            proc.stdin.write(f"{chunk}\n")
            proc.stdin.flush()
            step_s, kernel_s, z[name], aero_s = proc.stdout.readline().split()
            total[name][0] += float(step_s)
            total[name][1] += float(kernel_s)
            total[name][2] += float(aero_s) / turns
    for proc in procs.values():
        proc.stdin.close()
        proc.wait()
    n = chunk * turns
    with open("/proc/loadavg") as fh:
        print(f"{f'seed §6.1 mesh with wind (new every {wind_every} steps)' if seed61 else 'EN 50318 mesh'}, {n} steps each in "
              f"{turns} interleaved turns; load average at the end {fh.read().split()[0]} "
              f"(2 cores)")
    for name, t in trees.items():
        print(f"  {name:5s} {str(t):28s} CatenaryModel.step {total[name][0] / n * 1e6:7.1f} us, "
              f"kernel {total[name][1] / n * 1e6:7.1f} us CPU per step (contact_z {z[name]})"
              + (f"; aero_force alone {total[name][2] * 1e6:6.1f} us per call"
                 if seed61 and calls else ""))
    print(f"  other / this: step {total['other'][0] / total['this'][0]:.2f}, kernel "
          f"{total['other'][1] / total['this'][1]:.2f}"
          + (f", aero_force {total['other'][2] / total['this'][2]:.2f}" if seed61 and calls
             else ""))


#: --in-step: (a line of kernels/step.py before which the clock is read, the part that ends
#: there), in the order the step runs them (fast_step, then its fixed point's loop, then back)
_IN_STEP_MARKS = (
    ("    status, un, cur, k_done, iters, norm, lin_wind_new, lin_new = _fixed_point(",
     "predictions, b (M t, K0 w, springs)"),
    ("        _aero(v_it, wind_mid", "pseudo-forces"),
    ("        cur, it, st = _slack_solve(", "aerodynamic force, solves"),
    ("        iters += it\n", "slack active set"),
    ("    return status, un, cur, k_done, iters, norm, lin_wind_new, lin_new\n",
     "increment, test, loop"),
    ("    dropper_forces(un, cur", "a, v (g)"),
    ("    return un, v_new", "dropper forces, slack count"),
)


def in_step(steps, seed61=False, wind_every=1):
    import types

    m = _seed61_model(REPO) if seed61 else _en_model(REPO)
    from ocsim_catenary.kernel_loader import load_kernels

    k = load_kernels()
    package = k.__name__.rsplit(".", 1)[0]                  # the loaded copy's package name
    src = (REPO / "fmus" / "catenary" / "catenary_model" / "kernels" / "step.py").read_text()
    src = src.replace("cache=True", "cache=False").replace(
        "from numba import njit", "from numba import njit, objmode\nimport time as _time")
    for name in ("fast_step", "_fixed_point"):          # the clocks' arrays T, C passed on
        src = src.replace(f"def {name}(", f"def {name}(T, C, ")
    src = src.replace(" = _fixed_point(", " = _fixed_point(T, C, ")
    clock = ("with objmode(t_{0}='float64'):\n    t_{0} = _time.process_time()\n"
             "T[{0}] += t_{0} - T[-1]\nT[-1] = t_{0}\nC[{0}] += 1\n")
    for i, (mark, _) in enumerate(_IN_STEP_MARKS):
        indent = mark[:len(mark) - len(mark.lstrip())]
        code = "".join(indent + line + "\n" for line in clock.format(i).splitlines())
        assert src.count(mark) == 1, mark
        src = src.replace(mark, code + mark, 1)
    start = "    r = StepRecord(*constants)\n"
    assert start in src
    src = src.replace(start, "    with objmode(t_s='float64'):\n"
                      "        t_s = _time.process_time()\n    T[-1] = t_s\n" + start, 1)
    calibrate = ("\ndef _clocks(T, C, n):\n    for i in range(n):\n"
                 + "".join("        " + line + "\n" for line in clock.format(0).splitlines()))
    mod = types.ModuleType(f"{package}.step_in_step")
    mod.__package__ = package                        # its relative imports: the loaded copy
    sys.modules[mod.__name__] = mod                  # objmode resolves its globals there
    exec(compile(src + "\n\n@njit\n" + calibrate, mod.__name__, "exec"), mod.__dict__)
    T = np.zeros(len(_IN_STEP_MARKS) + 1)
    C = np.zeros(len(_IN_STEP_MARKS))
    mod._clocks(T, C, 10)
    t0 = time.process_time()
    mod._clocks(T, C, 20000)
    per_clock = (time.process_time() - t0) / 20000      # the cost of one clock read
    plain, whole = k.fast_step, [0.0]

    def clocked(*args):                             # CatenaryModel.step's kernel, clocked
        t0 = time.process_time()
        r = mod.fast_step(T, C, *args)
        whole[0] += time.process_time() - t0
        return r

    k.fast_step = clocked
    nw = m.build.wind_points
    try:
        for i in range(steps + 1):
            if seed61:
                m.step(0.0005, *_en_input(i), _seed61_wind(i - i % wind_every, nw))
            else:
                m.step(0.0005, *_en_input(i))
            if i == 0:                              # compilation
                T[:], C[:], whole[0] = 0.0, 0.0, 0.0
    finally:
        k.fast_step = plain
    whole = whole[0]
    case = (f"of the seed §6.1 mesh in wind (new every {wind_every} steps)" if seed61
            else "of the EN 50318 mesh from rest")
    with open("/proc/loadavg") as fh:
        print(f"inside the compiled step, {steps} steps {case} (load average "
              f"{fh.read().split()[0]}): {whole / steps * 1e6:.1f} us CPU per step with "
              f"{C.sum() / steps:.1f} clock reads of {per_clock * 1e6:.1f} us each; without "
              f"them {(whole - C.sum() * per_clock) / steps * 1e6:.1f} us; per part (clock "
              f"reads subtracted; the loop's parts: both iterates):")
    for i, (_, name) in enumerate(_IN_STEP_MARKS):
        print(f"  {name:34s} {(T[i] - C[i] * per_clock) / steps * 1e6:7.1f} us")


if __name__ == "__main__":
    main()
