"""Multibody DSA-type frame (preset dsa380-multibody): kinematics, tuning to the 3-mass dsa380
model, energy conservation of the Lagrangian, steady state in contact.

Glossary
    θ            lower-arm angle [rad]; θ_d design angle; ' = d/dθ
    A, B, C, D   elbow, guide-rod pin on the upper arm, apex, guide-rod base (x, z) [m]
    d            guide-rod length [m]
    M_θ          generalised inertia about θ [kg·m²]; m_eq = M_θ/C_z'² [kg]
    k_θ, c_θ     frame spring [N·m/rad] and damper [N·m·s/rad] at the pivot
    u1, u2       head and pan-head displacements [m]; F_s static + aero force [N]
    T, V         kinetic and potential energy [J]
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocsim_pantograph import (DSA_FRAME, MultibodyDynamics, Pantograph, PantographParams,
                              contact_force_response, frame_kinematics, head_receptance,
                              resolve)
from ocsim_pantograph.multibody import frame_inertia

THETAS = np.linspace(*DSA_FRAME.working_range, 9)
MB = "dsa380-multibody"


@pytest.mark.parametrize("theta", THETAS)
def test_four_bar_closes(theta):
    k = frame_kinematics(theta)
    bx, bz = k["B"]
    dx, dz = DSA_FRAME.guide_rod_base
    assert math.hypot(bx - dx, bz - dz) == pytest.approx(DSA_FRAME.guide_rod, abs=1e-12)


@pytest.mark.parametrize("theta", THETAS)
def test_kinematic_derivatives_match_finite_differences(theta):
    eps = 1e-5        # central differences: truncation ~eps²·|P'''| ≈ 1e-10, rounding ~1e-11
    kp, km, k0 = frame_kinematics(theta + eps), frame_kinematics(theta - eps), frame_kinematics(theta)
    for p in "ABC":
        fd1 = (np.array(kp[p]) - np.array(km[p])) / (2 * eps)
        fd2 = (np.array(kp["d" + p]) - np.array(km["d" + p])) / (2 * eps)
        assert np.allclose(fd1, k0["d" + p], atol=1e-8) and np.allclose(fd2, k0["dd" + p], atol=1e-8)
    inertia_p, _ = frame_inertia(theta + eps)
    inertia_m, _ = frame_inertia(theta - eps)
    assert frame_inertia(theta)[1] == pytest.approx((inertia_p - inertia_m) / (2 * eps), rel=1e-7)


def test_apex_travels_nearly_vertically():
    x = [frame_kinematics(t)["C"][0] for t in np.linspace(*DSA_FRAME.working_range, 200)]
    assert np.ptp(x) < 7.5e-3      # design claim of the README: 7.2 mm over 8°–40°


def test_tuned_to_three_mass_at_design_height():
    r = resolve(PantographParams(model=MB))
    dyn = MultibodyDynamics(r)
    assert dyn.equivalent_mass(DSA_FRAME.design_angle) == pytest.approx(r.mass[2], rel=1e-12)
    # configuration-dependent: 6.3 kg folded (8°) to 5.5 kg extended (40°), see README
    assert dyn.equivalent_mass(THETAS[0]) == pytest.approx(6.313, abs=1e-3)
    assert dyn.equivalent_mass(THETAS[-1]) == pytest.approx(5.553, abs=1e-3)
    f = np.geomspace(0.1, 20.0, 60)
    lumped = head_receptance(resolve(PantographParams(model="dsa380")), f)
    # the linearisation (central differences, error ~eps² ≈ 1e-12 relative) equals the 3-mass
    # model at the design height
    assert np.allclose(head_receptance(r, f), lumped, rtol=1e-6, atol=0.0)


def _energy(dyn, y):
    u1, u2, dth, v1, v2, om = y
    theta = dyn.operating_angle + dth
    k = frame_kinematics(theta)
    inertia, _ = frame_inertia(theta, scale=dyn.mass_scale)
    inertia += (dyn.m1 + dyn.m2) * k["dC"][0] ** 2
    t = 0.5 * inertia * om ** 2 + 0.5 * dyn.m2 * v2 ** 2 + 0.5 * dyn.m1 * v1 ** 2
    v = (0.5 * dyn.k1 * (u1 - u2) ** 2 + 0.5 * dyn.k2 * (u2 - (k["C"][1] - dyn.apex_z0)) ** 2
         + 0.5 * dyn.frame_stiffness * dth ** 2 - dyn.uplift_force * u1)
    return t + v


def test_lagrangian_conserves_energy_at_fourth_order():
    """No damping, no contact, a large frame swing (5° peak to peak): T + V is conserved and the
    RK4 drift shrinks by 2^5 when Δt is halved (checks the ½ M_θ' θ̇² term: a wrong term
    gives an O(1) drift). A 200 N/m frame
    spring and a 1 N uplift keep the free pantograph from flying off."""
    drifts = []
    for dt in (2e-3, 1e-3, 5e-4):
        m = Pantograph(PantographParams(
            model=MB, damping=(0.0, 0.0, 0.0), stiffness=(None, None, 200.0), speed=0.0,
            static_force=1.0, aero_c0=0.0, time_step=dt))
        m.initialize(5.3, 0.0)
        m.set_state([0.0, 0.0, 0.0, 0.0, 0.0, 0.8])      # θ̇ = 0.8 rad/s
        e0 = _energy(m.dynamics, m.state)
        thetas = []
        for _ in range(round(1.0 / dt)):
            m.step(dt, 10.0, 0.0)                         # wire far above: no contact
            thetas.append(m.dynamics.frame_angle(m.state))
            assert m.contact_force == 0.0
        drifts.append(abs(_energy(m.dynamics, m.state) - e0))
    assert np.ptp(thetas) > math.radians(4)               # a large, nonlinear swing
    orders = np.log2(np.array(drifts[:-1]) / np.array(drifts[1:]))
    # RK4 on oscillatory motion: |R(iωΔt)| = 1 − (ωΔt)⁶/144, so the energy error over a fixed
    # time is O(Δt⁵) (measured 4.99, 5.00); ±0.2 for the pre-asymptotic term
    assert orders == pytest.approx([5.0, 5.0], abs=0.2), (drifts, orders)
    assert drifts[-1] < 1e-6                               # J, against T + V ≈ 8 J


@pytest.mark.parametrize("freq", [2.0, 10.0, 20.0])
def test_small_amplitude_steady_state_matches_linearisation(freq):
    params = PantographParams(model=MB)
    r = resolve(params)
    dyn = MultibodyDynamics(r)
    a, b = dyn.linear_system()
    omega, k_c = 2 * math.pi * freq, r.contact_stiffness
    n = 3
    a_c = a.copy()
    a_c[:, 0] -= b * k_c                                   # contact spring on the head
    f_per_w = contact_force_response(r, [freq], k_c)[0]
    amp = 0.1 * r.uplift_force / abs(f_per_w)              # small: nonlinearity ~ amplitude
    y_hat = np.linalg.solve(1j * omega * np.eye(2 * n) - a_c, b * k_c) * (-1j * amp)
    m = Pantograph(params)
    m.initialize(5.3, amp * omega)
    m.set_state(y_hat.real)
    h = r.time_step
    steps = round(1.0 / freq / h)
    t = np.arange(1, steps + 1) * h
    forces = []
    for tk in t:
        m.step(h, 5.3 + amp * math.sin(omega * tk), amp * omega * math.cos(omega * tk))
        forces.append(m.contact_force)
    fd = np.array(forces) - r.uplift_force
    measured = 2 / steps * (np.sum(fd * np.cos(omega * t)) - 1j * np.sum(fd * np.sin(omega * t)))
    expected = f_per_w * (-1j * amp)
    # wire interpolation ≤ 3.3e-4 (see test_pantograph_model); geometric nonlinearity of the
    # frame at a 1.5 mm apex amplitude is of the same order
    assert abs(measured / expected) == pytest.approx(1.0, abs=2e-3)
    assert np.angle(measured / expected) == pytest.approx(0.0, abs=2e-3)
