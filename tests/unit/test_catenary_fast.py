"""The fast solver path (``solver = "fast"``, :mod:`ocsim_catenary.linear_dynamics`) against
closed forms and against the reference nonlinear path; and the reference path unchanged.

Symbol glossary
---------------
L   [m]     wire length (fixed ends);  T [N] tension;  m [kg/m] mass per length
c   [m/s]   wave speed sqrt(T/m);  f_n = n·c/(2L) [Hz] string frequencies
N_e         number of elements;  θ = nπ/N_e (wavenumber × element length)
μ           share of the consistent mass (``MASS_MIXING`` = ½)
"""

import copy
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from ocsim_catenary import (HELD_WIND, CatenaryError, CatenaryModel, ParameterError, build_for,
                            get_parameter_set)
from ocsim_catenary.catenary import cable_mass
from ocsim_catenary.linear_dynamics import LinearDynamics
from ocsim_catenary.structure import taut_wire

L, T, m, EA = 50.0, 27000.0, 1.082, 1.0e6
c = np.sqrt(T / m)


def _string_frequency_errors(n_elements, mixing, n=4):
    s = taut_wire(L, T, m, EA, n_elements)
    d = LinearDynamics(s, np.full(n_elements, m * L / n_elements), 1e-3, 0.0, 0.0,
                       mass_mixing=mixing)
    f, shapes = d.modes(4 * n)
    e = (d._m @ shapes) * shapes
    transverse = e[0::3].sum(axis=0) < 0.5 * e.sum(axis=0)
    f = f[transverse][0::2][:n]          # Y and Z modes come in degenerate pairs
    return f / (np.arange(1, n + 1) * c / (2 * L)) - 1.0


def test_mixed_mass_string_frequencies_match_their_dispersion_relation():
    # the discrete fixed-end string's modes are exact sines, so its frequencies follow the
    # dispersion relation ω²/(c k)² = [2(1 − cos θ)/θ²] / [1 − μ(1 − cos θ)/3] exactly
    err = _string_frequency_errors(20, 0.5)
    theta = np.arange(1, 5) * np.pi / 20
    exact = np.sqrt(2 * (1 - np.cos(theta)) / theta ** 2 / (1 - 0.5 * (1 - np.cos(theta)) / 3))
    # 1e-6 relative: eigsh's shift-invert accuracy on a 120-DOF problem (measured ~1e-9)
    np.testing.assert_allclose(err, exact - 1.0, rtol=1e-6, atol=1e-10)


def test_mixed_mass_string_frequencies_converge_at_fourth_order():
    errors = [np.abs(_string_frequency_errors(ne, 0.5)) for ne in (20, 40)]
    # error ∝ θ⁴ with μ = ½ (the θ² terms of stiffness and mass cancel): halving h divides
    # it by 16; the 2 % band covers the θ⁶ term at θ ≤ 4π/20 (measured 16.01–16.18)
    np.testing.assert_allclose(errors[0] / errors[1], 16.0, rtol=0.02)


def test_lumped_mass_of_the_fast_path_is_the_reference_lumped_string():
    # μ = 0 gives the lumped mass: error −θ²/24 (second order), as the reference's
    err = _string_frequency_errors(20, 0.0)
    theta = np.arange(1, 5) * np.pi / 20
    # closed form of the lumped string, ω h/c = 2 sin(θ/2): relative error 2 sin(θ/2)/θ − 1
    np.testing.assert_allclose(err, 2 * np.sin(theta / 2) / theta - 1.0, rtol=1e-6, atol=1e-9)


def _en_model(solver, mixing=None, spans=3, **changes):
    p = get_parameter_set("en50318-2002").with_values(element_length=0.5, time_step=0.0005,
                                                      solver=solver, **changes)
    model = CatenaryModel(p, build_for(p, spans=spans, wind_points_per_span=5, pantographs=1))
    if mixing is not None:
        model.dynamics = LinearDynamics(model.structure, cable_mass(model.structure, p),
                                        p.time_step, p.rayleigh_alpha, p.rayleigh_beta,
                                        hht_alpha=p.hht_alpha, mass_mixing=mixing)
    return model


def _drive(model, n=400, wind=None):
    """Moving 400 ± 200 N at 300 km/h from x = 20 m: droppers go slack (7 at most)."""
    z, slack = [], []
    for k in range(n):
        model.step(0.001, np.array([400.0 + 200.0 * np.sin(2 * np.pi * 8 * k * 1e-3)]),
                   np.array([20.0 + 83.3 * k * 1e-3]), wind)
        z.append(model.contact_z()[0])
        slack.append(model.slack_droppers())
    return np.array(z), np.array(slack)


