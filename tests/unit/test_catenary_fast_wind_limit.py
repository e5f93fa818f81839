"""The fast catenary path under strong wind (fmus/catenary/README.md §6.4, issue 10): its
measured validity, the relaxed fallback of the step, and the error of a failed wind start.

Glossary
    U           the wind FMU's `mean_speed` [m/s] (log law, at 5.3 m), γ the deflection
                angle, α0 = 20° the attack angle (ocsim_wind's defaults but U)
    peak        the largest |v| at the wind points (:func:`ranges.peak_wind_speed`)
    plain step  the fast step as shipped (compiled kernel, the fixed point on K0, the slack
                set decided with the previous iterate's elongation)
    fallback    the same step redone in numpy, under-relaxed, the slack set decided with each
                iterate's exact elongation (:data:`linear_dynamics.FALLBACK_RELAXATION`)
The seed catenary is 10 spans of 50 m at 0.25 m / 0.5 ms (scenarios/wind_pantograph_300.toml).
"""
import numpy as np
import pytest

from ocsim_catenary import CatenaryBuild, CatenaryModel, CatenaryParams, ranges
from ocsim_catenary.errors import ConvergenceError
from ocsim_wind import WindBuild, WindField, WindParams

SEED_BUILD = CatenaryBuild(spans=10, droppers_per_span=5, wind_points_per_span=5)


def _wind(speed, gamma=90.0, turbulence=False, seed=1):
    """[m/s] the wind field's velocity at t = 0, (N, 3), on the seed layout."""
    field = WindField(WindParams(mean_speed=speed, deflection_angle=gamma,
                                 turbulence=turbulence, seed=seed),
                      WindBuild(spans=10, wind_points_per_span=5))
    return field.velocity(0.0)


def _model(solver="fast"):
    return CatenaryModel(CatenaryParams(solver=solver, element_length=0.25, time_step=0.0005),
                         SEED_BUILD)


def test_the_start_limit_lies_between_the_measured_peak_speeds():
    """36.8 m/s sits above the highest passing peak (turbulent U = 25, seed 2: 36.65 m/s) and
    below the lowest failing one (steady 35 m/s: 36.98 m/s); turbulent U = 25, seed 3 has a
    40.6 m/s gust (fails)."""
    lim = ranges.FAST_WIND_START_LIMIT.high
    assert 36.6 < ranges.peak_wind_speed(_wind(25.0, turbulence=True, seed=2)) < lim
    assert lim < ranges.peak_wind_speed(_wind(35.0)) < 37.0
    assert ranges.peak_wind_speed(_wind(25.0, turbulence=True, seed=3)) > 40.0


def test_static_wind_start_converges_below_the_limit_to_the_reference_equilibrium():
    w = _wind(30.0)                                  # steady, peak 31.7 m/s: passes
    fast, ref = _model("fast"), _model("nonlinear")
    assert fast.start_in_wind_equilibrium(w) and ref.start_in_wind_equilibrium(w)
    y, z = fast.midspan_cw_dy(), fast.midspan_cw_dz()
    assert y[4] == pytest.approx(0.0911, abs=2e-4)     # measured 91.11 mm, both paths
    np.testing.assert_allclose(y, ref.midspan_cw_dy(), rtol=1e-6)
    np.testing.assert_allclose(z, ref.midspan_cw_dz(), rtol=1e-6)


def test_where_the_fixed_point_fails_the_static_start_falls_back_to_the_reference_newton():
    """Steady 35 m/s (peak 37.0 m/s): the fast static fixed point cycles between slack sets
    (measured); the fast path then takes the reference's Newton on the same structure and
    starts in the same equilibrium as the reference path."""
    w = _wind(35.0)
    lin = _model("fast").dynamics
    with pytest.raises(ConvergenceError, match="did not converge in 60 iterations"):
        _fixed_point_only(lin, w)                # the fixed point alone fails here
    fast, ref = _model("fast"), _model("nonlinear")
    assert fast.start_in_wind_equilibrium(w) and ref.start_in_wind_equilibrium(w)
    np.testing.assert_allclose(fast.midspan_cw_dy(), ref.midspan_cw_dy(), rtol=1e-6)
    np.testing.assert_allclose(fast.midspan_cw_dz(), ref.midspan_cw_dz(), rtol=1e-6)


