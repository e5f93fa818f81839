"""The catenary model: form-finding, statics, dynamics, droppers, state handling, modes.

Symbol glossary
---------------
H    [m]   contact wire design height at the droppers
z_d  [m]   design height of the contact wire at a dropper (pre-sag parabola)
u    [m]   displacement from the static equilibrium (state of the integrator)
F    [N]   contact force (upward on the contact wire)
x_p  [m]   pantograph position
T_c, m_c   contact wire tension [N] and mass per length [kg/m]
m_eq [kg/m] contact wire mass per length plus clamps, dropper halves and steady arms
L    [m]   span length
"""

import copy
import pickle

import numpy as np
import pytest

from ocsim_catenary import (PARAMETER_SETS, CatenaryBuild, CatenaryModel, CatenaryParams,
                            ConvergenceError, InputError, build_for, first_frequencies,
                            modes_table, statics_report)


@pytest.fixture(scope="module")
def seed_model():
    return CatenaryModel()


def _wind(model, vy=20.0, vz=3.0):
    w = np.zeros((model.build.wind_points, 3))
    w[:, 1] = vy
    w[:, 2] = vz
    return w


@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
def test_form_finding_puts_contact_wire_at_design_height(name):
    rep = statics_report(name)
    # the issue asks 1 mm; the discrete form-finding is exact, so the full Newton statics
    # reproduces it to its own tolerance (1e-10 m)
    assert np.max(np.abs(rep["height_error"])) < 1e-3
    assert np.max(np.abs(rep["height_error"])) < 1e-8
    p = PARAMETER_SETS[name]
    assert np.all(rep["dropper_length"] > 0.0)
    assert np.all(rep["dropper_force"] > 0.0)
    # a dropper stretches by F/k under its static force
    np.testing.assert_allclose(rep["dropper_installed_length"] - rep["dropper_length"],
                               rep["dropper_force"] / p.dropper_stiffness, rtol=1e-12)