def test_reference_path_unchanged():
    # figures of this run on commit e531735 (before the fast path existed), printed with repr
    model = _en_model("nonlinear")
    z, _ = _drive(model)
    # bit-identical on the machine that recorded them; 1e-12 admits another LAPACK's
    # rounding and is 7 orders below what any change of the algorithm moves (≥ 1e-5)
    np.testing.assert_allclose(
        [np.sum(z), z[-1], model.support_uplift()[1], np.sum(model.dropper_force())],
        [2188.7294087378314, 5.550057377113736, 0.15033179942198568, 2994.159134777574],
        rtol=1e-12)
    assert model.slack_droppers() == 2
    assert model.counters() == {"nfev": 2897, "nlu": 29, "last_iterations": 4}


@pytest.mark.parametrize("hht", [0.0, -0.3])
def test_fast_path_with_lumped_mass_reproduces_the_nonlinear_reference(hht):
    # HHT-α −0.3: the fast path's history term g_n comes from M a + (1+α) g − α g_prev = 0
    z_ref, s_ref = _drive(_en_model("nonlinear", hht_alpha=hht))
    z_fast, s_fast = _drive(_en_model("fast", mixing=0.0, hht_alpha=hht))
    assert s_ref.max() >= 5          # the run does exercise slack droppers
    # same model but for the dropper damping's slack criterion (total force vs a 0.1 mm
    # ramp) and both solvers' 1e-9 m tolerance: measured 1.5e-5 of the response range
    assert np.max(np.abs(z_fast - z_ref)) <= 1e-4 * np.ptp(z_ref)
    # the slack count differs only in the few steps where a dropper is at its switch
    assert np.count_nonzero(s_fast != s_ref) <= 0.02 * s_ref.size


def test_fast_path_with_wind_reproduces_the_nonlinear_reference():
    w = np.zeros((2 * 16, 3))
    w[:, 1], w[:, 2] = 20.0, 2.0
    ref, fast = _en_model("nonlinear"), _en_model("fast", mixing=0.0)
    _drive(ref, 200, w)
    _drive(fast, 200, w)
    dy_ref = ref.cw_dy()
    # droppers' pendulum geometry and cables' nonlinearity are in the pseudo-force: the
    # lateral response agrees to the solvers' tolerance (measured 2e-7 of its maximum)
    assert np.max(np.abs(fast.cw_dy() - dy_ref)) <= 1e-5 * np.max(np.abs(dy_ref))


def test_slack_dropper_of_the_fast_path_transmits_exactly_nothing():
    model = _en_model("fast", spans=2)
    x_dropper = model.params.span_length + model.params.dropper_x[4]
    for _ in range(300):
        model.step(0.001, np.array([900.0]), np.array([x_dropper]))
    f = model.dropper_force()
    assert model.slack_droppers() >= 1
    assert np.all(f[f <= 0.0] == 0.0)
    # the static solution of the fast model under the same load agrees with the reference's
    # nonlinear statics; 2e-4 relative: the slack criterion and the pseudo-force fixed point
    # (measured 2.4e-5 on the uplift of a 900 N load)
    ref = _en_model("nonlinear", spans=2)
    u_fast = model.static_solution(np.array([900.0]), np.array([x_dropper]))
    u_ref = ref.static_solution(np.array([900.0]), np.array([x_dropper]))
    np.testing.assert_allclose(u_fast[2::3].max(), u_ref[2::3].max(), rtol=2e-4)


