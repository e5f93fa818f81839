"""Aerodynamic force of a wire element (seed eqs. 11–15 with the SPEC §6 corrections).

Symbol glossary
---------------
ρ [kg/m3] air density; D [m] diameter; L_e [m] element length; c = ½ρ D L_e [kg/m]
U [m/s] wind speed; v [m/s] wire velocity; w = U − v relative wind
α [deg] attack angle of the relative wind; C_D, C_L drag and lift coefficients
δ [rad] stagger (plan) angle of the element; y' = (−sin δ, cos δ, 0) its lateral axis
"""

import numpy as np
import pytest

from ocsim_catenary.aerodynamics import element_aero_forces, load_table

rho, D, Le = 1.225, 0.0129, 1.0
c = 0.5 * rho * D * Le
NY = np.array([[0.0, 1.0, 0.0]])


def test_round_cylinder_pure_drag_scales_with_u_squared_d_l():
    t = load_table("round_cylinder")
    for U in (5.0, 10.0, 20.0):
        f, alpha = element_aero_forces(np.array([[0.0, U, 0.0]]), NY, np.array([c]), t)
        # ½ ρ U² D L C_D (SPEC §6 reading of eq. 11), C_D = 1.2, no lift; exact arithmetic
        np.testing.assert_allclose(f[0], [0.0, c * U ** 2 * 1.2, 0.0], rtol=1e-14)
        assert alpha[0] == 0.0


def test_relative_velocity_and_attack_angle():
    t = load_table("round_cylinder")
    # a wire moving with the wind feels nothing
    w = np.array([[0.0, 10.0, 2.0]]) - np.array([[0.0, 10.0, 2.0]])
    f, _ = element_aero_forces(w, NY, np.array([c]), t)
    assert np.all(f == 0.0)
    # wind 20 m/s lateral, wire moving down at 2 m/s: relative wind blows up at atan(2/20)
    f, alpha = element_aero_forces(np.array([[0.0, 20.0, 2.0]]), NY, np.array([c]), t)
    assert alpha[0] == pytest.approx(np.degrees(np.arctan2(2.0, 20.0)), abs=1e-12)
    ur2 = 20.0 ** 2 + 2.0 ** 2
    # drag along the relative wind: magnitude c·U_r²·C_D, direction w/|w|
    np.testing.assert_allclose(f[0], c * 1.2 * np.sqrt(ur2) * np.array([0.0, 20.0, 2.0]), rtol=1e-14)


def test_lift_is_perpendicular_to_the_relative_wind_and_mirrors():
    t = load_table("contact_wire_seed2018", speed_correction=False)
    w = np.array([[0.0, 15.0, 5.0], [0.0, -15.0, 5.0]])
    f, alpha = element_aero_forces(w, np.vstack([NY, NY]), np.array([c, c]), t)
    assert alpha[0] == pytest.approx(alpha[1])
    cd, cl = t.coefficients(alpha, np.hypot(15.0, 5.0))
    ur = np.hypot(15.0, 5.0)
    a = np.radians(alpha[0])
    # eq. 15: F_y = F_D cos α − F_L sin α, F_z = F_D sin α + F_L cos α (wind from −Y)
    assert f[0, 1] == pytest.approx(c * ur ** 2 * (cd[0] * np.cos(a) - cl[0] * np.sin(a)), rel=1e-13)
    assert f[0, 2] == pytest.approx(c * ur ** 2 * (cd[0] * np.sin(a) + cl[0] * np.cos(a)), rel=1e-13)
    # wind from +Y: the section is symmetric about its vertical plane → Y mirrors, Z is kept
    assert f[1, 1] == pytest.approx(-f[0, 1], rel=1e-13)
    assert f[1, 2] == pytest.approx(f[0, 2], rel=1e-13)


def test_stagger_angle_projects_the_lateral_force():
    t = load_table("round_cylinder")
    delta = np.arctan(2 * 0.3 / 50.0)            # seed eq. 9
    ny = np.array([[-np.sin(delta), np.cos(delta), 0.0]])
    f, _ = element_aero_forces(np.array([[0.0, 20.0, 0.0]]), ny, np.array([c]), t)
    wy = 20.0 * np.cos(delta)                    # only the component normal to the wire acts
    np.testing.assert_allclose(f[0], c * 1.2 * wy ** 2 * ny[0], rtol=1e-13)


def test_contact_wire_drag_follows_seed_table_7():
    t = load_table("contact_wire_seed2018", speed_correction=True)
    for U, cd_seed in ((5.0, 1.673), (10.0, 1.273), (20.0, 1.129)):
        cd, cl = t.coefficients(np.array([0.0]), np.array([U]))
        # seed Table 7 (CFD) at 0°, reproduced by the speed scaling (table values, round-off)
        assert cd[0] == pytest.approx(cd_seed, rel=1e-12)
        assert cl[0] == 0.0