def test_presag_parabola_and_symmetric_dropper_lengths():
    rep = statics_report("benchmark-2015")
    p = PARAMETER_SETS["benchmark-2015"]
    D = len(p.dropper_x)
    mid_span = rep["design_height"][:D]
    # the middle dropper sits at mid-span: design height H − presag
    assert mid_span[D // 2] == pytest.approx(p.contact_wire_height - p.presag, abs=1e-12)
    # inner spans are symmetric about their mid-span (geometry symmetric, wires straight in plan)
    lengths = rep["dropper_length"].reshape(-1, D)
    np.testing.assert_allclose(lengths[4], lengths[4][::-1], atol=1e-9)


def test_zero_input_stays_in_static_equilibrium(seed_model):
    m = copy.deepcopy(seed_model)
    m.step(1.0)
    assert m.time == 1.0
    # the form-found state is an equilibrium to round-off (residual ~1e-10 N on 27 kN)
    assert np.max(np.abs(m.dynamics.u)) < 1e-9
    zero = _wind(m, 0.0, 0.0)
    m.step(0.1, [0.0], [10.0], zero)
    assert np.max(np.abs(m.dynamics.u)) < 1e-9


def test_constant_contact_force_settles_to_static_solution():
    p = CatenaryParams(rayleigh_alpha=8.0, rayleigh_beta=1e-3, time_step=0.005)
    b = CatenaryBuild(spans=4)
    m = CatenaryModel(p, b)
    F, xp = [150.0], [90.0]
    u_static = m.static_solution(F, xp)
    m.step(3.0, F, xp)
    # every mode decays at least as exp(−α t / 2) = exp(−12) ≈ 6e-6 of the initial 5 cm offset
    np.testing.assert_allclose(m.dynamics.u, u_static, atol=1e-6)
    np.testing.assert_allclose(m.contact_z(), m.structure.x0[3 * 2 * 90 + 2] + u_static[3 * 2 * 90 + 2],
                               atol=1e-6)


def test_contact_point_interpolation_uses_shape_functions(seed_model):
    m = copy.deepcopy(seed_model)
    m.step(0.01, [200.0], [100.4])
    x = m.positions()
    i = 100                                  # 1 m elements: node i at X = i m
    z = x[3 * 2 * i + 2] * 0.6 + x[3 * 2 * (i + 1) + 2] * 0.4
    assert m.contact_z()[0] == pytest.approx(z, abs=1e-12)
    assert m.contact_z([100.0])[0] == pytest.approx(x[3 * 2 * i + 2], abs=1e-12)
    assert m.contact_y([0.0])[0] == pytest.approx(m.params.stagger, abs=1e-12)


def test_slack_dropper_carries_exactly_zero_force_and_model_goes_on():
    m = CatenaryModel(build=CatenaryBuild(spans=4))
    d_before = m.dropper_force()
    assert np.all(d_before > 0.0)
    seen_slack = 0
    for _ in range(300):
        m.step(0.001, [900.0], [75.0])        # a dropper is at X = 75 m
        seen_slack = max(seen_slack, m.slack_droppers())
        f = m.dropper_force()
        assert np.all(f >= 0.0)
    assert seen_slack >= 1
    slack = m.dropper_force() <= 0.0
    assert np.all(m.dropper_force()[slack] == 0.0)      # exactly zero, not small
    for _ in range(300):                                  # release: the model carries on
        m.step(0.002, [0.0], [75.0])
    assert np.all(np.isfinite(m.dynamics.u))


def _newton_run(full, tol, spans=3, n=150):
    m = CatenaryModel(CatenaryParams(full_newton=full, newton_tolerance=tol),
                      CatenaryBuild(spans=spans))
    z0 = m.contact_z([60.0])[0]
    out = []
    for k in range(n):
        m.step(0.001, [700.0], [60.0 + 0.083 * k], _wind(m))   # droppers go slack and back
        out.append(np.concatenate([m.contact_z() - z0, m.cw_dy()]))
    return np.array(out), m.counters()


def test_modified_newton_matches_full_newton():
    full, c_full = _newton_run(True, 1e-9)
    mod, c_mod = _newton_run(False, 1e-9)
    scale = np.max(np.abs(full))
    # default tolerance: a displacement error δ per step becomes a velocity error 2δ/h that the
    # dynamics carries on, so the runs differ by more than δ; the difference stays below 1e-4 of
    # the response, far under the time-discretisation error (ωh)²/12 ≈ 1e-3 at 20 Hz
    assert np.max(np.abs(mod - full)) < 1e-4 * scale
    assert c_mod["nlu"] <= 3 < c_full["nlu"]
    # tightening the tolerance converges to the same discrete solution (round-off level)
    tight, _ = _newton_run(False, 1e-12)
    assert np.max(np.abs(tight - full)) < 1e-8 * scale


def test_deepcopy_and_pickle_continue_bit_identically(seed_model):
    m = copy.deepcopy(seed_model)
    wind = _wind(m)
    for k in range(20):
        m.step(0.002, [600.0], [40.0 + 0.16 * k], wind)
    twin = copy.deepcopy(m)
    thawed = pickle.loads(pickle.dumps(m))
    outs = []
    for model in (m, twin, thawed):
        for k in range(20):
            model.step(0.002, [600.0], [44.0 + 0.16 * k], wind)
        outs.append(model.outputs())
    for other in outs[1:]:
        for key, val in outs[0].items():
            assert np.array_equal(np.asarray(val), np.asarray(other[key])), key
    assert np.array_equal(m.dynamics.u, thawed.dynamics.u)


def test_get_set_state_continues_bit_identically(seed_model):
    m = copy.deepcopy(seed_model)
    wind = _wind(m)
    m.step(0.02, [600.0], [40.0], wind)
    state = pickle.loads(pickle.dumps(m.get_state()))
    m.step(0.02, [650.0], [42.0], wind)
    first = m.outputs()
    m.set_state(state)
    m.step(0.02, [650.0], [42.0], wind)
    for key, val in first.items():
        assert np.array_equal(np.asarray(val), np.asarray(m.outputs()[key])), key
    other = copy.deepcopy(seed_model)             # a second instance with the same parameters
    other.set_state(state)
    other.step(0.02, [650.0], [42.0], wind)
    assert np.array_equal(other.dynamics.u, m.dynamics.u)


def test_step_size_must_be_a_multiple_of_the_internal_step(seed_model):
    m = copy.deepcopy(seed_model)
    with pytest.raises(InputError, match=r"integer multiple of `time_step` = 0.001 s"):
        m.step(0.0015)
    m.step(0.003 + 1e-13)
    assert m.n_steps == 3
    for _ in range(997):
        m.step(0.001)
    assert m.time == 1.0                     # integer step count, never accumulated


def test_nan_inputs_are_refused(seed_model):
    m = copy.deepcopy(seed_model)
    w = _wind(m)
    w[11, 1] = np.nan
    with pytest.raises(InputError, match=r"`wind_vy\[12\]` must be finite"):
        m.step(0.001, [100.0], [10.0], w)
    with pytest.raises(InputError, match=r"`contact_force\[1\]` must be finite"):
        m.step(0.001, [np.nan], [10.0])
    with pytest.raises(InputError, match=r"`pantograph_x\[1\]` must lie on the line"):
        m.step(0.001, [100.0], [-1.0])
    assert m.n_steps == 0


def test_non_convergence_raises_and_keeps_state():
    m = CatenaryModel(CatenaryParams(newton_max_iterations=1), CatenaryBuild(spans=2))
    with pytest.raises(ConvergenceError) as info:
        m.step(0.001, [3000.0], [25.0])
    assert info.value.t == pytest.approx(0.001)
    assert info.value.iterations == 1
    assert info.value.residual > 0.0
    assert m.n_steps == 0 and np.all(m.dynamics.u == 0.0)


def test_monitor_shapes(seed_model):
    m = seed_model
    b = m.build
    out = m.outputs()
    for key in ("cw_dy", "cw_dz", "mw_dy", "mw_dz"):
        assert out[key].shape == (b.wire_points,)
    assert out["support_uplift"].shape == (b.spans + 1,)
    assert out["dropper_force"].shape == out["dropper_length"].shape == (b.droppers,)
    assert out["contact_z"].shape == (b.pantographs,)
    assert isinstance(out["slack_droppers"], int)


def test_steady_crosswind_pushes_wires_downwind_and_zero_wind_does_nothing():
    p = CatenaryParams(rayleigh_alpha=8.0, rayleigh_beta=1e-3)
    m = CatenaryModel(p, CatenaryBuild(spans=3))
    u = m.static_solution(None, None, _wind(m, 20.0, 0.0))
    cw_y = u[1::6]
    assert cw_y.max() > 0.01                 # tens of mm of lateral deflection at 20 m/s
    assert cw_y.min() > -1e-6                # nowhere against the wind
    assert np.max(np.abs(m.static_solution(None, None, _wind(m, 0.0, 0.0)))) < 1e-9


def test_uplift_of_contact_wire_support_is_measured():
    p = CatenaryParams(rayleigh_alpha=8.0, rayleigh_beta=1e-3, time_step=0.005)
    m = CatenaryModel(p, CatenaryBuild(spans=4))
    m.step(2.0, [150.0], [100.0])            # support 2 is at X = 100 m
    up = m.support_uplift()
    assert up[0] == 0.0 and up[-1] == 0.0    # anchored ends
    assert up[2] > 0.01 and up[2] == up.max()


def test_first_frequencies_and_ea_effect():
    p = CatenaryParams()
    ff = first_frequencies(CatenaryModel(p))
    # contact wire lateral mode ≈ a string of equivalent mass m_eq on an elastic bed k_p made by
    # the droppers acting as pendulums (force/length): ω² = (π/L)² T_c/m_eq + k_p/m_eq;
    # 3 % covers the lateral coupling to the (counter-moving) messenger
    model = CatenaryModel(p)
    fo = model.formfound
    L = p.span_length
    m_eq = fo.contact_node_mass[1:-1].sum() / (10 * L)
    k_p = np.sum(fo.dropper_force[:5] / fo.dropper_installed_length[:5]) / L
    f_est = np.sqrt((np.pi / L) ** 2 * p.contact_tension / m_eq + k_p / m_eq) / (2 * np.pi)
    assert ff.lateral == pytest.approx(f_est, rel=0.03)
    stiff = first_frequencies(CatenaryModel(p.with_values(contact_ea=1.45e7, messenger_ea=1.45e7)))
    # the lateral mode is tension-governed: EA 1e6 → 1.45e7 N moves it by < 1 %
    assert stiff.lateral == pytest.approx(ff.lateral, rel=0.01)
    # the first vertical mode stretches the sagged wires (Irvine's λ² effect), so a stiffer EA
    # raises it: measured +5 % (catenary README §2, the row of the seed's tensile rigidity)
    assert 1.02 * ff.vertical < stiff.vertical < 1.10 * ff.vertical


def test_modes_table_against_seed_tables_3_to_5():
    rows = modes_table()
    assert [r["table"] for r in rows] == ["3"] + ["4"] * 5 + ["5"] * 5
    fam = lambda r, k: r["report"]["families"][k]  # noqa: E731
    for r in rows:
        # 10 spans with one half-wave each: every first family holds 10 modes, all computed
        for k in ("vertical", "lateral_contact", "lateral_messenger"):
            assert fam(r, k)["count"] == 10 and fam(r, k)["complete"]
        # the seed's vertical value lies inside our vertical band (fmus/catenary/README.md §5:
        # which mode of the band the seed calls first); lateral within 10 % (sanity, no target)
        v = fam(r, "vertical")
        assert v["lowest"] <= r["seed_vertical"] <= v["highest"]
        assert abs(r["lateral_diff"]) < 0.10 and abs(r["vertical_diff"]) < 0.2
        # the picked modes belong to their families
        assert r["report"]["vertical"]["frequency"] in [m["frequency"] for m in v["modes"]]
    # physics: the bands rise with the tension (Table 4) and fall with the span (Table 5)
    for k in ("vertical", "lateral_contact"):
        for edge in ("lowest", "highest"):
            t4 = [fam(r, k)[edge] for r in rows[1:6]]
            t5 = [fam(r, k)[edge] for r in rows[6:]]
            assert np.all(np.diff(t4) > 0) and np.all(np.diff(t5) < 0)
    # the two lateral families cross near r_t = 0.8 (flagged, mixed modes), not at r_t = 1
    crossing = {r["case"]: r["report"]["crossing"] for r in rows if r["table"] == "4"}
    assert crossing["r_t=0.8"] and not crossing["r_t=1"] and not crossing["r_t=1.2"]
    seed = rows[0]["report"]
    assert seed["lateral_family"] == "lateral_contact" and seed["lateral"]["contact_share"] > 0.75
    # the vertical family takes most of the mid-span's vertical flexibility
    assert fam(rows[0], "vertical")["participation_vertical"] > 0.5


def test_midspan_monitors_are_the_wire_at_the_middle_of_each_span():
    from ocsim_catenary import CatenaryBuild, CatenaryModel, CatenaryParams
    m = CatenaryModel(CatenaryParams(), CatenaryBuild(spans=3))
    np.testing.assert_allclose(m.midspan_x(), [25.0, 75.0, 125.0])
    z0 = m.contact_z(m.midspan_x()).copy()          # static equilibrium heights
    # a constant upward force at the middle of span 2 lifts it there most
    for _ in range(200):
        m.step(0.01, np.array([150.0]), np.array([75.0]))
    dz = m.midspan_cw_dz()
    assert dz[1] > 0 and dz[1] > dz[0] and dz[1] > dz[2]
    # the monitor is the height change of the wire there (same interpolation): exact
    np.testing.assert_allclose(dz, m.contact_z(m.midspan_x()) - z0, rtol=0, atol=1e-12)


def _pressed_run(time_step, n_steps, max_iterations):
    """2 spans, a 2000 N contact force moving at 80 m/s from x = 25 m (a kink far beyond any
    service load, so that a 5 ms step needs more than a few modified Newton iterations)."""
    m = CatenaryModel(CatenaryParams(time_step=time_step, newton_max_iterations=max_iterations),
                      CatenaryBuild(spans=2))
    for k in range(n_steps):
        m.step(time_step, [2000.0], [25.0 + 80.0 * time_step * k])
    return m


def test_a_step_that_does_not_converge_is_split_and_the_run_goes_on(monkeypatch):
    from ocsim_catenary import integrator
    # the step does not converge in 3 iterations at 5 ms: without splitting the run fails
    monkeypatch.setattr(integrator, "MAX_STEP_SPLITS", 0)
    with pytest.raises(ConvergenceError, match="did not converge in 3 iterations"):
        _pressed_run(0.005, 40, 3)
    monkeypatch.undo()
    split = _pressed_run(0.005, 40, 3)
    assert split.n_steps == 40 and split.time == 0.2       # the step count stays the 5 ms grid
    converged = _pressed_run(0.005, 40, 25)                 # every step converged at 5 ms
    fine = _pressed_run(0.000625, 320, 25)                  # 5 ms / 8: the time-converged answer
    err_split = np.max(np.abs(split.dynamics.u - fine.dynamics.u))
    err_h = np.max(np.abs(converged.dynamics.u - fine.dynamics.u))
    # the split steps are shorter than 5 ms: at least as close to the fine answer
    assert 0.0 < err_split <= err_h


def test_a_step_that_fails_even_when_split_names_what_was_tried():
    m = CatenaryModel(CatenaryParams(newton_max_iterations=1), CatenaryBuild(spans=2))
    with pytest.raises(ConvergenceError, match=r"also with the step split into 8 sub-steps"):
        m.step(0.001, [3000.0], [25.0])
    assert m.n_steps == 0 and np.all(m.dynamics.u == 0.0)


def test_contact_load_of_few_pantographs_equals_the_array_form_bit_for_bit():
    # the scalar path (<= 4 pantographs) against shape_weights + np.add.at, at random
    # positions, at the nodes, at the ends, and two pantographs on one element
    from ocsim_catenary.elements import shape_weights

    p = PARAMETER_SETS["en50318-2002"].with_values(element_length=0.5)
    m = CatenaryModel(p, build_for(p, spans=2, wind_points_per_span=5, pantographs=2))
    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(0.0, m.line_length, 400), m.x_nodes[::7],
                         [0.0, m.line_length]])
    pairs = [np.array([a, b]) for a, b in zip(xs[:-1], xs[1:])] + [np.full(2, m.x_nodes[5])]
    for x in pairs:
        f = rng.uniform(-50.0, 400.0, 2)
        i, xi = shape_weights(m.x_nodes, x)
        ref = m.structure.f_const.copy()
        np.add.at(ref, 3 * m._ic[i] + 2, f * (1.0 - xi))
        np.add.at(ref, 3 * m._ic[i + 1] + 2, f * xi)
        assert np.array_equal(m._contact_load(f, x), ref), x