def test_compiled_steps_dropper_forces_and_slack_count_are_those_of_its_state():
    # the compiled step leaves the dropper forces and the slack count of its new state (what
    # the FMU's dropper_force / slack_droppers read each step): the same bits as evaluating
    # them from that state, and never those of another state (set_state, a numpy step)
    model = _en_model("fast")
    d = model.dynamics
    counted = []
    for k in range(400):
        model.step(0.001, np.array([400.0 + 200.0 * np.sin(2 * np.pi * 8 * k * 1e-3)]),
                   np.array([20.0 + 83.3 * k * 1e-3]))
        assert d.slack_count() is not None           # this step's own count is there
        fresh = d.dropper_force(d.u.copy())          # evaluated again from the state
        assert np.array_equal(model.dropper_force(), fresh)
        counted.append(model.slack_droppers())
        assert counted[-1] == fresh.size - np.count_nonzero(fresh)
    assert max(counted) >= 3                         # the run exercises slack droppers
    state = model.get_state()
    model.set_state(state)                           # new arrays: not the step's any more
    assert d.slack_count() is None
    assert model.slack_droppers() == counted[-1]
    d.kernel = "numpy"                               # a numpy step leaves no count
    model.step(0.001, np.array([400.0]), np.array([20.0 + 83.3 * 0.4]))
    assert d.slack_count() is None
    f = model.dropper_force()
    assert model.slack_droppers() == f.size - np.count_nonzero(f)


def test_fast_path_state_round_trips_bit_identically():
    model = _en_model("fast", spans=2)
    _drive(model, 100)
    state = model.get_state()
    twin = copy.deepcopy(model)
    restored = pickle.loads(pickle.dumps(model))
    z1, _ = _drive(model, 100)
    model.set_state(state)
    z2, _ = _drive(model, 100)
    z3, _ = _drive(twin, 100)
    z4, _ = _drive(restored, 100)
    for z in (z2, z3, z4):
        assert np.array_equal(z, z1)


@pytest.mark.parametrize("solver", ["fast", "nonlinear"])
def test_held_wind_steps_as_the_same_wind_passed_again(solver):
    # a wind that changes every 5th step, as a decimated wind FMU's held outputs: HELD_WIND
    # between the changes (neither checked nor interpolated again) gives the same bits as
    # the array passed at every step
    rng = np.random.default_rng(7)
    given, held = _en_model(solver, spans=2), _en_model(solver, spans=2)
    n_points = given.build.wind_points
    for k in range(30 if solver == "fast" else 12):
        if k % 5 == 0:
            wind = np.column_stack([rng.normal(2.0, 1.0, n_points),
                                    rng.normal(15.0, 3.0, n_points),
                                    rng.normal(0.0, 1.0, n_points)])
        f, x = np.array([400.0 + 10.0 * k]), np.array([10.0 + 0.0833 * k])
        given.step(0.001, f, x, wind.copy())
        held.step(0.001, f, x, wind.copy() if k % 5 == 0 else HELD_WIND)
        assert np.array_equal(held.dynamics.u, given.dynamics.u)
        assert np.array_equal(held.dynamics.v, given.dynamics.v)
    assert held.holds_wind()
    assert np.max(np.abs(given.cw_dy())) > 1e-6      # the wind does act on the line [m]


def test_held_wind_without_a_last_step_is_refused():
    model = _en_model("fast", spans=2)
    f, x = np.array([400.0]), np.array([10.0])
    with pytest.raises(CatenaryError, match="HELD_WIND needs a wind from this model's last"):
        model.step(0.001, f, x, HELD_WIND)
    model.step(0.001, f, x, np.full((model.build.wind_points, 3), 5.0))
    assert model.holds_wind()
    model.set_state(model.get_state())      # a restored state holds no wind of its own
    assert not model.holds_wind()
    with pytest.raises(CatenaryError, match="no step since the start or the last set_state"):
        model.step(0.001, f, x, HELD_WIND)


def test_fast_path_takes_one_factorisation():
    model = _en_model("fast")
    _drive(model, 200)
    assert model.counters()["nlu"] == 1


def test_solver_parameter_is_validated_with_a_suggestion():
    with pytest.raises(ParameterError, match=r"`solver` must be one of nonlinear, fast, got "
                                             r"'fsat' \(did you mean `fast`\?\)"):
        get_parameter_set("seed-2018").with_values(solver="fsat")


# -- the compiled kernel (kernel = "compiled", numba) against the numpy step ----------------

def _kernel_pair(**changes):
    return (_en_model("fast", kernel="compiled", **changes),
            _en_model("fast", kernel="numpy", **changes))


