"""Closed-form tests of the lumped pantograph models (presets en50318-2002, dsa380,
benchmark-2015): equilibrium, one-mass oscillator, steady-state FRF in contact, RK4 order,
contact loss and re-contact.

Glossary
    m_i, k_i, c_i   mass [kg], spring [N/m], damper [N·s/m] i (1 = head; the last joins the
                    frame to the roof)
    M, C, K         mass, damping, stiffness matrices of the chain (written out in `_mck`)
    k_c, c_c        contact stiffness [N/m] and damping [N·s/m]; κ = k_c + iω c_c
    F_s             static + aerodynamic force [N] = contact force in static equilibrium
    K_s             static stiffness of the pantograph at the head, 1/Σ(1/k_i) (springs in series)
    w, A, ω         wire height [m], sinusoid amplitude [m], angular frequency [rad/s]
    U, F̂            complex amplitudes of the mass displacements and of the contact force
    Δt, H           internal step and communication step [s]
"""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest
from scipy.linalg import expm

from ocsim_pantograph import (Pantograph, PantographParams, contact_force_response, resolve)

LUMPED = ["en50318-2002", "dsa380", "benchmark-2015"]
W0 = 5.3          # [m] wire height at initialisation (any value; 5.3 m is usual)


def _mck(r):
    """M, C, K of the chain written out element by element (independent of lumped.py)."""
    m, k, c = r.mass, r.stiffness, r.damping
    if len(m) == 2:
        big_k = np.array([[k[0], -k[0]], [-k[0], k[0] + k[1]]])
        big_c = np.array([[c[0], -c[0]], [-c[0], c[0] + c[1]]])
    else:
        big_k = np.array([[k[0], -k[0], 0], [-k[0], k[0] + k[1], -k[1]], [0, -k[1], k[1] + k[2]]])
        big_c = np.array([[c[0], -c[0], 0], [-c[0], c[0] + c[1], -c[1]], [0, -c[1], c[1] + c[2]]])
    return np.diag(m), big_c, big_k


def _run(model, h, wire, n):
    """Step `n` times with wire(t) -> (z, vz) sampled at the step ends; contact forces."""
    out = np.empty(n)
    for j in range(1, n + 1):
        z, vz = wire(j * h)
        model.step(h, z, vz)
        out[j - 1] = model.contact_force
    return out


# --------------------------------------------------------------------------- equilibrium
@pytest.mark.parametrize("name", LUMPED)
def test_initialize_is_static_equilibrium(name):
    m = Pantograph(PantographParams(model=name))
    m.initialize(W0, 0.0)
    r = m.resolved
    assert m.contact_force == pytest.approx(r.static_force + r.aero_force, rel=1e-12)  # rounding
    assert m.head_z == pytest.approx(W0 + r.uplift_force / r.contact_stiffness, abs=1e-12)
    _run(m, 1e-3, lambda t: (W0, 0.0), 1000)
    # no transient at all: the state stays at rest to rounding (1e-9 N of 100+ N)
    assert m.contact_force == pytest.approx(r.uplift_force, abs=1e-9)
    assert m.in_contact and m.x == r.x0 + r.speed * (2000 * r.time_step)


def test_dsa380_uplift_law_converted_from_kmh():
    r = resolve(PantographParams(model="dsa380", speed=300 / 3.6))
    v = 300.0  # km/h, published law F = 0.00095 V² + 0.0017 V − 0.2
    assert r.aero_force == pytest.approx(0.00095 * v ** 2 + 0.0017 * v - 0.2, rel=1e-13)
    assert r.uplift_force == pytest.approx(70 + 85.81, abs=1e-9)   # REFERENCE-DATA §2: 155.8 N


