"""The spectral-representation wind generator (``method = "spectral"``) against its targets.

Glossary: S_t the continuous target spectrum (seed Table 2), band-limited at the Nyquist
frequency f_N = 1/(2 dt) (``sample_target = "band-limited"``, pinned here; "received" is tested
in ``test_wind_sample_target.py``) (the generator puts no power above it, so the sampled series has no
aliased power); S_sim the ensemble-averaged Welch spectrum over K independent realisations
(one 204.8 s segment per seed: the segments of one realisation share their harmonic
amplitudes, so only independent seeds give a valid standard error); SE its standard error
across realisations; coh the co-coherence Re(S_ij)/sqrt(S_ii S_jj), target Davenport
exp(-n D/U); f_k, df the harmonics and their spacing; G the generator's coefficient matrix.
Statistical comparisons use 4 standard errors of the sampling error (estimated from the
spread across realisations): a correct generator fails one band with probability < 1e-4.
"""
import tracemalloc

import numpy as np
import pytest

from ocsim.line.estimators import band_means, segment_statistics
from ocsim_wind import SPECTRA, VARIANCE_FACTOR, WindBuild, WindField, WindParams
from ocsim_wind.errors import ParameterError
from ocsim_wind.validation import aliased_spectrum

BUILD = WindBuild(spans=1, wind_points_per_span=5)    # 12 points: 6 per wire, 10 m apart
DT = 0.1
NPERSEG = 2048
K = 48
EDGES = np.geomspace(0.02, 2.0, 11)
Z_TOL = 4.0     # 4 standard errors


def _field(seed=7, **kw):
    kw.setdefault("sample_target", "band-limited")
    return WindField(WindParams(method="spectral", seed=seed, **kw), BUILD)


@pytest.fixture(scope="module")
def ensemble():
    """K independent realisations, one segment each: (K*NPERSEG, 3, N)."""
    return np.concatenate([_field(seed=100 + k).fluctuation_samples(NPERSEG)
                           for k in range(K)])


def _target(field, comp, point, f):
    p = field.params
    names = (p.spectrum_along, p.spectrum_cross, p.spectrum_vertical)
    return SPECTRA[names[comp]](f, field.points[point, 2], field.mean_speed[point],
                                p.friction_velocity)


@pytest.mark.parametrize("point", [0, 3, 6])    # contact wire points 1, 4; messenger point 7
@pytest.mark.parametrize("comp", [0, 1, 2])
def test_realised_spectra_match_the_continuous_target(ensemble, comp, point):
    field = _field()
    f, auto, _ = segment_statistics(ensemble[:, comp, [point]], DT, NPERSEG)
    fc, bands = band_means(f, auto[:, :, 0], EDGES)
    mean, se = bands.mean(0), bands.std(0, ddof=1) / np.sqrt(K)
    expected = band_means(f, _target(field, comp, point, np.maximum(f, 1e-9)), EDGES)[1]
    z = (mean - expected) / se
    assert np.all(np.abs(z) < Z_TOL), dict(zip(np.round(fc, 3), np.round(z, 2)))


def test_the_target_is_not_the_aliased_one_near_the_catenary_modes(ensemble):
    # the AR path matches the aliased target; this generator does not alias: at 1.3-2 Hz the
    # aliased Kaimal is > 10 % above the continuous one (dt = 0.1 s), and the realisations
    # must sit on the continuous target there, measurably below the aliased one
    field = _field()
    f, auto, _ = segment_statistics(ensemble[:, 0, [0]], DT, NPERSEG)
    sel = (f >= 1.3) & (f <= 2.0)
    p = field.params
    args = (field.points[0, 2], field.mean_speed[0], p.friction_velocity)
    cont = SPECTRA["kaimal"](f[sel], *args).mean()
    alias = aliased_spectrum(SPECTRA["kaimal"], f[sel], DT, *args).mean()
    assert alias / cont > 1.10
    per_seed = auto[:, sel, 0].mean(1)
    mean, se = per_seed.mean(), per_seed.std(ddof=1) / np.sqrt(K)
    assert abs(mean - cont) < Z_TOL * se
    assert alias - mean > Z_TOL * se


def _band_coherence(samples, comp, i, j, target_of_f):
    """Co-coherence and the target averaged over the bands of EDGES where the target exceeds
    0.05 (where there is coherence to see), with jackknife standard errors across
    realisations (bands, not bins: bins of a Hann-windowed Welch estimate are correlated and
    the ratio estimator is skewed near coh = 1; a band mean is close to normal)."""
    f, auto, cross = segment_statistics(samples[:, comp, :], DT, NPERSEG, pairs=[(i, j)])
    c = cross[(i, j)].real
    target = target_of_f(f)
    keep = (target > 0.05) & (f >= EDGES[0]) & (f < EDGES[-1])

    def est(sel):
        coh = c[sel].mean(0) / np.sqrt(auto[sel, :, i].mean(0) * auto[sel, :, j].mean(0))
        return band_means(f[keep], coh[keep], edges)[1]
    edges = EDGES[EDGES <= f[keep].max() * 1.0001]
    edges = np.append(edges, f[keep].max() * 1.0001) if edges[-1] < f[keep].max() else edges
    full = est(np.ones(K, bool))
    loo = np.stack([est(np.arange(K) != k) for k in range(K)])
    se = np.sqrt((K - 1) / K * ((loo - loo.mean(0)) ** 2).sum(0))
    return full, band_means(f[keep], target[keep], edges)[1], se