@pytest.mark.parametrize("hht", [0.0, -0.3])
def test_compiled_kernel_gives_the_numpy_trajectory_to_round_off(hht):
    compiled, numpy_ = _kernel_pair(hht_alpha=hht)
    zc, sc = _drive(compiled)
    zn, sn = _drive(numpy_)
    assert sn.max() >= 5              # the run exercises the Woodbury slack set
    assert np.array_equal(sc, sn)     # same slack set at every step
    # same equations, other summation order (matrix-free products, fused loops): round-off
    # amplified over 400 steps with droppers slackening, measured 4.5e-12 of the range;
    # 1e-10 is far below any change of the algorithm (the slack criterion alone moves 1e-5)
    assert np.max(np.abs(zc - zn)) <= 1e-10 * np.ptp(zn)
    du = compiled.dynamics.u - numpy_.dynamics.u
    assert np.max(np.abs(du)) <= 1e-10 * np.max(np.abs(numpy_.dynamics.u))
    np.testing.assert_allclose(compiled.dropper_force(), numpy_.dropper_force(), rtol=0,
                               atol=1e-9 * np.max(numpy_.dropper_force()))
    assert compiled.counters() == numpy_.counters()   # same iterates, same active-set work


@pytest.mark.parametrize("aero_velocity", ["predictor", "iterate", "linear"])
def test_compiled_kernel_gives_the_numpy_trajectory_with_wind(aero_velocity):
    w = np.zeros((2 * 16, 3))
    w[:, 1], w[:, 2] = 20.0, 2.0
    compiled, numpy_ = _kernel_pair(aero_velocity=aero_velocity)
    zc, sc = _drive(compiled, 200, w)
    zn, sn = _drive(numpy_, 200, w)
    assert np.array_equal(sc, sn)
    # aerodynamic force compiled too (np.interp of the tables per element): measured 1.5e-12
    assert np.max(np.abs(zc - zn)) <= 1e-10 * np.ptp(zn)
    dy = numpy_.cw_dy()
    assert np.max(np.abs(compiled.cw_dy() - dy)) <= 1e-10 * np.max(np.abs(dy))
    assert compiled.counters() == numpy_.counters()


def test_compiled_banded_solve_equals_lapack():
    from scipy.linalg.lapack import dpbtrf, dpbtrs
    from ocsim_catenary.kernel_loader import load_kernels

    k = load_kernels()
    rng = np.random.default_rng(3)
    # kd = 8 takes the register-window loops, other kd the plain ones; short n the tails only
    for n, kd in ((2000, 8), (17, 8), (9, 8), (300, 5)):
        ab = np.zeros((kd + 1, n))
        ab[0] = 10.0
        ab[1:] = rng.uniform(-0.5, 0.5, (kd, n))
        cb, info = dpbtrf(ab, lower=1)
        r = rng.random(n)
        x = r.copy()
        k.banded_solve(*k.scaled_factor(np.ascontiguousarray(cb.T), 1.0 / cb[0]), x)
        ref = dpbtrs(cb, r, lower=1)[0]
        # a well-conditioned system (diagonally dominant), both backward stable: normwise
        # agreement to a few ulps of the largest entry (measured 6e-16)
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-14 * np.max(np.abs(ref)))


