"""Statistics of seeded realisations of the wind field against their targets.

Glossary: S_sim ensemble-averaged Welch spectrum over K independent 204.8 s segments;
SE its standard error across segments; S_AR the spectrum implied by the fitted AR model
(exact for the sampled process); S_t the target (seed Table 2) aliased at the sample
interval (``sample_target = "aliased"``, the seed's fit, pinned here: the other targets are
tested in ``test_wind_sample_target.py``); coh the co-coherence Re(S_ij)/sqrt(S_ii S_jj), target Davenport exp(-n D/U).
Every comparison uses a tolerance of 4 standard errors of the sampling error (estimated from
the spread across segments), so a correct generator fails it with probability < 1e-4 per
band; the realisations are seeded, so the outcome is reproducible.
"""
import numpy as np
import pytest

from ocsim_wind import SPECTRA, WindBuild, WindField, WindParams
from ocsim.line.estimators import band_means, segment_statistics
from ocsim_wind.validation import aliased_spectrum

BUILD = WindBuild(spans=1, wind_points_per_span=5)    # 12 points: 6 per wire, 10 m apart
DT = 0.1
NPERSEG = 2048
K = 64
EDGES = np.geomspace(0.02, 2.0, 11)
Z_TOL = 4.0     # 4 standard errors


def _realise(order, seed=7):
    field = WindField(WindParams(ar_order=order, seed=seed, sample_target="aliased"), BUILD)
    samples = field.fluctuation_samples(K * NPERSEG)      # (n, 3, N)
    return field, samples


@pytest.fixture(scope="module")
def ar4():
    return _realise(4)


@pytest.fixture(scope="module")
def ar64():
    return _realise(64)


def _band_spectra(samples, comp, point):
    f, auto, _ = segment_statistics(samples[:, comp, [point]], DT, NPERSEG)
    fc, bands = band_means(f, auto[:, :, 0], EDGES)          # (K, n_bands)
    return fc, f, bands.mean(axis=0), bands.std(axis=0, ddof=1) / np.sqrt(K)


def _expected_bands(f, values):
    return band_means(f, values, EDGES)[1]


@pytest.mark.parametrize("point", [0, 6])           # contact wire point 1, messenger point 7
@pytest.mark.parametrize("comp", [0, 1, 2])
def test_realised_spectra_match_the_fitted_ar_model(ar4, comp, point):
    field, samples = ar4
    fc, f, mean, se = _band_spectra(samples, comp, point)
    model_S = field.models[comp].spectrum(f)[:, point, point]
    expected = _expected_bands(f, model_S)
    z = (mean - expected) / se
    assert np.all(np.abs(z) < Z_TOL), dict(zip(np.round(fc, 3), np.round(z, 2)))


def _target_bands(field, comp, point, f):
    p = field.params
    names = (p.spectrum_along, p.spectrum_cross, p.spectrum_vertical)
    S = aliased_spectrum(SPECTRA[names[comp]], np.maximum(f, 1e-9), DT, field.points[point, 2],
                         field.mean_speed[point], p.friction_velocity)
    return _expected_bands(f, S)


@pytest.mark.parametrize("fixture", ["ar4", "ar64"])
@pytest.mark.parametrize("comp", [0, 1, 2])
def test_realised_spectra_match_the_target(request, fixture, comp):
    field, samples = request.getfixturevalue(fixture)
    fc, f, mean, se = _band_spectra(samples, comp, 0)
    z = (mean - _target_bands(field, comp, 0, f)) / se
    assert np.all(np.abs(z) < Z_TOL), dict(zip(np.round(fc, 3), np.round(z, 2)))


@pytest.mark.parametrize("comp", [0, 1, 2])
def test_seed_ar4_model_spectrum_is_close_to_the_target(comp):
    f = np.linspace(0.0, 5.0, 1025)[1:-1]
    field = WindField(WindParams(ar_order=4, sample_target="aliased"), BUILD)
    S_ar = field.models[comp].spectrum(f)[:, 0, 0]
    ratio = _expected_bands(f, S_ar) / _target_bands(field, comp, 0, f)
    # measured: the multivariate AR(4) auto-spectrum is within 3.3 % (along), 5.2 % (cross),
    # 4.2 % (vertical) of the aliased target in every band of 0.02-2 Hz; a first-order
    # model misses by up to 33 %, so this bound does discriminate
    assert np.max(np.abs(np.log(ratio))) < 0.06
    field1 = WindField(WindParams(ar_order=1, sample_target="aliased"), BUILD)
    S1 = field1.models[comp].spectrum(f)[:, 0, 0]
    ratio1 = _expected_bands(f, S1) / _target_bands(field1, comp, 0, f)
    assert np.max(np.abs(np.log(ratio1))) > 0.06