def _failing_newton(self, *args, **kwargs):
    """Stands in for the reference's static solve: fails at once."""
    raise ConvergenceError("reference Newton made to fail (test)", 0.0, 0, float("nan"))


def _fixed_point_only(lin, w):
    """The fast static solve with its fallback made to fail: raises the fixed point's own
    ConvergenceError wrapped with the fallback's."""
    from ocsim_catenary import integrator

    original = integrator.Dynamics.static_solve
    integrator.Dynamics.static_solve = _failing_newton
    try:
        lin.static_solve(lin.s.f_const, w)
    finally:
        integrator.Dynamics.static_solve = original


def test_a_failed_static_wind_start_names_the_speed_the_limit_and_the_remedy(monkeypatch):
    """Both the fixed point and the reference's Newton failing (the Newton made to fail here:
    at a speed where it really fails, 10 spans at 0.25 m take minutes to give up): the error
    says why and what to do, and the state is left as it was."""
    from ocsim_catenary import integrator

    monkeypatch.setattr(integrator.Dynamics, "static_solve", _failing_newton)
    m = _model("fast")
    with pytest.raises(ConvergenceError) as info:
        m.start_in_wind_equilibrium(_wind(35.0))
    text = str(info.value)
    assert text.startswith("static solve of the fast solver did not converge in 60 iterations, "
                           "nor the reference's Newton on the same structure (reference Newton "
                           "made to fail (test))")
    assert "peak wind speed 37.0 m/s is above the fast solver's measured limit of the " \
           "static wind start's fixed point, 36.8 m/s" in text
    assert "`wind_static_start` = false" in text
    assert m.n_steps == 0 and not np.any(m.dynamics.u)


def test_at_70_m_s_the_plain_step_cycles_and_the_fallback_converges_to_the_reference():
    """U = 70 m/s (the top of the wind FMU's range), steady, γ = 90°, from rest: the plain
    step fails at t = 0.2255 s (measured; 18 -> 34 slack droppers, after 0.2 s of plain steps);
    the fallback takes that step and the run continues; at 0.3 s the mid-span displacements equal the reference's
    (measured over 0.5 s: dy and dz statistics within 2e-5)."""
    w = _wind(70.0)
    fast = _model("fast")
    d = fast.dynamics
    fast.step(0.2, wind_v=w)                         # 400 steps, all plain
    assert d.fallback_steps == 0
    fast.step(0.1, wind_v=w)                         # the plain fixed point cycles in here
    assert d.fallback_steps >= 1 and fast.n_steps == 600
    # a step the fallback took fails on the plain path (the cycle), from the same state
    fast2 = _model("fast")
    fast2.step(0.2, wind_v=w)
    load = fast2._contact_load(fast2.contact_force, fast2.pantograph_x)
    wel = fast2.dynamics.element_wind(w)
    with pytest.raises(ConvergenceError, match="fast solver did not converge in 25 iterations"):
        for _ in range(200):
            fast2.dynamics.compiled.step(fast2.dynamics, load, wel)
    ref = _model("nonlinear")
    ref.step(0.3, wind_v=w)
    for got, want in ((fast.midspan_cw_dy(), ref.midspan_cw_dy()),
                      (fast.midspan_cw_dz(), ref.midspan_cw_dz())):
        assert np.max(np.abs(want)) > 0.1                  # the wire has moved by > 10 cm
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-3 * np.max(np.abs(want)))


def test_the_fallback_is_not_taken_at_the_shipped_wind():
    """U = 20 m/s turbulent, the shipped seed cases' wind: 0.2 s of plain steps (measured: no
    fallback in 2 s either)."""
    m = _model("fast")
    w = _wind(20.0, gamma=80.0, turbulence=True)
    assert m.start_in_wind_equilibrium(w)
    m.step(0.2, wind_v=w)
    assert m.dynamics.fallback_steps == 0


def test_a_step_failure_under_wind_carries_the_speed():
    w = _wind(40.0)
    e = ranges.fast_wind_failure(ConvergenceError("fast solver did not converge", 0.5, 25,
                                                  2e-4), w, at_start=False)
    assert type(e) is ConvergenceError and (e.t, e.iterations, e.residual) == (0.5, 25, 2e-4)
    assert str(e).startswith("fast solver did not converge; the peak wind speed is "
                             f"{ranges.peak_wind_speed(w):.1f} m/s")
    assert '`solver` = "nonlinear"' in str(e)