def test_compiled_banded_solve_equals_lapack_on_the_en_matrix_and_edge_sizes():
    """The compiled solve (unit factor, kd = 8 register window) against LAPACK's dpbtrs on the
    effective matrix of the shipped EN 50318 mesh (0.25 m, 0.5 ms: 14 406 DOF) and random
    right-hand sides; the fixed point's step solve (b − (1+α)p formed in the sweep); a slack
    dropper's columns A⁻¹Gⱼᵀ (the Woodbury correction); band sizes around the kd-8 loops'
    threshold (n > 16), odd n, kd 1 and 8."""
    from scipy.linalg.lapack import dpbtrf, dpbtrs
    from ocsim_catenary.kernel_loader import load_kernels

    k = load_kernels()
    par = get_parameter_set("en50318-2002").with_values(element_length=0.25, time_step=0.0005,
                                                        solver="fast")
    model = CatenaryModel(par, build_for(par, spans=10, wind_points_per_span=5, pantographs=1))
    d, kd = model.dynamics, model.dynamics.compiled.data
    n = model.n_dof
    assert n == 14406 and kd["fac"].shape == (n, 8)
    rng = np.random.default_rng(7)
    for _ in range(3):
        r = rng.standard_normal(n)
        ref = dpbtrs(d._cb, r, lower=1)[0]
        x = r.copy()
        k.banded_solve(kd["fac"], kd["fac_d2"], x)
        # measured 1.5e-22 to 2.7e-22 of the largest entry (A is dominated by M/(βh²))
        assert np.max(np.abs(x - ref)) <= 1e-12 * np.max(np.abs(ref))
        # the step's solve: b − opa·p (p zeroed for the next iterate), increment against u_old
        b, p, u_old = r.copy(), rng.standard_normal(n), rng.standard_normal(n)
        ref = dpbtrs(d._cb, b - 1.25 * p, lower=1)[0]
        out = np.empty(n)
        norm, finite = k.step_solve(kd["fac"], kd["fac_d2"], b, p, p, 1.25, False, u_old, out)
        assert finite and not p.any()
        assert np.max(np.abs(out - ref)) <= 1e-12 * np.max(np.abs(ref))
        assert norm == np.max(np.abs(out - u_old))
    # a slack dropper's columns are the same solve's, zero to Z_DROP outside their window
    j, nj = 40, kd["d_a"].size
    zstore, zhave = np.empty((nj, n, 3)), np.zeros(nj, dtype=bool)
    zwin, zg = np.zeros((nj, 2), dtype=np.int64), np.empty((nj, nj, 3, 3))
    k.dropper_columns(kd["fac"], kd["fac_d2"], zstore, zhave, zwin, zg, j, kd["d_a"], kd["d_b"])
    lo, hi = zwin[j]
    ref = d._z(j)
    big = np.max(np.abs(ref))
    assert np.max(np.abs(zstore[j, lo:hi] - ref[lo:hi])) <= 1e-12 * big
    assert np.max(np.abs(ref[:lo]), initial=0.0) <= 1.01 * k.Z_DROP * big
    assert np.max(np.abs(ref[hi:]), initial=0.0) <= 1.01 * k.Z_DROP * big
    for n, kdw in ((1, 8), (8, 8), (16, 8), (17, 8), (18, 8), (25, 8), (41, 8), (1001, 8),
                   (2, 1), (33, 1)):
        ab = np.zeros((kdw + 1, n))
        ab[0] = 4.0 + 2.0 * kdw
        ab[1:] = rng.uniform(-1.0, 1.0, (kdw, n))
        cb, info = dpbtrf(ab, lower=1)
        assert info == 0
        r = rng.standard_normal(n)
        x = r.copy()
        k.banded_solve(*k.scaled_factor(np.ascontiguousarray(cb.T), 1.0 / cb[0]), x)
        ref = dpbtrs(cb, r, lower=1)[0]
        assert np.max(np.abs(x - ref)) <= 1e-12 * np.max(np.abs(ref)), (n, kdw)


def test_compiled_increment_norm_is_numpys():
    # kernels._increment (four maxima, two sums in flight) against numpy: the largest |x − u|
    # over lo:hi ignoring NaN entries, and whether there was none; with inf and NaN entries
    from ocsim_catenary.kernel_loader import load_kernels

    k = load_kernels()
    rng = np.random.default_rng(11)
    for _ in range(300):
        n = int(rng.integers(0, 60))
        x = rng.standard_normal(n)
        u = x + rng.standard_normal(n) * 10.0 ** float(rng.integers(-12, 2))
        if n and rng.random() < 0.3:
            x[rng.integers(0, n)] = rng.choice([np.nan, np.inf, -np.inf])
        lo = int(rng.integers(0, n + 1))
        hi = int(rng.integers(lo, n + 1))
        d = np.abs(x[lo:hi] - u[lo:hi])
        finite = not np.isnan(d).any()
        want = float(np.max(d[~np.isnan(d)], initial=0.0))
        assert k.banded._increment(x, u, lo, hi) == (want, finite)


def test_missing_numba_fails_with_what_to_install(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "numba" else real(name, *a))
    with pytest.raises(ParameterError) as err:
        _en_model("fast", spans=2)
    msg = str(err.value)
    assert "-m pip install \"numba>=" in msg and "`kernel` = \"numpy\"" in msg
    # the numpy step and the reference path do not need numba
    _en_model("fast", spans=2, kernel="numpy").step(0.001, np.array([100.0]), np.array([30.0]))
    _en_model("nonlinear", spans=2).step(0.001, np.array([100.0]), np.array([30.0]))


def test_kernel_parameter_is_validated_with_a_suggestion():
    with pytest.raises(ParameterError, match=r"`kernel` must be one of compiled, numpy, got "
                                             r"'compield' \(did you mean `compiled`\?\)"):
        get_parameter_set("seed-2018").with_values(kernel="compield")