@pytest.mark.parametrize("name", LUMPED)
def test_fixed_wire_settles_to_static_force(name):
    """Wire moved by Δ (down, so contact holds) and held: F → F_s − Δ·K_s k_c/(K_s + k_c) (static series springs)."""
    c_c, delta, t_end = 300.0, -1e-3, 6.0   # c_c damps the nearly undamped head mode
    m = Pantograph(PantographParams(model=name, contact_damping=c_c))
    m.initialize(W0, 0.0)
    r = m.resolved
    forces = _run(m, 1e-3, lambda t: (W0 + delta, 0.0), int(t_end / 1e-3))
    k_s = 1.0 / sum(1.0 / k for k in r.stiffness)
    k_c = r.contact_stiffness
    expected = r.uplift_force - delta * k_s * k_c / (k_s + k_c)
    # slowest mode decays at ≥ 3.3 1/s with c_c = 300 (eigenvalues): e^{-3.3·6} of a ≤ k_c·|Δ|
    # = 50 N start is < 1e-6 N
    assert forces[-1] == pytest.approx(expected, abs=1e-6)
    assert np.all(forces > 0.0)


# --------------------------------------------------------------------------- one-mass limit
def test_one_mass_limit_frequency(monkeypatch):
    """Frame made immovable (m2 = 1e9 kg): released head oscillates at sqrt(k1/m1)/(2π)."""
    # a numerical limit, not a pantograph: the allowed mass range (<= 200 kg) is widened here only
    from ocsim_pantograph import ranges
    monkeypatch.setitem(ranges.PANTOGRAPH_RANGES, "mass",
                        ranges.Range(0.1, 1e9, "test: an immovable frame"))
    m1, k1, f_s = 7.2, 4200.0, 120.0
    m = Pantograph(PantographParams(model="en50318-2002", mass=(m1, 1e9, None),
                                    damping=(0.0, 0.0, None), time_step=2.5e-4))
    m.initialize(W0, 0.0)
    h, n = 2.5e-4, 8000
    z = np.empty(n)
    for j in range(n):                      # wire lifted 1 m: contact lost at once
        m.step(h, W0 + 1.0, 0.0)
        z[j] = m.head_z
        assert m.contact_force == 0.0 and not m.in_contact
    z0 = W0 + f_s / 50_000.0
    s = z - (z0 + f_s / k1)                 # oscillation about the unloaded spring position
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    t_cross = (idx + 1 - s[idx] / (s[idx + 1] - s[idx])) * h   # sample j is at (j+1)·h
    f_num = (len(t_cross) - 1) / (t_cross[-1] - t_cross[0])
    # linear interpolation of a crossing of a sinusoid (zero curvature there) and RK4's phase
    # error (ωΔt)⁴/120 are < 1e-8; the frame (pushed by F_s, drifting F_s t²/(2 m2) ≈ 2e-7 m)
    # shifts the crossings by < 1e-6 relative
    assert f_num == pytest.approx(math.sqrt(k1 / m1) / (2 * math.pi), rel=1e-5)
    # released from a compressed spring: head rises 2·F_s/k1 at most (energy)
    # sampled peak is low by ≤ (ωΔt)²/2 = 1.8e-5; the frame drift adds ≈ 4e-6
    assert z.max() - z0 == pytest.approx(2 * f_s / k1, rel=2.5e-5)


# --------------------------------------------------------------------------- FRF in contact
FREQS = [1.0, 2.0, 5.0, 8.0, 10.0, 16.0, 20.0]   # [Hz]; periods are whole numbers of Δt


