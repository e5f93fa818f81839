"""Post-processing against closed forms and hand-computed values.

Glossary
--------
fs      sample rate [Hz]
|H|²    gain of the zero-phase (forward–backward) filter
φ, σ²   AR coefficients (x_t = Σ φ_i x_{t−i} + e_t) and innovation variance
ρ_k     autocorrelation coefficients; r_k = r_0 ρ_k
b       seed eq. 16 index ∫|x(t) − x(0)| dt [m·s]; for x = a·t: b = |a| t_u² / 2
L       span length [m]
"""

import numpy as np
import pytest
import scipy.signal

from ocsim.line import postprocess as pp
from ocsim.line.en50318 import check_en50318

FS = 1000.0


def db(g):
    return 20 * np.log10(np.maximum(g, 1e-300))  # (gain is 0 at fs/2); g = |H|² is the amplitude gain of the zero-phase filter


def test_filter_passband_ripple_and_stopband_attenuation():
    f_pass = np.linspace(0.0, 20.0, 401)
    g_pass = pp.zero_phase_response(f_pass, FS)
    # zero phase doubles the 0.05 dB one-pass ripple: within 0.1 dB (+1e-9 for rounding)
    assert db(g_pass).min() >= -0.1 - 1e-9 and db(g_pass).max() <= 1e-9
    assert pp.zero_phase_response([0.0], FS)[0] == pytest.approx(1.0, abs=1e-12)  # odd order
    assert db(pp.zero_phase_response([25.0], FS))[0] <= -55.0
    assert db(pp.zero_phase_response(np.linspace(30.0, FS / 2, 500), FS)).max() <= -95.0


def test_filter_in_time_domain_keeps_10_hz_without_phase_and_removes_40_hz():
    t = np.arange(0, 4.0, 1 / FS)
    low = 50.0 * np.sin(2 * np.pi * 10.0 * t)
    high = 30.0 * np.sin(2 * np.pi * 40.0 * t)
    out = pp.filter_contact_force(120.0 + low + high, FS)
    mid = slice(1000, 3000)  # 1 s away from both ends: edge transients have decayed
    # 0.1 dB ≤ 1.2 % of the 50 N amplitude; 40 Hz attenuated ≥ 95 dB → < 0.003 N
    assert np.max(np.abs(out[mid] - 120.0 - low[mid])) < 0.012 * 50.0 + 0.003
    # zero phase: the filtered 10 Hz peak sits on the same sample as the original
    lag = np.argmax(np.correlate(out[mid] - 120.0, low[mid], "full")) - (2000 - 1)
    assert lag == 0
    assert np.mean(out[mid]) == pytest.approx(120.0, abs=1e-3)  # DC gain exactly 1 (odd order)


def test_filter_rejects_bad_sample_rate():
    with pytest.raises(ValueError, match="`cutoff`"):
        pp.contact_force_sos(30.0)  # 20 Hz is above fs/2 = 15 Hz


# hand-computed statistics -------------------------------------------------------------------
POS = np.array([235, 240, 255, 265, 275, 285, 295, 305, 335, 359.9, 360, 400.0])
FILT = np.array([900, 100, 120, 80, 110, 90, 130, 70, 100, 100, -500, 0.0])
RAW = np.array([0, 100, 0, 80, 110, 90, 130, 0, 100, 100, 0, 0.0])