def test_kernel_cache_folder_is_content_addressed(tmp_path, monkeypatch):
    from ocsim_catenary import kernel_loader

    monkeypatch.setenv("OCSIM_CACHE_DIR", str(tmp_path))
    assert kernel_loader.cache_root() == tmp_path
    sources = {"__init__.py": b"", "a.py": b"x = 1\n"}
    h = kernel_loader._digest(sources, "0.68.1")
    assert h != kernel_loader._digest({**sources, "a.py": b"x = 1\n#"}, "0.68.1")  # a module
    assert h != kernel_loader._digest({**sources, "b.py": b""}, "0.68.1")       # a new module
    assert h != kernel_loader._digest({"__init__.py": b"", "b.py": b"x = 1\n"},
                                      "0.68.1")                                 # renamed
    assert h != kernel_loader._digest(sources, "0.69.0")              # numba changed
    folder = kernel_loader._place(sources, tmp_path / h / f"ocsim_catenary_kernels_{h}")
    stamps = {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}
    again = kernel_loader._place(sources, tmp_path / h / f"ocsim_catenary_kernels_{h}")
    # placed once and never rewritten: numba's cache is keyed on the file's stamp
    assert again == folder and {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} == stamps
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == sources
    # the shipped package: every file of kernels/ is hashed and copied
    shipped = sorted(p.name for p in (Path(kernel_loader.__file__).parent / "kernels").glob("*.py"))
    assert sorted(kernel_loader._SOURCES) == shipped and "step.py" in shipped


def test_compiled_table_interpolation_is_numpys():
    from ocsim_catenary.aerodynamics import load_table
    from ocsim_catenary.kernel_loader import load_kernels

    k = load_kernels()
    t = load_table("contact_wire_seed2018", speed_correction=True)
    xs = np.concatenate([[99.0], t.alpha_deg, [7.0]])        # the table inside a larger array
    ys = np.concatenate([[-5.0], t.cd, [3.0]])
    lo, hi = 1, 1 + t.alpha_deg.size
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(-100.0, 100.0, 500), t.alpha_deg, [-90.0, 90.0, -1e9, 1e9]])
    got = np.array([k.aerodynamics._interp_table(v, xs, ys, lo, hi) for v in x])
    # bit for bit: the same IEEE operations as numpy's C loop (nodes, ends, slopes)
    assert np.array_equal(got, np.interp(x, t.alpha_deg, t.cd))
    assert np.isnan(k.aerodynamics._interp_table(np.nan, xs, ys, lo, hi))
    # the search from a guess (aero_force's, the previous element's segment): np.interp's
    # segment from every guess, right or wrong or out of the table
    inner = x[(x > t.alpha_deg[0]) & (x < t.alpha_deg[-1])]
    for v in inner:
        want = lo + np.searchsorted(t.alpha_deg, v, side="right") - 1
        assert all(k.aerodynamics._segment(v, xs, lo, hi, g) == want for g in range(-1, hi + 2))