def _moved_model():
    """The EN 50318 line on the fast path after 40 steps of a moving 150 N force under a
    crosswind: every output non-trivial."""
    p = PARAMETER_SETS["en50318-2002"].with_values(element_length=0.5, solver="fast",
                                                   time_step=0.0005)
    m = CatenaryModel(p, build_for(p, spans=3, wind_points_per_span=5, pantographs=1))
    w = _wind(m, vy=15.0, vz=2.0)
    for k in range(40):
        m.step(0.0005, [150.0], [20.0 + 0.04 * k], w)
    return m


def test_cached_weights_of_the_fixed_monitor_points_equal_shape_weights_bit_for_bit():
    # the wire monitors at the W points and at mid-span take cached node DOFs and weights;
    # the same interpolation from shape_weights at every call gives the same bits
    from ocsim_catenary.elements import shape_weights

    m = _moved_model()
    u = m.dynamics.u
    for x, getters in ((m.x_points, {(0, 1): m.cw_dy, (0, 2): m.cw_dz, (1, 1): m.mw_dy,
                                     (1, 2): m.mw_dz}),
                       (m.midspan_x(), {(0, 1): m.midspan_cw_dy, (0, 2): m.midspan_cw_dz})):
        i, xi = shape_weights(m.x_nodes, x)
        for (wire, comp), get in getters.items():
            vals = u[3 * (m._ic if wire == 0 else m._im) + comp]
            ref = vals[i] * (1.0 - xi) + vals[i + 1] * xi
            assert np.array_equal(get(), ref), (wire, comp)
            assert np.array_equal(m._wire_interp(u, wire, comp, x), ref)   # uncached path
    assert np.any(m.midspan_cw_dy() != 0.0)