def test_contact_statistics_hand_computed():
    L = 60.0
    uplift = np.zeros((12, 11))
    uplift[3, 0] = 0.100  # support 1: outside spans 5–6, must be ignored
    uplift[5, 5] = 0.052  # support 6 (column 5)
    uplift[7, 6] = 0.040  # support 7
    s = pp.contact_statistics(FILT, POS, [5, 6], L, force_raw=RAW, uplift=uplift)
    assert tuple(s) == pp.STATISTICS_KEYS
    # in spans 5–6 (240 ≤ x < 360): samples 1…9: 100,120,80,110,90,130,70,100,100
    mean = 900 / 9
    std = np.sqrt((0 + 400 + 400 + 100 + 100 + 900 + 900 + 0 + 0) / 9)
    assert s["mean"] == pytest.approx(mean, rel=1e-12)
    assert s["std"] == pytest.approx(std, rel=1e-12)
    assert s["stat_max"] == pytest.approx(mean + 3 * std, rel=1e-12)
    assert s["stat_min"] == pytest.approx(mean - 3 * std, rel=1e-12)
    assert (s["max"], s["min"]) == (130.0, 70.0)
    assert s["contact_loss_percent"] == pytest.approx(100 * 2 / 9, rel=1e-12)  # raw zeros at 255, 305
    assert s["uplift_max_mm"] == pytest.approx(52.0, rel=1e-12)
    assert s["spans_evaluated"] == [5, 6]


def test_uplift_is_that_of_the_pantographs_own_passage():
    """Support 7 (x = 360 m, column 6) of spans 5-6 lifts by 80 mm while this pantograph is far
    away (another pantograph's passage) and by 30 mm 20 m after this one passed it."""
    L = 60.0
    x = np.array([100.0, 230.0, 250.0, 300.0, 359.0, 380.0, 395.0, 500.0])
    f = np.full(x.shape, 100.0)
    uplift = np.zeros((8, 11))
    uplift[0, 6] = 0.080       # this pantograph at 100 m: not its passage
    uplift[7, 5] = 0.070       # at 500 m: not its passage either
    uplift[5, 6] = 0.030       # at 380 m: within half a span (30 m) after span 6: counted
    uplift[6, 6] = 0.090       # at 395 m: more than half a span after: not counted
    s = pp.contact_statistics(f, x, [5, 6], L, uplift=uplift)
    assert s["uplift_max_mm"] == pytest.approx(30.0, rel=1e-12)
    uplift[1, 4] = 0.040       # at 230 m: within half a span before span 5 (support 5): counted
    assert pp.contact_statistics(f, x, [5, 6], L, uplift=uplift)["uplift_max_mm"] == \
        pytest.approx(40.0, rel=1e-12)
    with pytest.raises(ValueError, match="`uplift` has 7 samples but `position` has 8"):
        pp.contact_statistics(f, x, [5, 6], L, uplift=uplift[:7])


def test_contact_statistics_without_uplift_and_errors():
    s = pp.contact_statistics(FILT, POS, [6], 60.0)
    assert s["uplift_max_mm"] is None
    assert s["contact_loss_percent"] == 0.0  # filtered force in span 6 never ≤ 0
    with pytest.raises(ValueError, match="No sample of `position`"):
        pp.contact_statistics(FILT, POS, [9], 60.0)
    with pytest.raises(ValueError, match="`spans`"):
        pp.contact_statistics(FILT, POS, [0], 60.0)


def test_span_mask_boundaries():
    mask = pp.span_mask([0.0, 59.999, 60.0, 119.9, 120.0], [2], 60.0)
    assert mask.tolist() == [False, False, True, True, False]
    assert pp.span_supports([5, 6]) == [5, 6, 7]


# spectra ------------------------------------------------------------------------------------
PHI = np.array([0.75, -0.5])


def ar2_autocorrelation(phi, sigma2, n):
    """Closed form: ρ1 = φ1/(1−φ2), ρk = φ1ρ(k−1) + φ2ρ(k−2); r0 = σ²/(1 − φ1ρ1 − φ2ρ2)."""
    rho = [1.0, phi[0] / (1 - phi[1])]
    for _ in range(2, n):
        rho.append(phi[0] * rho[-1] + phi[1] * rho[-2])
    rho = np.array(rho)
    r0 = sigma2 / (1 - phi[0] * rho[1] - phi[1] * rho[2])
    return r0 * rho


def ar2_spectrum(f, fs, phi, sigma2):
    k = np.arange(1, 3)
    return 2 * sigma2 / fs / np.abs(1 - np.exp(-2j * np.pi * np.outer(f, k) / fs) @ phi) ** 2