@pytest.mark.parametrize("name", LUMPED)
@pytest.mark.parametrize("freq", FREQS)
def test_steady_state_contact_force_matches_linear_frf(name, freq):
    params = PantographParams(model=name)
    r = resolve(params)
    big_m, big_c, big_k = _mck(r)
    omega, k_c = 2 * math.pi * freq, r.contact_stiffness
    e1 = np.eye(len(r.mass))[0]
    kappa = k_c + 1j * omega * r.contact_damping
    # response to w = A sin ωt = Re(−iA e^{iωt}) in contact (direct complex solve)
    dyn = big_k + kappa * np.outer(e1, e1) - omega ** 2 * big_m + 1j * omega * big_c
    u_per_w = np.linalg.solve(dyn, kappa * e1)
    f_per_w = kappa * (u_per_w[0] - 1.0)
    amp = 0.5 * r.uplift_force / abs(f_per_w)      # stays in contact: |F̂| = F_s/2
    w_hat = -1j * amp
    u_hat = u_per_w * w_hat
    assert contact_force_response(r, [freq], k_c)[0] == pytest.approx(f_per_w, rel=1e-9)

    m = Pantograph(params)
    m.initialize(W0, amp * omega)
    m.set_state(np.concatenate([u_hat.real, (1j * omega * u_hat).real]))   # on the orbit
    h = r.time_step
    n = round(1.0 / freq / h)
    forces = _run(m, h, lambda t: (W0 + amp * math.sin(omega * t),
                                   amp * omega * math.cos(omega * t)), n)
    t = np.arange(1, n + 1) * h
    fd = forces - r.uplift_force
    measured = 2 / n * np.sum(fd * np.cos(omega * t)) - 2j / n * np.sum(fd * np.sin(omega * t))
    expected = f_per_w * w_hat
    # piecewise-linear wire input has fundamental sinc²(ωΔt/2) ≈ 1 − (ωΔt)²/12 ≤ 3.3e-4 at
    # 20 Hz, and starting on the orbit of the exact sinusoid leaves a transient of that order
    # (worst measured 5.1e-4, en50318 at 5 Hz near its antiresonance); RK4 error is ≪ that
    assert abs(measured) == pytest.approx(abs(expected), rel=1e-3)
    assert np.angle(measured / expected) == pytest.approx(0.0, abs=1e-3)
    assert np.all(forces > 0.0)


# --------------------------------------------------------------------------- RK4 order
def _exact_contact_run(r, wire_knots, big_h):
    """Exact solution (matrix exponential) of the in-contact linear ODE driven by the wire
    interpolated linearly between knots H apart; contact forces at the knots."""
    big_m, big_c, big_k = _mck(r)
    n = len(r.mass)
    k_c = r.contact_stiffness
    e1 = np.eye(n)[0]
    inv_m = np.linalg.inv(big_m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-inv_m @ (big_k + k_c * np.outer(e1, e1)), -inv_m @ big_c]])
    g = np.concatenate([np.zeros(n), inv_m @ e1 * k_c])
    aug = np.zeros((2 * n + 2, 2 * n + 2))          # state [y, ŵ, slope]
    aug[:2 * n, :2 * n] = a
    aug[:2 * n, 2 * n] = g
    aug[2 * n, 2 * n + 1] = 1.0
    phi = expm(aug * big_h)
    y = np.zeros(2 * n)
    out = []
    for k in range(1, len(wire_knots)):
        w_prev, w_next = wire_knots[k - 1] - W0, wire_knots[k] - W0
        z = phi @ np.concatenate([y, [w_prev, (w_next - w_prev) / big_h]])
        y = z[:2 * n]
        out.append(r.uplift_force + k_c * (y[0] - w_next))
    return np.array(out)


