"""The fast path's ``aero_velocity`` (fmus/catenary/README.md §6.3, §6.6): the aerodynamic
force at every fixed-point iterate's wire velocity (``iterate``, the implicit coupling), once
per step at the predictor's velocity (``predictor``, the aerodynamic damping explicit), or at
the predictor's velocity from a per-element linearisation in the relative wind made whenever
the element wind changes (``linear``).

Glossary
    v_it      the wire velocity of an iterate, w + c_u u (w from the HHT-α prediction)
    v_pred    the predictor's velocity, v_n + h(1 − γ) a_n + hγ a_n (a_{n+1} = a_n)
    iterates  fixed-point iterates of a step (``nfev`` of the fast path counts them)
    lin       the linearisation (E, 8) per wind element: (w_y', w_z), (F_y', F_z) and the
              Jacobian ∂(F_y', F_z)/∂(w_y', w_z) (``aerodynamics.AERO_LIN_COLUMNS``)
    hold      steps over which the wind input is held (the wind FMU's step: 10 of 0.5 ms)
"""

import copy
import pickle

import numpy as np
import pytest

from ocsim_catenary import ParameterError, get_parameter_set
from test_catenary_fast import _drive, _en_model


def _wind():
    w = np.zeros((2 * 16, 3))            # the 3-span build's 2·16 wind points
    w[:, 1], w[:, 2] = 20.0, 2.0
    return w


def test_aero_velocity_is_validated_with_a_suggestion():
    assert get_parameter_set("seed-2018").aero_velocity == "predictor"       # the default
    with pytest.raises(ParameterError, match=r"`aero_velocity` must be one of iterate, "
                                             r"predictor, linear, got 'predicter' \(did you mean "
                                             r"`predictor`\?\)"):
        get_parameter_set("seed-2018").with_values(aero_velocity="predicter")


def test_the_kernel_codes_are_the_kernels():
    from ocsim_catenary.kernel_loader import load_kernels
    from ocsim_catenary.linear_dynamics import AERO_MODES

    from ocsim_catenary.aerodynamics import AERO_LIN_COLUMNS

    k = load_kernels()
    assert AERO_MODES == {"iterate": k.AERO_ITERATE, "predictor": k.AERO_PREDICTOR,
                          "linear": k.AERO_LINEAR}
    assert k.NO_WIND == 0 not in AERO_MODES.values()
    assert k.LIN_COLUMNS == AERO_LIN_COLUMNS == k.LIN_J + 4


def test_predictor_evaluates_the_aero_force_once_per_step():
    counts = {}
    for mode in ("iterate", "predictor"):
        model = _en_model("fast", kernel="numpy", aero_velocity=mode)
        s = model.structure
        calls = [0]
        aero = s.aero_force

        def counted(*args, _aero=aero, _calls=calls):
            _calls[0] += 1
            return _aero(*args)

        s.aero_force = counted
        nfev0 = model.counters()["nfev"]
        _drive(model, 50, _wind())
        counts[mode] = (calls[0], model.counters()["nfev"] - nfev0, model.dynamics.n_steps)
    calls, nfev, steps = counts["iterate"]
    assert calls == nfev > steps            # one evaluation per iterate, ≥ 2 iterates a step
    calls, nfev, steps = counts["predictor"]
    assert calls == steps == 100 and nfev > steps     # 50 steps of 1 ms, 0.5 ms inside


def test_predictor_is_the_iterated_answer_to_a_small_fraction():
    """400 ± 200 N at 300 km/h with droppers slackening in a 20 m/s cross wind: the explicit
    aerodynamic damping moves the response by a tiny fraction of it (measured: contact height
    6e-7, lateral displacement 2e-7 of their ranges), far below the mesh's own error (1e-2)."""
    it = _en_model("fast", aero_velocity="iterate")
    pr = _en_model("fast", aero_velocity="predictor")
    z_it, s_it = _drive(it, 300, _wind())
    z_pr, s_pr = _drive(pr, 300, _wind())
    assert np.max(np.abs(z_pr - z_it)) <= 1e-5 * np.ptp(z_it)
    dy = it.cw_dy()
    assert np.max(np.abs(pr.cw_dy() - dy)) <= 1e-5 * np.max(np.abs(dy))
    assert np.count_nonzero(s_pr != s_it) <= 0.02 * s_it.size
    assert not np.array_equal(z_pr, z_it)         # the option does change the step