def test_yule_walker_exact_from_autocorrelation():
    r = ar2_autocorrelation(PHI, 2.0, 6)
    phi, s2 = pp.yule_walker_from_autocorrelation(r, 2)
    assert phi == pytest.approx(PHI, abs=1e-12)
    assert s2 == pytest.approx(2.0, rel=1e-12)
    # a higher order on an AR(2) autocorrelation gives zero extra coefficients
    phi4, _ = pp.yule_walker_from_autocorrelation(r, 4)
    assert phi4 == pytest.approx([*PHI, 0, 0], abs=1e-12)


def test_ar_spectrum_integrates_to_the_variance():
    # one-sided S over [0, fs/2] integrates to r0 (Wiener–Khinchin)
    fs = 50.0
    r0 = ar2_autocorrelation(PHI, 1.0, 3)[0]
    f = np.linspace(0, fs / 2, 200001)
    assert np.trapezoid(ar2_spectrum(f, fs, PHI, 1.0), f) == pytest.approx(r0, rel=1e-6)


def test_yule_walker_recovers_ar2_spectrum_from_samples():
    n, fs = 2**16, 50.0
    e = np.random.default_rng(20180611).standard_normal(n + 1000)
    x = scipy.signal.lfilter([1.0], [1.0, -PHI[0], -PHI[1]], e)[1000:] + 3.0  # mean is removed
    f, S, phi, s2 = pp.ar_spectrum(x, fs, order=2, n_freq=257)
    # asymptotic std of YW estimates for AR(2): sqrt((1 − φ2²)/n); 4σ bound
    sd = np.sqrt((1 - PHI[1] ** 2) / n)
    assert phi == pytest.approx(PHI, abs=4 * sd)
    assert s2 == pytest.approx(1.0, abs=4 * np.sqrt(2 / n))  # Var(σ̂²) ≈ 2σ⁴/n
    # spectrum tolerance: the worst change of S over φ perturbed by ±4σ and σ² by ±4 sd
    S_true = ar2_spectrum(f, fs, PHI, 1.0)
    worst = max(np.max(np.abs(ar2_spectrum(f, fs, PHI + d, 1.0 + ds) / S_true - 1))
                for d in ([4 * sd, 4 * sd], [4 * sd, -4 * sd], [-4 * sd, 4 * sd], [-4 * sd, -4 * sd])
                for ds in (4 * np.sqrt(2 / n), -4 * np.sqrt(2 / n)))
    assert np.max(np.abs(S / S_true - 1)) <= worst


def test_downsample_keeps_a_low_frequency_sine():
    t = np.arange(0, 20.0, 1e-3)
    y, fs = pp.downsample(np.sin(2 * np.pi * 1.0 * t), 1000.0, 20.0)
    assert fs == 20.0 and y.size == 400  # stages 10 × 5
    ref = np.sin(2 * np.pi * 1.0 * np.arange(400) / fs)
    # FIR anti-alias filters pass 1 Hz (at most 0.05 of the new Nyquist) to < 1 %; edges excluded
    assert np.max(np.abs(y[40:-40] - ref[40:-40])) < 0.01


def test_welch_white_noise_level():
    fs, sigma = 100.0, 2.0
    x = np.random.default_rng(7).normal(0.0, sigma, 2**16)
    f, S = pp.welch_spectrum(x, fs, nperseg=256)
    # one-sided white PSD 2σ²/fs; ~500 segments × 127 bins: 3 % is > 6 sampling std
    assert np.mean(S[1:-1]) == pytest.approx(2 * sigma**2 / fs, rel=0.03)


# seed eq. 16 --------------------------------------------------------------------------------
def test_displacement_indices_closed_form_linear():
    t = np.linspace(0.0, 80.0, 801)
    a, c = 0.003, -0.004
    b = pp.displacement_indices(t, 0.2 + a * t, -0.1 + c * t)
    # trapezoid is exact for |x − x0| linear in t: b = |a| t_u²/2
    assert b["b_p"] == pytest.approx(abs(a) * 80**2 / 2, rel=1e-12)
    assert b["b_v"] == pytest.approx(abs(c) * 80**2 / 2, rel=1e-12)
    assert b["b_g"] == pytest.approx(np.hypot(a, c) * 80**2 / 2, rel=1e-12)