def test_outputs_written_into_given_arrays_equal_new_ones():
    m = _moved_model()
    out = (np.full(1, np.nan), np.full(1, np.nan), np.full(1, np.nan))
    assert m.contact_outputs(out=out) is out
    for a, b in zip(out, m.contact_outputs()):
        assert np.array_equal(a, b)
    assert np.array_equal(m.contact_outputs()[0], m.contact_z())
    up = m.support_uplift()
    assert np.array_equal(up, m.dynamics.u[m._sup_dof])
    up[0] = 99.0                                     # a new array, not a view of the state
    assert not np.shares_memory(up, m.dynamics.u) and m.support_uplift()[0] != 99.0
    force = m.dropper_force()
    assert np.all(force >= 0.0)                      # tension only: zeros are the slack ones
    assert m.slack_droppers(force) == m.slack_droppers() == int(np.sum(force <= 0.0))


def test_slack_count_is_of_the_forces_not_of_the_fast_solvers_slack_set():
    # a taut dropper (total force with its damping > 0) whose elastic force is <= 0 reads 0
    # and counts as slack: the output counts forces <= 0, whatever the solver's active set
    m = _moved_model()
    d = m.dynamics
    d._slack = np.zeros_like(d._slack)
    assert m.slack_droppers() == int(np.sum(m.dropper_force() <= 0.0))
    d._slack[:2] = True
    force = m.dropper_force()
    assert np.all(force[:2] == 0.0) and m.slack_droppers() == int(np.sum(force <= 0.0))


