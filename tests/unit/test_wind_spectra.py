"""Closed forms of the wind spectra and of the Wiener-Khinchin correlations.

Glossary: n frequency [Hz]; z height [m]; U mean speed at z [m/s]; u* friction velocity
[m/s]; f = n z / U; S one-sided PSD [(m/s)^2/Hz]; sigma^2 = integral of S dn; R(tau) the
correlation function, R(0) = sigma^2; coh the Davenport coherence exp(-n D / U).
"""
import numpy as np
import pytest
from scipy import integrate

from ocsim_wind import (SPECTRA, VARIANCE_FACTOR, WindBuild, WindParams, correlation_matrices,
                        davenport, wind_points)

Z, U, USTAR = 5.3, 20.0, 1.716


@pytest.mark.parametrize("name", sorted(SPECTRA))
def test_variance_of_each_spectrum_matches_closed_form(name):
    S = SPECTRA[name]
    # integrate n*S over ln n so QUADPACK sees the whole decade range evenly
    val, err = integrate.quad(lambda s: np.exp(s) * S(np.exp(s), Z, U, USTAR), -25, 25,
                              limit=400, epsrel=1e-12)
    # tail beyond e^25 Hz is below 1e-7 of the variance for the -5/3 decay
    assert val == pytest.approx(VARIANCE_FACTOR[name] * USTAR**2, rel=1e-6)


def test_variance_factors_of_the_seed_forms():
    # closed forms quoted in SPEC.md §6: 6 u*^2 (Kaimal), 1.5 u*^2 (Panofsky)
    assert VARIANCE_FACTOR["kaimal"] == pytest.approx(6.0, rel=1e-15)
    assert VARIANCE_FACTOR["panofsky"] == pytest.approx(1.5, rel=1e-15)
    assert VARIANCE_FACTOR["tieleman"] == pytest.approx(13 / 20.16 * 1.5, rel=1e-15)


@pytest.mark.parametrize("name", sorted(SPECTRA))
def test_monin_similarity_form(name):
    # n S / u*^2 depends on f only: doubling z and U together leaves it unchanged
    n = np.geomspace(1e-3, 10, 7)
    a = n * SPECTRA[name](n, Z, U, USTAR)
    b = n * SPECTRA[name](n, 2 * Z, 2 * U, USTAR)
    np.testing.assert_allclose(a, b, rtol=1e-13)  # exact up to rounding


def _small_points():
    p = WindParams()
    b = WindBuild(spans=1, wind_points_per_span=5)
    pts = wind_points(p, b)
    return p, pts, p.mean_speed_at(pts[:, 2])


@pytest.mark.parametrize("name", ["kaimal", "tieleman", "panofsky"])
def test_R0_from_wiener_khinchin_equals_variance(name):
    p, pts, Uz = _small_points()
    R = correlation_matrices(SPECTRA[name], pts, Uz, p.friction_velocity, (16, 6, 10), 0.1, 2)
    expected = VARIANCE_FACTOR[name] * p.friction_velocity**2
    # QUADPACK at epsrel 1e-10: the diagonal is the variance to 1e-8
    np.testing.assert_allclose(np.diag(R[0]), expected, rtol=1e-8)


def test_off_diagonal_correlation_matches_direct_quadrature():
    p, pts, Uz = _small_points()
    u_star = p.friction_velocity
    coeffs = (16.0, 6.0, 10.0)
    dt = 0.1
    R = correlation_matrices(SPECTRA["kaimal"], pts, Uz, u_star, coeffs, dt, 3)
    S = SPECTRA["kaimal"]
    for i, j in [(0, 1), (0, 5), (0, 6), (2, 9)]:
        d = pts[i] - pts[j]
        D = np.sqrt((coeffs[0] * d[0])**2 + (coeffs[1] * d[1])**2 + (coeffs[2] * d[2])**2)
        Ubar = 0.5 * (Uz[i] + Uz[j])
        for lag in range(4):
            f = lambda n: (np.sqrt(S(n, pts[i, 2], Uz[i], u_star) * S(n, pts[j, 2], Uz[j], u_star))
                           * davenport(n, D, Ubar) * np.cos(2 * np.pi * n * lag * dt))
            ref, _ = integrate.quad(f, 0, 200 * Ubar / D, limit=1000, epsabs=1e-13)
            # Gauss-Legendre 8 points per graded panel: 1e-7 of the variance
            assert R[lag, i, j] == pytest.approx(ref, abs=1e-7 * R[0, 0, 0])
            assert R[lag, j, i] == R[lag, i, j]