def test_displacement_indices_sine():
    w = 2 * np.pi * 0.5
    t = np.linspace(0.0, 8.0, 80001)  # 4 periods of sin(ω t)
    b = pp.displacement_indices(t, np.sin(w * t), np.zeros_like(t))
    # ∫|sin ωt| over 4 periods = 4·(4/ω); trapezoid error O(Δt²) ~ 1e-8 relative
    assert b["b_p"] == pytest.approx(16 / w, rel=1e-6)
    assert b["b_v"] == 0.0 and b["b_g"] == pytest.approx(b["b_p"], rel=1e-12)


# along spans, boxplots ----------------------------------------------------------------------
def test_max_deviation_along_spans():
    x = np.arange(0.0, 600.01, 10.0)
    shape = np.sin(np.pi * (x % 60) / 60)  # 1 at mid-span, 0 at supports
    t = np.linspace(0, 1, 101)  # samples t = 0.25 and 0.75, the extremes of sin 2πt
    d = np.outer(np.sin(2 * np.pi * t), 0.05 * shape)
    res = pp.max_deviation_along_spans(d, x, spans=[5, 6], span_length=60.0)
    assert res["x"][0] == 240.0 and res["x"][-1] == 360.0 and res["x"].size == 13
    i_mid = np.flatnonzero(res["x"] == 270.0)[0]
    assert res["max_abs"][i_mid] == pytest.approx(0.05, rel=1e-12)
    assert res["max"][i_mid] == pytest.approx(0.05, rel=1e-12)
    assert res["min"][i_mid] == pytest.approx(-0.05, rel=1e-12)
    i_support = np.flatnonzero(res["x"] == 300.0)[0]
    assert res["max_abs"][i_support] == pytest.approx(0.0, abs=1e-15)


def test_boxplot_stats():
    s = pp.boxplot_stats(np.arange(1, 10.0))
    assert (s["median"], s["q1"], s["q3"], s["whislo"], s["whishi"]) == (5, 3, 7, 1, 9)
    s = pp.boxplot_stats([*np.arange(1, 10.0), 100.0], whis=1.5)
    assert s["whishi"] == 9.0 and s["max"] == 100.0  # 100 is beyond q3 + 1.5·IQR


def test_check_en50318_rows():
    stats = {"mean": 115.0, "std": 35.0, "stat_max": 220.0, "stat_min": 10.0, "max": 200.0,
             "min": 29.9, "uplift_max_mm": None, "contact_loss_percent": 0.0}
    rows = {r["quantity"]: r for r in check_en50318(stats, 300)}
    assert rows["mean"]["inside"] and rows["std"]["inside"] and rows["contact_loss_percent"]["inside"]
    assert not rows["min"]["inside"]  # 29.9 N < 30 N
    assert not rows["uplift_max_mm"]["inside"]  # not recorded is not a pass
    assert (rows["stat_min"]["low"], rows["stat_min"]["high"]) == (-5.0, 20.0)
    with pytest.raises(ValueError, match="`speed_kmh`"):
        check_en50318(stats, 320)


def test_displacement_indices_with_a_given_reference():
    # x = d (constant) from the still-air state 0: b = |d| t_u; about x(0) it would be 0
    t = np.linspace(0.0, 10.0, 101)
    xp, xv = np.full(101, 0.03), np.full(101, -0.04)
    b = pp.displacement_indices(t, xp, xv, reference=(0.0, 0.0))
    assert b["b_p"] == pytest.approx(0.3, rel=1e-12)
    assert b["b_v"] == pytest.approx(0.4, rel=1e-12)
    assert b["b_g"] == pytest.approx(0.5, rel=1e-12)
    assert pp.displacement_indices(t, xp, xv)["b_g"] == 0.0
