"""Closed-form checks of the catenary finite elements on a single taut wire (fixed ends).

Symbol glossary
---------------
L   [m]     wire length (span between the fixed ends)
T   [N]     design tension of the straight wire
H   [N]     horizontal tension component in the loaded (sagged/deflected) state
m   [kg/m]  mass per length,  q = m·g [N/m] self-weight per length
c   [m/s]   transverse wave speed sqrt(T/m)
f_n [Hz]    n-th transverse natural frequency n·c/(2L)
F   [N]     point force at mid-span
D   [m]     wire diameter;  ρ [kg/m3] air density;  U [m/s] wind speed;  C_D drag coefficient
q_w [N/m]   drag load per length ½ ρ U² D C_D
N_e         number of elements
"""

import numpy as np
import pytest

from ocsim_catenary.aerodynamics import load_table
from ocsim_catenary.integrator import Dynamics
from ocsim_catenary.parameters import GRAVITY
from ocsim_catenary.structure import taut_wire

L, T, m, EA = 50.0, 27000.0, 1.082, 1.0e6
c = np.sqrt(T / m)
g = GRAVITY


def _dyn(s, dt=1e-3, tol=1e-12, hht=0.0):
    return Dynamics(s, dt, 0.0, 0.0, hht_alpha=hht, tolerance=tol, max_iterations=30)


def _horizontal_tension(s, u):
    d, l, n = s.bar_state(s.x0 + u)
    h = n * d[:, 0] / l
    return h


def _transverse_frequencies(n_elements, n=5):
    s = taut_wire(L, T, m, EA, n_elements)
    freqs, shapes = _dyn(s).modes(4 * n)
    e = s.mass[:, None] * shapes ** 2
    transverse = e[0::3].sum(axis=0) < 0.5 * e.sum(axis=0)
    f = freqs[transverse]
    return f[0::2][:n]          # Y and Z modes come in degenerate pairs


def test_taut_wire_frequencies_match_string_formula():
    f = _transverse_frequencies(80)
    n = np.arange(1, 6)
    # lumped-mass string: relative error ≈ (nπ/N_e)²/24 ≤ 1.6e-3 for n = 5, N_e = 80
    np.testing.assert_allclose(f, n * c / (2 * L), rtol=2e-3)