def _coherence(samples, comp, i, j):
    f, auto, cross = segment_statistics(samples[:, comp, :], DT, NPERSEG, pairs=[(i, j)])
    c = cross[(i, j)].real
    # jackknife over segments for the standard error of the ratio estimator
    def est(sel):
        return c[sel].mean(0) / np.sqrt(auto[sel, :, i].mean(0) * auto[sel, :, j].mean(0))
    full = est(np.ones(K, bool))
    loo = np.stack([est(np.arange(K) != k) for k in range(K)])
    se = np.sqrt((K - 1) / K * ((loo - loo.mean(0)) ** 2).sum(0))
    return f, full, se


@pytest.mark.parametrize("j,sep", [(1, 10.0), (5, 50.0)])
def test_coherence_matches_davenport_at_10_and_50_m(ar64, j, sep):
    field, samples = ar64
    p = field.params
    i = 0
    d = field.points[i] - field.points[j]
    assert abs(d[0]) == pytest.approx(sep)
    D = np.sqrt((p.coherence_cx * d[0])**2 + (p.coherence_cy * d[1])**2 + (p.coherence_cz * d[2])**2)
    Ubar = 0.5 * (field.mean_speed[i] + field.mean_speed[j])
    for comp in range(3):
        f, coh, se = _coherence(samples, comp, i, j)
        target = np.exp(-f * D / Ubar)
        sel = (f >= 0.02) & (f <= 2.0) & (target > 0.05)   # where there is coherence to see
        assert sel.sum() >= 3
        z = (coh[sel] - target[sel]) / se[sel]
        assert np.all(np.abs(z) < Z_TOL), (comp, np.round(f[sel], 3), np.round(z, 2))


def test_coherence_of_the_seed_ar4_model_matches_its_realisations(ar4):
    field, samples = ar4
    f, coh, se = _coherence(samples, 0, 0, 1)
    S = field.models[0].spectrum(f[1:200])
    model = S[:, 0, 1] / np.sqrt(S[:, 0, 0] * S[:, 1, 1])
    z = (coh[1:200] - model) / se[1:200]
    sel = (f[1:200] >= 0.02) & (f[1:200] <= 2.0)
    assert np.all(np.abs(z[sel]) < Z_TOL)


def test_mean_wind_speed_and_direction(ar4):
    p = WindParams()
    field = WindField(p, BUILD)
    T = 3000.0
    times = np.arange(0.0, T, DT)
    v = np.stack([field.velocity(t) for t in times])          # (n, N, 3)
    mean = v.mean(axis=0)
    # batch means over 30 blocks of 100 s (longer than the 2.5 s integral time scale)
    blocks = v.reshape(30, -1, *v.shape[1:]).mean(axis=1)
    se = blocks.std(axis=0, ddof=1) / np.sqrt(30)
    expected = field.mean_velocity
    assert np.all(np.abs(mean - expected) < Z_TOL * se)
    # direction of the mean: angle to X is gamma, attack angle in the Y-Z plane is alpha0
    m = mean[0]
    gamma = np.degrees(np.arccos(m[0] / np.linalg.norm(m)))
    alpha = np.degrees(np.arctan2(m[2], m[1]))
    e = expected[0]
    gamma_se = np.degrees(np.linalg.norm(se[0]) / np.linalg.norm(e))
    assert gamma == pytest.approx(p.deflection_angle, abs=Z_TOL * gamma_se)
    assert alpha == pytest.approx(p.attack_angle, abs=Z_TOL * gamma_se / np.sin(np.radians(80)))
    # the exact mean vector has exactly these angles and the log-law speed
    assert np.degrees(np.arccos(e[0] / np.linalg.norm(e))) == pytest.approx(80.0, abs=1e-12)
    assert np.degrees(np.arctan2(e[2], e[1])) == pytest.approx(20.0, abs=1e-12)
    assert np.linalg.norm(e) == pytest.approx(20.0, rel=1e-12)   # reference height = 5.3 m