def test_without_wind_the_option_changes_nothing():
    z_it, _ = _drive(_en_model("fast", aero_velocity="iterate"), 100)
    z_pr, _ = _drive(_en_model("fast", aero_velocity="predictor"), 100)
    assert z_pr.tolist() == z_it.tolist()


# -- aero_velocity = "linear" (catenary README §6.6) -------------------------------------------

def _held_wind(k, hold=5):
    """The 3-span build's wind at _drive-style call k (1 ms, two 0.5 ms steps), changed every
    ``hold`` calls as the wind FMU holds it: ≈ 20 m/s lateral, 2 m/s up, ± 2 m/s along the
    line and in time."""
    kk = hold * (k // hold)
    w = _wind()
    return w + 2.0 * np.sin(2 * np.pi * 2.0 * kk * 1e-3 + 0.7 * np.arange(w.shape[0]))[:, None]


def _drive_held(model, n, k0=0):
    """400 ± 200 N at 300 km/h (as test_catenary_fast._drive) under :func:`_held_wind`."""
    z, dy = [], []
    for k in range(k0, k0 + n):
        model.step(0.001, np.array([400.0 + 200.0 * np.sin(2 * np.pi * 8 * k * 1e-3)]),
                   np.array([20.0 + 83.3 * k * 1e-3]), _held_wind(k))
        z.append(model.contact_z()[0])
        dy.append(model.cw_dy().copy())
    return np.array(z), np.array(dy)


def test_linear_linearises_only_when_the_wind_changes():
    model = _en_model("fast", kernel="numpy", aero_velocity="linear")
    s = model.structure
    calls = {"full": 0, "linear": 0}
    full, lin = s.aero_linearisation, s.aero_force_linear

    def counted_full(*args):
        calls["full"] += 1
        return full(*args)

    def counted_linear(*args):
        calls["linear"] += 1
        return lin(*args)

    s.aero_linearisation, s.aero_force_linear = counted_full, counted_linear
    _drive_held(model, 50)
    # 50 calls of 2 steps, the wind changed every 5 calls: 10 linearisations, 90 linear steps
    assert calls == {"full": 10, "linear": 90}


def test_the_linearisation_is_the_force_and_its_jacobian():
    """Numpy: the force of a linearisation is aero_force's; its Jacobian the central
    difference of the element forces (a perturbation of 1e-5 m/s: truncation ~1e-10, rounding
    ~1e-11 of the Jacobian; an element whose attack angle is within 1e-3° of a table node, where
    the slope jumps, is left out). Compiled: the same linearisation to round-off."""
    from ocsim_catenary.kernel_loader import load_kernels

    model = _en_model("fast", aero_velocity="linear")
    _drive_held(model, 20)
    d, s = model.dynamics, model.structure
    wind = s.wind_at_elements(_held_wind(20))
    rng = np.random.default_rng(1)
    v = d.v + rng.normal(0.0, 0.5, d.v.size)           # wire velocities up to ~1.5 m/s
    f, lin = s.aero_linearisation(v, wind)
    np.testing.assert_allclose(f, s.aero_force(s.x0, v, wind), rtol=0,
                               atol=1e-13 * np.max(np.abs(f)))
    ny = s.aero_layout.ny
    dw = 1e-5
    jac = np.empty((lin.shape[0], 2, 2))
    for c, shift in enumerate((dw * ny, dw * np.eye(3)[2])):
        plus = s.aero_linearisation(v, wind + shift)[1]
        minus = s.aero_linearisation(v, wind - shift)[1]
        jac[:, :, c] = (plus[:, 2:4] - minus[:, 2:4]) / (2 * dw)
    alpha = np.degrees(np.arctan2(lin[:, 1], np.abs(lin[:, 0])))
    nodes = np.concatenate([g.table.alpha_deg for g in s.aero_groups])
    smooth = np.min(np.abs(alpha[:, None] - nodes[None, :]), axis=1) > 1e-3
    assert smooth.mean() > 0.95
    scale = np.max(np.abs(lin[:, 4:]))
    np.testing.assert_allclose(lin[smooth, 4:], jac[smooth].reshape(-1, 4), rtol=0,
                               atol=1e-7 * scale)
    k = load_kernels()
    kd = d.compiled.data
    fc = np.empty_like(f)
    lc = np.empty_like(lin)
    k.aero_linearise(v, np.ascontiguousarray(wind), *[kd[x] for x in (
        "w_a", "w_b", "w_ny", "w_half_coef", "w_group", "t_alpha", "t_cd", "t_cl", "t_off",
        "t_const", "s_speed", "s_cd", "s_off", "s_ref")], fc, lc)
    np.testing.assert_allclose(fc, f, rtol=0, atol=1e-13 * np.max(np.abs(f)))
    assert np.all(np.abs(lc - lin) <= 1e-13 * np.max(np.abs(lin), axis=0))
    # at the linearisation's own velocity the linear force is the force
    np.testing.assert_allclose(s.aero_force_linear(v, wind, lin), f, rtol=0,
                               atol=1e-13 * np.max(np.abs(f)))


def test_linear_compiled_kernel_gives_the_numpy_trajectory():
    compiled = _en_model("fast", kernel="compiled", aero_velocity="linear")
    numpy_ = _en_model("fast", kernel="numpy", aero_velocity="linear")
    zc, dyc = _drive_held(compiled, 200)
    zn, dyn = _drive_held(numpy_, 200)
    # the same equations in another summation order: round-off (measured 1.6e-12 of the
    # contact height's range, 2.4e-12 of the lateral displacement, 4e-12 in the linearisation)
    assert np.max(np.abs(zc - zn)) <= 1e-10 * np.ptp(zn)
    assert np.max(np.abs(dyc - dyn)) <= 1e-10 * np.max(np.abs(dyn))
    assert compiled.counters() == numpy_.counters()
    cd, nd = compiled.dynamics, numpy_.dynamics
    assert np.array_equal(cd._aero_lin_wind, nd._aero_lin_wind)
    assert np.all(np.abs(cd._aero_lin - nd._aero_lin)
                  <= 1e-10 * np.max(np.abs(nd._aero_lin), axis=0))


def test_linear_is_the_predictor_answer_to_a_small_fraction():
    """Between the wind's updates only the wire velocity moves the relative wind (≲ 1 m/s
    against 20): the linearisation's error is second order in it. Measured on this start from
    rest (a suddenly applied wind, the wire swinging): contact height 5.4e-6, lateral
    displacement 7.0e-5 of their ranges from predictor (iterate: 1.5e-6, 2.6e-6); the force
    held over the wind's hold instead (the Jacobian 0) moves them by 1.1e-4 and 5.1e-4, so the
    bounds also say that the Jacobian is right."""
    pr = _en_model("fast", aero_velocity="predictor")
    li = _en_model("fast", aero_velocity="linear")
    z_pr, dy_pr = _drive_held(pr, 300)
    z_li, dy_li = _drive_held(li, 300)
    assert np.max(np.abs(z_li - z_pr)) <= 2e-5 * np.ptp(z_pr)
    assert np.max(np.abs(dy_li - dy_pr)) <= 1.5e-4 * np.ptp(dy_pr)
    assert not np.array_equal(z_li, z_pr)         # the option does change the step


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_linear_state_round_trips_with_its_linearisation(kernel):
    """The linearisation is state: a state taken between two wind updates (the linearisation
    in use), restored after the model has gone on (and re-linearised), continues as if it had
    not been saved; so do a deep copy and a pickled copy. Without it the next step
    re-linearises at another velocity: another trajectory (the state is needed)."""
    model = _en_model("fast", kernel=kernel, aero_velocity="linear")
    _drive_held(model, 12)                    # 2 calls into a hold of 5
    state = model.get_state()
    twin = copy.deepcopy(model)
    restored = pickle.loads(pickle.dumps(model))
    z1, _ = _drive_held(model, 20, 12)
    model.set_state(state)
    z2, _ = _drive_held(model, 20, 12)
    z3, _ = _drive_held(twin, 20, 12)
    z4, _ = _drive_held(restored, 20, 12)
    for z in (z2, z3, z4):
        assert np.array_equal(z, z1)
    other = _en_model("fast", kernel=kernel, aero_velocity="linear")
    other.set_state(state)
    z5, _ = _drive_held(other, 20, 12)
    assert np.array_equal(z5, z1)
    bare = _en_model("fast", kernel=kernel, aero_velocity="linear")
    bare.set_state({**state, "dynamics": {k: v for k, v in state["dynamics"].items()
                                          if not k.startswith("_aero_lin")}})
    z6, _ = _drive_held(bare, 20, 12)
    assert not np.array_equal(z6, z1)


def test_a_state_set_from_outside_drops_the_linearisation():
    model = _en_model("fast", aero_velocity="linear")
    _drive_held(model, 3)
    d = model.dynamics
    assert d._aero_lin.shape[0] > 0
    d.reset_after_state_change(model.external_load(), _held_wind(3))
    assert d._aero_lin.shape[0] == 0 == d._aero_lin_wind.shape[0]