@pytest.mark.parametrize("name", LUMPED)
def test_rk4_error_shrinks_at_fourth_order(name):
    big_h, t_end, amp, freq = 8e-3, 0.5, 2e-3, 7.0
    knots = W0 + amp * np.sin(2 * math.pi * freq * np.arange(0, t_end + big_h / 2, big_h))
    exact = _exact_contact_run(resolve(PantographParams(model=name)), knots, big_h)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        m = Pantograph(PantographParams(model=name, time_step=dt))
        m.initialize(W0, 0.0)
        num = []
        for k in range(1, len(knots)):
            m.step(big_h, knots[k], 0.0)
            num.append(m.contact_force)
        errors.append(np.max(np.abs(np.array(num) - exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # classical RK4: ratio 2^4 under halving; measured 3.94–4.05, ±0.1 covers the
    # pre-asymptotic term at ωΔt ≈ 0.4 (15 Hz mode, Δt = 4 ms)
    assert orders == pytest.approx([4.0, 4.0], abs=0.1), (errors, orders)


# --------------------------------------------------------------------------- contact loss
def _lift_wire(t):
    """Wire rising at 2 m/s for 40 ms (faster than the head can follow), then held."""
    rise = 2.0 * min(t, 0.04)
    return W0 + rise, (2.0 if t < 0.04 else 0.0)


@pytest.mark.parametrize("name", LUMPED)
@pytest.mark.parametrize("c_c", [0.0, 200.0])
def test_contact_loss_and_return(name, c_c):
    m = Pantograph(PantographParams(model=name, contact_damping=c_c))
    m.initialize(W0, 0.0)
    h, n = 1e-3, 3000
    forces, contact = np.empty(n), np.empty(n, dtype=bool)
    for j in range(n):
        m.step(h, *_lift_wire((j + 1) * h))
        forces[j], contact[j] = m.contact_force, m.in_contact
    assert np.all(forces >= 0.0)                         # never negative, exactly
    assert np.all(forces[~contact] == 0.0) and np.all(forces[contact] > 0.0)
    lost = np.nonzero(~contact)[0]
    assert lost.size > 0 and lost[0] * h < 0.04          # lost while the wire is rising
    assert contact[lost[0]:].any()                       # contact comes back
    # benchmark-2015 with c_c = 0 keeps chattering (its head mode decays at 0.045 1/s, ~83 % of
    # the last second in contact); every other case is in full contact by then
    assert contact[-1000:].mean() > 0.8


@pytest.mark.parametrize("name", LUMPED)
def test_recontact_independent_of_communication_step(name):
    """Sub-stepping with interpolated wire: a 5 ms communication step gives the same run as
    0.5 ms steps fed the same piecewise-linear wire (no jump of the wire, hence no spike)."""
    big_h, dt, n = 5e-3, 5e-4, 200

    def wire_pl(t):      # piecewise linear between knots every 5 ms, as the master would feed
        k = t / big_h
        k0 = math.floor(k + 1e-9)
        s = k - k0
        z0, z1 = _lift_wire(k0 * big_h)[0], _lift_wire((k0 + 1) * big_h)[0]
        return (1 - s) * z0 + s * z1, (z1 - z0) / big_h

    coarse = Pantograph(PantographParams(model=name, time_step=dt))
    fine = Pantograph(PantographParams(model=name, time_step=dt))
    coarse.initialize(W0, 0.0)
    fine.initialize(W0, 0.0)
    ratio = round(big_h / dt)
    f_coarse, f_fine = [], []
    for k in range(1, n + 1):
        z, vz = wire_pl(k * big_h - 1e-12)
        coarse.step(big_h, _lift_wire(k * big_h)[0], vz)
        for j in range(1, ratio + 1):
            zj, vzj = wire_pl((k - 1) * big_h + j * dt - 1e-12)
            fine.step(dt, zj if j < ratio else _lift_wire(k * big_h)[0], vzj)
        f_coarse.append(coarse.contact_force)
        f_fine.append(fine.contact_force)
    # same ODE and the same internal steps: equal to rounding of the interpolation weights
    assert np.max(np.abs(np.array(f_coarse) - np.array(f_fine))) < 1e-6
    assert min(f_coarse) == 0.0                                       # the run lost contact


# --------------------------------------------------------------------------- state
@pytest.mark.parametrize("name", LUMPED + ["dsa380-multibody"])
def test_copy_continues_bit_identically(name):
    m = Pantograph(PantographParams(model=name))
    m.initialize(W0, 0.0)
    for j in range(1, 50):
        m.step(1e-3, *_lift_wire(j * 1e-3))
    copies = [copy.deepcopy(m), pickle.loads(pickle.dumps(m))]
    for j in range(50, 300):
        for model in [m] + copies:
            model.step(1e-3, *_lift_wire(j * 1e-3))
    for c in copies:
        assert c.state.tobytes() == m.state.tobytes()
        assert c.outputs() == m.outputs() and c.n_steps == m.n_steps
