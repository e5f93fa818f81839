"""The multivariate AR(p) model of seed eqs. 1-6.

Glossary: R(j) correlation matrix at lag j dt (target, from Wiener-Khinchin); A_i AR
coefficient matrices (V_t = sum A_i V_{t-i} + N_t); R_N = L L^T residual covariance;
Gamma the block-Toeplitz Yule-Walker matrix.
"""
import numpy as np
import pytest

from ocsim_wind import (SPECTRA, ModelError, WindBuild, WindParams, correlation_matrices, fit_ar,
                        wind_points)
from ocsim_wind.validation import implied_correlations


def _target(order, dt=0.1, name="kaimal"):
    p = WindParams()
    pts = wind_points(p, WindBuild(spans=1, wind_points_per_span=5))
    return correlation_matrices(SPECTRA[name], pts, p.mean_speed_at(pts[:, 2]),
                                p.friction_velocity, (16, 6, 10), dt, order)


@pytest.mark.parametrize("order", [1, 2, 4, 8])
@pytest.mark.parametrize("name", ["kaimal", "tieleman", "panofsky"])
def test_yule_walker_reproduces_target_correlations_exactly(order, name):
    R = _target(order, name=name)
    model = fit_ar(R, 0.1)
    Rm = implied_correlations(model, order)
    # Yule-Walker is exact: only rounding of a well-conditioned solve remains
    np.testing.assert_allclose(Rm, R, atol=1e-9 * R[0].max())


def test_residual_covariance_is_positive_definite_and_factorised():
    R = _target(4)
    model = fit_ar(R, 0.1)
    L = model.noise_factor
    assert np.all(np.linalg.eigvalsh(L @ L.T) > 0)
    RN = R[0] - sum(model.coefficients[i] @ R[i + 1].T for i in range(4))
    np.testing.assert_allclose(L @ L.T, 0.5 * (RN + RN.T), atol=1e-12 * R[0].max())


def test_sign_convention_against_seed_eq5():
    # seed eq. 5: R(0) = sum phi_i R(i dt) + R_N with phi_i = -A_i in the seed's recursion
    # V = -sum phi_i V(t - i dt) + N; with our A_i this reads R(0) = sum A_i R(i)^T + R_N
    R = _target(4)
    m = fit_ar(R, 0.1)
    lhs = sum(m.coefficients[i] @ R[i + 1].T for i in range(4)) + m.noise_factor @ m.noise_factor.T
    np.testing.assert_allclose(lhs, R[0], atol=1e-10 * R[0].max())


def test_correlations_that_are_not_positive_definite_are_rejected():
    R = _target(2)
    bad = R.copy()
    bad[1] = 1.5 * R[0]          # |R(dt)| > R(0): no stationary process has this
    with pytest.raises(ModelError, match="not positive definite"):
        fit_ar(bad, 0.1)


def test_implied_spectrum_integrates_to_the_variance():
    R = _target(4)
    m = fit_ar(R, 0.1)
    f = np.linspace(0, 5.0, 20001)
    S = m.spectrum(f[::50])[:, 0, 0]
    # the one-sided AR spectrum over [0, Nyquist] integrates to R(0); trapezoid on 401
    # points of a smooth function: 1e-3 relative
    assert np.trapezoid(S, f[::50]) == pytest.approx(R[0, 0, 0], rel=1e-3)
