"""Starting a wind run in the static equilibrium under the wind (no start-up swing).

Glossary: U the steady lateral wind [m/s]; u_y lateral displacement of the contact wire at
mid-span [m]; the lateral modes have ~0.3 % damping, so a suddenly applied wind makes the line
swing around its wind equilibrium for minutes; started in that equilibrium it stays there.
"""
import numpy as np
import pytest

from ocsim_catenary import CatenaryBuild, CatenaryError, CatenaryModel, CatenaryParams


def _steady_wind(model, speed):
    w = np.zeros((model.build.wind_points, 3))
    w[:, 1] = speed
    return w


def test_start_in_wind_equilibrium_stays_there():
    b = CatenaryBuild(spans=3)
    m = CatenaryModel(CatenaryParams(), b)
    w = _steady_wind(m, 20.0)
    assert m.start_in_wind_equilibrium(w)
    y0 = m.midspan_cw_dy().copy()
    assert np.all(y0 > 0.005)                 # the wind pushes the wire sideways (+Y)
    ys = []
    for _ in range(100):
        m.step(0.01, wind_v=w)
        ys.append(m.midspan_cw_dy().copy())
    # at rest in equilibrium: it stays within 1 % of the deflection (the static solve uses the
    # drag at zero wire velocity and the reference geometry, the dynamics the deflected one)
    assert np.max(np.abs(np.array(ys) - y0)) < 0.01 * np.max(y0)


def test_suddenly_applied_wind_swings_by_about_the_deflection():
    b = CatenaryBuild(spans=3)
    m = CatenaryModel(CatenaryParams(), b)
    ref = CatenaryModel(CatenaryParams(), b)
    w = _steady_wind(m, 20.0)
    ref.start_in_wind_equilibrium(w)
    y_eq = ref.midspan_cw_dy()
    ys = []
    for _ in range(150):
        m.step(0.01, wind_v=w)
        ys.append(m.midspan_cw_dy().copy())
    # a step load overshoots its static deflection (up to twice it for an undamped mode)
    assert np.max(np.array(ys)[:, 1]) > 1.3 * y_eq[1]


def test_zero_wind_changes_nothing_and_only_at_time_zero():
    m = CatenaryModel(CatenaryParams(), CatenaryBuild(spans=2))
    assert not m.start_in_wind_equilibrium(np.zeros((m.build.wind_points, 3)))
    assert np.all(m.dynamics.u == 0.0)
    m.step(0.001)
    with pytest.raises(CatenaryError, match="only be the initial state"):
        m.start_in_wind_equilibrium(_steady_wind(m, 10.0))


def test_reference_wind_equilibrium_converges_on_a_fine_mesh():
    """The reference path's static solve on the seed line (10 spans, 500 m) at 0.0625 m under
    a 20 m/s wind: its residual stalls at the round-off of the element forces (2.2–2.7e-6 N,
    above the old fixed 1e-7 N, which made it fail after 60 iterations); it must converge, to
    a residual within the floor, and the displacement must agree with the 0.125 m mesh's
    lateral deflection at mid-span (the discretisation of a static sag: ≤ 0.1 %)."""
    from ocsim_catenary.integrator import residual_floor
    b = CatenaryBuild(spans=10)
    fine = CatenaryModel(CatenaryParams(element_length=0.0625, solver="nonlinear"), b)
    coarse = CatenaryModel(CatenaryParams(element_length=0.125, solver="nonlinear"), b)
    w = _steady_wind(fine, 20.0)
    for m in (fine, coarse):
        assert m.start_in_wind_equilibrium(w)
    d = fine.dynamics
    s = d.s
    f_tot = s.aero_force(s.x0, np.zeros(s.n_dof), s.wind_at_elements(w)) + s.f_const
    r = s.internal_force(s.x0 + d.u)[0] - f_tot
    r[~s.free] = 0.0
    floor = residual_floor(d._constrain(s.tangent(s.x0 + d.u)), s.x0 + d.u)
    assert 1e-7 < floor < 1e-4                      # the 1e-7 N rule alone is below round-off
    assert np.max(np.abs(r)) <= floor
    y_fine, y_coarse = fine.midspan_cw_dy(), coarse.midspan_cw_dy()
    assert np.all(y_fine > 0.005)
    np.testing.assert_allclose(y_fine, y_coarse, rtol=1e-3)