def test_compiled_aero_force_is_the_numpy_tables_per_element():
    # kernels.aero_force (one α search for C_D and C_L from a guess, precomputed slopes, no
    # atan2 for round sections) against aerodynamics' AeroTable.coefficients (np.interp) and
    # forces_from_coefficients per
    # group, half to each node in element order: bit for bit, over attack angles sweeping the
    # whole α table and relative speeds across the C_D speed table and its held ends
    from ocsim_catenary.aerodynamics import forces_from_coefficients
    from ocsim_catenary.kernel_loader import load_kernels

    model = _en_model("fast", spans=3)
    d, k = model.dynamics, load_kernels()
    kd, s = d.compiled.data, d.s
    n, ne = s.n_dof, kd["w_a"].size
    groups = s.aero_groups
    assert any(g.table.speed is not None for g in groups) and len(groups) == 2
    rng = np.random.default_rng(11)
    ang = np.linspace(-np.pi, np.pi, ne) + 0.05 * rng.standard_normal(ne)
    speed = np.linspace(2.0, 30.0, ne)[rng.permutation(ne)]
    wind = np.stack([0.3 * speed * np.cos(ang), speed * np.cos(ang), speed * np.sin(ang)], 1)
    wind[::37] = wind[::37].round()            # some exact nodes of the tables
    v = 0.5 * rng.standard_normal(n)
    names = ("w_a", "w_b", "w_ny", "w_half_coef", "w_group", "t_alpha", "t_cd", "t_cl",
             "t_off", "t_const", "s_speed", "s_cd", "s_off", "s_ref")
    got = np.empty(n)
    k.aero_force(v, wind, *[kd[x] for x in names], got)
    a3, b3 = 3 * kd["w_a"], 3 * kd["w_b"]
    w_rel = wind - 0.5 * (v[a3[:, None] + np.arange(3)] + v[b3[:, None] + np.arange(3)])
    ny = kd["w_ny"]
    wy, wz = w_rel[:, 0] * ny[:, 0] + w_rel[:, 1] * ny[:, 1], w_rel[:, 2]
    ur = np.sqrt(wy * wy + wz * wz)
    # the attack angle by libm's atan2 as the kernel's (numpy's vectorized arctan2 may differ
    # from it in the last bit)
    alpha = np.array([math.degrees(math.atan2(z, abs(y))) for y, z in zip(wy, wz)])
    fe = np.empty((ne, 3))
    for g, grp in enumerate(groups):
        idx = kd["w_group"] == g
        cd, cl = grp.table.coefficients(alpha[idx], ur[idx])
        fe[idx] = forces_from_coefficients(wy[idx], wz[idx], ur[idx], ny[idx],
                                           2.0 * kd["w_half_coef"][idx], cd, cl)
    want = np.zeros(n)
    for e in range(ne):
        want[a3[e]:a3[e] + 3] += 0.5 * fe[e]
        want[b3[e]:b3[e] + 3] += 0.5 * fe[e]
    assert np.ptp(alpha) > 170.0
    assert np.array_equal(got, want)
    # the wind at the elements' midpoints, compiled with the compiled kernel: the same bits
    points = 20.0 * rng.standard_normal((model.build.wind_points, 3))
    assert np.array_equal(d.element_wind(points), s.wind_at_elements(points))


def test_compiled_cable_pseudo_force_is_the_exact_excess_force():
    # the compact cable record's form d0 (s − c d0·q) + q s (kernels._cable_excess) against the
    # excess force evaluated in extended precision from the same double x0, u; the numpy
    # path's form (x0 + u differenced) loses the bits of u below those of the coordinates
    from ocsim_catenary.kernel_loader import load_kernels

    model = _en_model("fast", spans=2)
    d, k = model.dynamics, load_kernels()
    kd, s = d.compiled.data, d.s
    n, nc = s.n_dof, s.n_cable
    u = 1e-2 * np.random.default_rng(5).standard_normal(n)
    u[d._fixed] = 0.0
    slack = np.ones(kd["d_a"].size, dtype=bool)          # the cables alone
    got = np.empty(n)
    k.pseudo_force(u, slack, kd["x0"], kd["c_st"], kd["c_a"], kd["c_b"], kd["c_rec"],
                   kd["d_a"], kd["d_b"], kd["d_l0"], kd["d_k"], kd["d_n0"], kd["d_n0e0"],
                   kd["d_ke"], kd["d_blk"], got, np.empty(slack.size))
    ld = np.longdouble
    x0, ul = s.x0.astype(ld).reshape(-1, 3), u.astype(ld).reshape(-1, 3)
    a, b = s.elem_a[:nc], s.elem_b[:nc]
    kk, l0 = s.elem_k[:nc].astype(ld), s.elem_l0[:nc].astype(ld)
    d0 = x0[b] - x0[a]
    big = np.sqrt((d0 * d0).sum(axis=1))
    q = ul[b] - ul[a]
    dd = d0 + q
    l = np.sqrt((dd * dd).sum(axis=1))
    g = kk * (big - l0) / big
    e = d0 / big[:, None]
    eq = (e * q).sum(axis=1)
    pe = dd * (kk * (l - l0) / l)[:, None] - d0 * g[:, None] \
        - (g[:, None] * q + ((kk - g) * eq)[:, None] * e)
    ref = np.zeros_like(x0)
    np.add.at(ref, b, pe)
    np.add.at(ref, a, -pe)
    ref = ref.ravel()
    free = ~d._fixed
    scale = np.max(np.abs(ref[free]))
    err_compiled = np.max(np.abs(got[free] - ref[free]))
    err_numpy = np.max(np.abs(d.pseudo_force(u, slack)[free] - ref[free]))
    # a few ulps of the largest entry (measured 8e-15 of it); the numpy form's error is that
    # of k·ulp(x0) (measured 1.3e-11 of it with the two spans' coordinates up to 120 m)
    assert err_compiled <= 1e-13 * scale
    assert err_compiled < err_numpy