@pytest.mark.parametrize("entry, value, message", [
    ((3, 1), np.nan, r"^input `wind_vy\[4\]` must be finite, got nan$"),
    ((5, 2), -np.inf, r"^input `wind_vz\[6\]` must be finite, got -inf$"),
    ((0, 0), 250.0, r"^`wind_vx\[1\]` = 250.0 m/s is outside the allowed range"),
    ((7, 1), -200.5, r"^`wind_vy\[8\]` = -200.5 m/s is outside the allowed range"),
])
def test_wind_rules_name_the_first_bad_entry(seed_model, entry, value, message):
    # the check of the common case is one test of the largest magnitude; a wind that fails
    # it is searched for the entry to name: the first non-finite one, else the first out
    # of range (a non-finite entry after an out-of-range one is still named first)
    m = copy.deepcopy(seed_model)
    w = _wind(m)
    w[entry] = value
    if np.isfinite(value):
        w[-1, 2] = 300.0               # a later entry out of range too: the first is named
    else:
        w[0, 0] = 500.0                # an earlier entry out of range: non-finite comes first
    with pytest.raises(InputError, match=message):
        m.step(0.001, [100.0], [10.0], w)
    with pytest.raises(InputError, match=message):
        m.check_inputs([100.0], [10.0], w)
    assert m.n_steps == 0
    with pytest.raises(InputError, match=r"`wind_v` must have shape"):
        m.check_inputs([100.0], [10.0], w[:-1])


def test_wind_at_the_range_limit_is_taken_and_zero_or_disabled_wind_is_none(seed_model):
    m = copy.deepcopy(seed_model)
    w = _wind(m)
    w[2, 1] = -200.0                   # the bound itself is allowed (inclusive)
    f, x, taken = m._check_inputs([100.0], [10.0], w)
    assert taken is not None and np.array_equal(taken, w)
    assert m._check_inputs([100.0], [10.0], np.zeros_like(w))[2] is None
    assert m._check_inputs([100.0], [10.0], -0.0 * w)[2] is None
    off = CatenaryModel(CatenaryParams(wind_enabled=False))
    assert off._check_inputs([100.0], [10.0], w)[2] is None
    with pytest.raises(InputError, match=r"`contact_force\[1\]` must be finite"):
        m.check_inputs([np.nan], [10.0], w)          # the contact rules come first