def test_taut_wire_frequency_error_converges_at_second_order():
    n = np.arange(1, 6)
    errors = [np.abs(_transverse_frequencies(ne) / (n * c / (2 * L)) - 1.0) for ne in (20, 40, 80)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    # error ∝ h² (lumped-mass linear elements): halving h divides it by 4; the 5 % band covers
    # the higher-order term (nπh/L)⁴ of the expansion at the coarsest mesh
    for r in ratios:
        np.testing.assert_allclose(r, 4.0, rtol=0.05)


def test_static_sag_under_self_weight():
    s = taut_wire(L, T, m, EA, 50, gravity=True)
    u = _dyn(s).static_solve(s.f_const)
    h = _horizontal_tension(s, u)
    q = m * g
    sag = -u[2::3].min()
    # no X load: H is the same in every element (round-off only)
    np.testing.assert_allclose(h, h.mean(), rtol=1e-12)
    # equal nodal loads would put the nodes exactly on the parabola; the nodes also move along
    # X by O((f/L)²) ≈ 6e-6 of the spacing as the wire stretches, which shifts the loads
    np.testing.assert_allclose(sag, q * L ** 2 / (8 * h.mean()), rtol=2e-5)
    # H differs from T only by the stretch of the sagged wire, EA·(8/3)(f/L)² ≈ 6e-4·T
    np.testing.assert_allclose(h.mean(), T + EA * 8.0 / 3.0 * (sag / L) ** 2, rtol=5e-5)
    np.testing.assert_allclose(sag, q * L ** 2 / (8 * T), rtol=1e-3)
    x = s.x0[0::3]
    np.testing.assert_allclose(-u[2::3], q * x * (L - x) / (2 * h.mean()), atol=2e-5 * sag)


def test_point_force_at_mid_span():
    s = taut_wire(L, T, m, EA, 50)
    F = 200.0
    f = np.zeros(s.n_dof)
    f[3 * 25 + 2] = F
    u = _dyn(s).static_solve(f)
    h = _horizontal_tension(s, u)
    delta = u[3 * 25 + 2]
    # a string under a point load is two straight lines: 2·H·(δ / (L/2)) = F exactly
    np.testing.assert_allclose(delta, F * L / (4 * h.mean()), rtol=1e-9)
    # the stretch of the two straight halves, 2(δ/L)², raises H above T by EA·2(δ/L)² (2.5e-4·T)
    np.testing.assert_allclose(h.mean(), T + EA * 2.0 * (delta / L) ** 2, rtol=2e-6)
    np.testing.assert_allclose(delta, F * L / (4 * T), rtol=5e-4)


def test_uniform_crosswind_gives_parabolic_lateral_deflection():
    rho, D, U = 1.225, 0.014, 20.0
    table = load_table("round_cylinder")
    cd = 1.2
    s = taut_wire(L, T, m, EA, 50, diameter=D, air_density=rho, table=table)
    wind = np.array([[0.0, U, 0.0], [0.0, U, 0.0]])
    u = _dyn(s).static_solve(np.zeros(s.n_dof), wind)
    h = _horizontal_tension(s, u)
    qw = 0.5 * rho * U ** 2 * D * cd
    x = s.x0[0::3]
    # equal nodal drag loads: the nodes lie on q_w x (L − x) / (2H) up to the O((f/L)²) shift
    # of the nodes along X (as for the sag); no vertical force at zero attack angle
    ymax = qw * L ** 2 / (8 * h.mean())
    np.testing.assert_allclose(u[1::3], qw * x * (L - x) / (2 * h.mean()), atol=2e-5 * ymax)
    np.testing.assert_allclose(u[1::3].max(), qw * L ** 2 / (8 * T), rtol=1e-3)
    assert np.max(np.abs(u[2::3])) < 1e-12


def _mode1_free_vibration(dt, t_end, amplitude=1e-3, hht=0.0):
    s = taut_wire(L, T, m, EA, 40)
    dyn = _dyn(s, dt=dt, hht=hht)
    freqs, shapes = dyn.modes(4)
    e = s.mass[:, None] * shapes ** 2
    k = int(np.nonzero(e[2::3].sum(axis=0) > 0.5 * e.sum(axis=0))[0][0])
    phi = shapes[:, k] / np.max(np.abs(shapes[:, k]))
    dyn.u = amplitude * phi
    dyn.a = -((2 * np.pi * freqs[k]) ** 2) * dyn.u
    n = int(round(t_end / dt))
    e_ref = s.strain_energy(s.x0)       # prestress energy of the straight wire (constant)
    energies = []
    for _ in range(n):
        dyn.advance(1, s.f_const, None)
        energies.append(sum(dyn.energy()) - e_ref)
    omega = 2 * np.pi * freqs[k]
    mid = 3 * 20 + 2
    return dyn.u[mid], amplitude * phi[mid] * np.cos(omega * n * dt), np.array(energies)


def test_undamped_newmark_conserves_energy():
    _, _, energies = _mode1_free_vibration(1e-3, 1.0)
    e0 = energies[0]
    assert e0 > 0.0
    # average acceleration conserves the energy of a linear system exactly; what is left is the
    # Newton tolerance (1e-12 m on a 1 mm amplitude) and the geometric nonlinearity (δ/L)² ≈ 4e-10
    np.testing.assert_allclose(energies, e0, rtol=1e-7)


def test_hht_alpha_dissipates_energy():
    _, _, energies = _mode1_free_vibration(1e-2, 2.0, hht=-0.3)
    # HHT-α with α = −0.3 damps even the first mode at ωh ≈ 0.1 (algorithmic damping ratio
    # ≈ −α(ωh)/2·… small but far above the 1e-7 conservation level of the undamped scheme)
    assert energies[-1] < energies[0] * (1.0 - 1e-4)


def test_newmark_time_error_converges_at_second_order():
    errs = []
    for dt in (0.01, 0.005, 0.0025):
        u, exact, _ = _mode1_free_vibration(dt, 1.0)
        errs.append(abs(u - exact))
    # average-acceleration Newmark: period error (ωh)²/12, so the error at t = 1 s drops by 4
    # per halving of h; 10 % band for the remaining higher-order terms
    np.testing.assert_allclose(errs[0] / errs[1], 4.0, rtol=0.1)
    np.testing.assert_allclose(errs[1] / errs[2], 4.0, rtol=0.1)
