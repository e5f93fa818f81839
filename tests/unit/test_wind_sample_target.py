"""``sample_target``: which spectrum the wind samples carry, so the interpolated wind has the target.

Glossary: dt the sample interval, f_N = 1/(2 dt); S the continuous target (seed Table 2);
T(f) = sinc^4(f dt) the power transfer of linear interpolation read continuously; "aliased" the
seed's samples (S folded at f_N), "band-limited" S on (0, f_N), "received" S/T on (0, f_N), so
that the interpolated wind the catenary reads has S. R(0) the variance of the samples; for
n S/u*^2 = a f/(1 + b f)^c (f = n z/U) the part of the variance below n is
sigma^2 [1 - (1 + b n z/U)^(1 - c)].
"""
import numpy as np
import pytest

from ocsim_wind import SPECTRA, VARIANCE_FACTOR, WindBuild, WindField, WindParams, correlation_matrices
from ocsim_wind.errors import ParameterError
from ocsim_wind.interpolation import linear_interpolation_transfer, sample_design

BUILD = WindBuild(spans=1, wind_points_per_span=5)    # 12 points: 6 per wire, 10 m apart
DT = 0.1


def _point_args(p, build=BUILD):
    field = WindField(WindParams(**p, turbulence=False), build)
    return field.points, field.mean_speed, field.params.friction_velocity


def test_band_limited_variance_is_the_closed_form_below_nyquist():
    p = {}
    pts, U, u_star = _point_args(p)
    band, weight = sample_design("band-limited", DT)
    assert band == pytest.approx(0.5 / DT)
    R = correlation_matrices(SPECTRA["kaimal"], pts, U, u_star, (16, 6, 10), DT, 1,
                             band=band, weight=weight)
    z = pts[0, 2]
    expected = VARIANCE_FACTOR["kaimal"] * u_star**2 * (1 - (1 + 50 * band * z / U[0]) ** (-2 / 3))
    # QUADPACK on a finite interval, relative tolerance asked 1e-10
    assert R[0, 0, 0] == pytest.approx(expected, rel=1e-8)
    # and the seed's (aliased) variance is the whole integral: 6 u*^2
    Ra = correlation_matrices(SPECTRA["kaimal"], pts, U, u_star, (16, 6, 10), DT, 1)
    assert Ra[0, 0, 0] == pytest.approx(VARIANCE_FACTOR["kaimal"] * u_star**2, rel=1e-8)


def test_received_target_gives_the_same_variance_in_the_ar_and_spectral_paths():
    # two independent integrations of S/T over (0, f_N): QUADPACK (AR's Wiener-Khinchin) and
    # the spectral generator's stratified sum over K harmonics; their difference is the
    # stratified-sampling error, < 1e-3 at K = 4096 (as for the band-limited variance)
    pts, U, u_star = _point_args({})
    band, weight = sample_design("received", DT)
    field = WindField(WindParams(method="spectral", sample_target="received", seed=3), BUILD)
    gen, N = field.spectral, len(field.points)
    for comp, name in enumerate(("kaimal", "tieleman", "panofsky")):
        R = correlation_matrices(SPECTRA[name], pts, U, u_star, (16, 6, 10), DT, 0,
                                 band=band, weight=weight)
        var = 0.5 * np.sum(gen.coefficients.matrix[comp * N] ** 2)
        S = SPECTRA[name](gen.frequencies, pts[0, 2], U[0], u_star)
        T = linear_interpolation_transfer(gen.frequencies, DT)
        assert var == pytest.approx(np.sum(S / T) * gen.df, rel=1e-12)   # rounding only
        assert var == pytest.approx(R[0, 0, 0], rel=1e-3)
        # the compensation adds variance (T < 1): a check that can fail if T is not applied
        Rb = correlation_matrices(SPECTRA[name], pts, U, u_star, (16, 6, 10), DT, 0,
                                  band=band, weight=sample_design("band-limited", DT)[1])
        assert R[0, 0, 0] > 1.01 * Rb[0, 0, 0]


@pytest.mark.parametrize("comp", [0, 1, 2])
def test_ar4_received_target_passes_the_interpolation_to_the_catenary(comp):
    # closed form of what the catenary reads (h << dt): S_AR(f) T(f). With "received" it lies
    # within 5 % of S in every band of 1-5 Hz (measured 12 points: see the README table for
    # the default build); with the seed's "aliased" fit it does not (T(5 Hz) = 0.16 against
    # an alias factor < 2 there: 25-35 % low at 3-5 Hz), so the bound discriminates
    edges = [1.0, 1.5, 2.0, 3.0, 5.0]
    f = np.linspace(1.0, 5.0, 801)[:-1]
    out = {}
    for tgt in ("received", "aliased"):
        field = WindField(WindParams(ar_order=4, sample_target=tgt), BUILD)
        p = field.params
        names = (p.spectrum_along, p.spectrum_cross, p.spectrum_vertical)
        S = SPECTRA[names[comp]](f, field.points[0, 2], field.mean_speed[0], p.friction_velocity)
        recv = field.models[comp].spectrum(f)[:, 0, 0] * linear_interpolation_transfer(f, DT)
        idx = np.digitize(f, edges) - 1
        out[tgt] = np.array([recv[idx == b].mean() / S[idx == b].mean() for b in range(4)])
    assert np.all(np.abs(out["received"] - 1) < 0.05), out["received"]
    assert np.any(np.abs(out["aliased"] - 1) > 0.05), out["aliased"]


def test_bad_sample_target_is_named():
    with pytest.raises(ParameterError, match=r"`sample_target` must be one of .*did you mean 'received'"):
        WindParams(sample_target="recieved")
    with pytest.raises(ParameterError, match=r"'aliased' is for `method` = 'ar' only"):
        WindParams(method="spectral", sample_target="aliased")