@pytest.mark.parametrize("j,sep", [(1, 10.0), (5, 50.0), (6, 0.0)])   # 6: messenger above 1
def test_coherence_matches_davenport(ensemble, j, sep):
    field = _field()
    p = field.params
    i = 0
    d = field.points[i] - field.points[j]
    assert abs(d[0]) == pytest.approx(sep)
    D = np.sqrt((p.coherence_cx * d[0])**2 + (p.coherence_cy * d[1])**2
                + (p.coherence_cz * d[2])**2)
    Ubar = 0.5 * (field.mean_speed[i] + field.mean_speed[j])
    for comp in range(3):
        coh, target, se = _band_coherence(ensemble, comp, i, j,
                                          lambda f: np.exp(-f * D / Ubar))
        assert len(coh) >= 2
        z = (coh - target) / se
        assert np.all(np.abs(z) < Z_TOL), (comp, np.round(coh, 3), np.round(z, 2))


def test_first_point_carries_the_target_variance_exactly():
    # deterministic part: C_1k = sqrt(2 df) H_11(f_k) e^{i phi}, so the variance of point 1
    # is sum_k |C_1k|^2 / 2 = sum_k S(f_k) df whatever the phases (rounding only: 1e-12)
    field = _field()
    gen = field.spectral
    N = len(field.points)
    G = gen.coefficients.matrix
    for comp, name in enumerate(("kaimal", "tieleman", "panofsky")):
        row = G[comp * N]
        var = 0.5 * np.sum(row**2)
        expected = np.sum(_target(field, comp, 0, gen.frequencies)) * gen.df
        assert var == pytest.approx(expected, rel=1e-12)
        # and the jittered-midpoint sum is the integral of S up to f_N: for
        # n S/u*^2 = a f/(1 + b f)^c the part above f_N is the variance times
        # (1 + b f_N z/U)^(1 - c); stratified sampling error < 1e-3 of it at df = 1.2 mHz
        b, c = {"kaimal": (50.0, 5 / 3), "tieleman": (20.16, 5 / 3), "panofsky": (4.0, 2.0)}[name]
        p = field.params
        monin = 0.5 / DT * field.points[0, 2] / field.mean_speed[0]
        total = VARIANCE_FACTOR[name] * p.friction_velocity**2
        assert var == pytest.approx(total * (1.0 - (1.0 + b * monin) ** (1.0 - c)), rel=1e-3)


def test_same_seed_is_bit_identical_and_another_seed_differs():
    fields = _field(seed=3), _field(seed=3), _field(seed=4)
    a, b, c = (np.stack([fd.velocity(t) for t in np.arange(0, 5, 0.07)]) for fd in fields)
    np.testing.assert_array_equal(a, b)
    assert np.all(a != c)


def test_any_step_sequence_gives_bit_identical_values():
    # the same times reached by t0 + k h for h = 1 ms, 7 ms, 50 ms and by a random walk
    h = {0.001: _field(seed=5), 0.05: _field(seed=5), 0.007: _field(seed=5)}
    values = {}
    for step, field in h.items():
        k_end = int(round(2.45 / step))
        got = {}
        for k in range(k_end + 1):
            t = k * step
            got[round(t, 9)] = field.velocity(t)
        values[step] = got
    keys = set(values[0.001]) & set(values[0.05]) & set(values[0.007])
    assert len(keys) == 8                       # 0, 0.35, ..., 2.45 s: multiples of 7 and 50 ms
    for key in keys:
        np.testing.assert_array_equal(values[0.001][key], values[0.05][key])
        np.testing.assert_array_equal(values[0.001][key], values[0.007][key])
    # random access: a fresh field asked for t = 300.05 s first equals one stepped there
    stepped = _field(seed=5)
    for k in range(0, 6002):
        stepped.velocity(k * 0.05)
    np.testing.assert_array_equal(_field(seed=5).velocity(300.05), stepped.velocity(300.05))


def test_block_samples_equal_the_stepped_samples_to_rounding():
    field = _field(seed=9)
    block = field.spectral.samples(995, 1100)            # crosses two block boundaries
    one = np.stack([field.spectral.sample(n) for n in (995, 1506, 1507, 2094)])
    sigma = np.sqrt(field.fluctuation_samples(2000).var(axis=0))
    # phasor products drift by ~1e-13 over a block: 1e-10 of sigma is far above rounding
    # and far below any wrong phase or index
    np.testing.assert_allclose(block[[0, 511, 512, 1099]], one, rtol=0, atol=1e-10 * sigma.max())


def test_memory_does_not_grow_with_duration():
    field = _field(seed=2)
    N = len(field.points)
    Kh = field.params.harmonics
    # the coefficients are all it keeps: G (3N, 2K) and the K cycles per sample
    assert field.spectral.nbytes == 8 * (3 * N * 2 * Kh + Kh)
    field.velocity(10.0)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for k in range(5000):                       # 500 s at the sample interval
        field.velocity(10.0 + k * DT)
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    # a generator that kept its samples would grow by 3*N*8 bytes per sample (1.4 MB
    # here); 64 kB allows for interpreter caches
    assert grown < 64 * 1024


def test_bad_method_and_harmonics_name_the_parameter():
    with pytest.raises(ParameterError, match=r"`method` must be one of .*'spectal'.*did you mean 'spectral'"):
        WindParams(method="spectal")
    with pytest.raises(ParameterError, match=r"`harmonics` must be an integer >= 1, got 0"):
        WindParams(method="spectral", harmonics=0)


def test_no_turbulence_gives_the_mean_wind():
    field = WindField(WindParams(method="spectral", turbulence=False), BUILD)
    np.testing.assert_array_equal(field.velocity(3.3), field.mean_velocity)
