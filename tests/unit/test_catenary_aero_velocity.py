"""The fast path's ``aero_velocity`` (fmus/catenary/README.md §6.3): the aerodynamic force at
every fixed-point iterate's wire velocity (``iterate``, the implicit coupling) or once per step
at the predictor's velocity (``predictor``, the aerodynamic damping explicit).

Glossary
    v_it      the wire velocity of an iterate, w + c_u u (w from the HHT-α prediction)
    v_pred    the predictor's velocity, v_n + h(1 − γ) a_n + hγ a_n (a_{n+1} = a_n)
    iterates  fixed-point iterates of a step (``nfev`` of the fast path counts them)
"""

import numpy as np
import pytest

from catenary_model import ParameterError, get_parameter_set
from test_catenary_fast import _drive, _en_model


def _wind():
    w = np.zeros((2 * 16, 3))            # the 3-span build's 2·16 wind points
    w[:, 1], w[:, 2] = 20.0, 2.0
    return w


def test_aero_velocity_is_validated_with_a_suggestion():
    assert get_parameter_set("seed-2018").aero_velocity == "predictor"       # the default
    with pytest.raises(ParameterError, match=r"`aero_velocity` must be one of iterate, "
                                             r"predictor, got 'predicter' \(did you mean "
                                             r"`predictor`\?\)"):
        get_parameter_set("seed-2018").with_values(aero_velocity="predicter")


def test_the_kernel_codes_are_the_kernels():
    from catenary_model.kernel_loader import load_kernels
    from catenary_model.linear_dynamics import AERO_MODES

    k = load_kernels()
    assert AERO_MODES == {"iterate": k.AERO_ITERATE, "predictor": k.AERO_PREDICTOR}
    assert k.NO_WIND == 0 not in AERO_MODES.values()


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
