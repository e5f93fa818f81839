"""Tools that check a wind field against its targets (pure numpy/scipy, used by the tests,
``ocsim wind-check`` and the benchmark).

- :func:`aliased_spectrum`: the spectrum of the continuous target process sampled every dt
  (what a sampled generator can at best reproduce): S_a(f) = sum_m S(f + m/dt) + S(m/dt - f).
- :func:`implied_correlations`: R(0..L) implied by a fitted AR model, from the stationary
  covariance of its companion form (scipy.linalg.solve_discrete_lyapunov).
- :func:`sample_target_spectrum`: the spectrum the samples must carry (``sample_target``).
- :func:`check_targets`: everything ``ocsim wind-check`` sets a simulated field against (the
  master calls it in a subprocess). The estimators of the simulated series are the master's
  (``orchestrator/line/estimators.py``).
"""
from __future__ import annotations

import numpy as np
from scipy import linalg, signal

from .autoregressive import ARModel
from .interpolation import sample_design


def aliased_spectrum(spectrum, f, dt: float, z: float, U: float, u_star: float,
                     terms: int = 400) -> np.ndarray:
    """[(m/s)^2/Hz] one-sided spectrum of the target sampled at dt, at f [Hz] < 1/(2 dt)."""
    f = np.asarray(f, dtype=float)
    fs = 1.0 / dt
    total = spectrum(f, z, U, u_star)
    for m in range(1, terms + 1):
        total = total + spectrum(m * fs + f, z, U, u_star) + spectrum(m * fs - f, z, U, u_star)
    return total


def implied_correlations(model: ARModel, lags: int) -> np.ndarray:
    """Correlation matrices R(0..lags) of the stationary process the AR model generates,
    shape (lags + 1, N, N)."""
    A = model.coefficients
    p, N, _ = A.shape
    F = np.zeros((p * N, p * N))
    F[:N, :] = model.stacked
    F[N:, :-N] = np.eye((p - 1) * N)
    Q = np.zeros((p * N, p * N))
    Q[:N, :N] = model.noise_factor @ model.noise_factor.T
    G = linalg.solve_discrete_lyapunov(F, Q)       # covariance of [V_t; ...; V_{t-p+1}]
    R = [G[:N, k * N:(k + 1) * N] for k in range(p)]   # E[V_t V_{t-k}^T]
    while len(R) <= lags:
        R.append(sum(A[i] @ R[len(R) - 1 - i] for i in range(p)))
    return np.stack(R[:lags + 1])


def sample_target_spectrum(params, spectrum, f, z: float, U: float) -> np.ndarray:
    """[(m/s)^2/Hz] the spectrum the samples must carry at f [Hz] (< 1/(2 dt)) by
    ``params.sample_target`` (:mod:`.interpolation`): aliased, band-limited, or received."""
    dt, u_star = params.sample_interval, params.friction_velocity
    band, weight = sample_design(params.sample_target, dt)
    if band is None:
        return aliased_spectrum(spectrum, f, dt, z, U, u_star)
    return spectrum(f, z, U, u_star) * weight(f)


def check_targets(params: dict, nperseg: int, band_bins: int, partner_offsets,
                  build: dict | None = None) -> dict:
    """What ``ocsim wind-check`` compares a simulated field with.

    Parameters
    ----------
    params : dict
        WindParams field values (missing ones take their defaults).
    nperseg : int
        Samples per segment of the simulated spectra (Welch, Hann window).
    band_bins : int
        Frequency bins averaged into one band of the coherence estimate.
    partner_offsets : sequence of int
        Offsets (in points along the contact wire) of the points whose coherence with the
        reference point (the middle of the contact wire) is checked.
    build : dict, optional
        WindBuild counts (default: the default build, 102 points).

    Returns a dict of plain lists: the resolved parameters; ``f`` [Hz] the segment
    frequencies (as :func:`segment_statistics` gives them) and ``f_band`` [Hz] the band centres;
    ``point`` (0-based reference point); the point layout (``points`` (N, 3) [m],
    ``points_per_wire``); the mean wind (``mean_velocity`` (N, 3), ``mean_speed`` (N,) [m/s],
    ``axes`` (3, 3), ``friction_velocity`` [m/s]); per component c, at the point for f > 0,
    the spectrum the samples must carry (``target_psd[c]``, :func:`sample_target_spectrum`),
    the continuous target (``continuous_psd[c]``) and the generator's own spectrum
    (``model_psd[c]``: the AR model's; for ``spectral`` the target itself, which its ensemble
    reproduces pointwise), all (m/s)^2/Hz; the target variance; the generator's co-coherence
    with each partner in the bands of ``f_band`` (``model_coherence[c][k]``: band sums of the
    cross-spectrum over sqrt of the band sums of the auto-spectra, as the estimator forms them;
    the AR model's spectra, for ``spectral`` the target's with exact Davenport coherence);
    ``model_label``.
    """
    from dataclasses import asdict, replace

    from .correlation import coherence_distance, davenport
    from .field import WindField
    from .parameters import WindBuild, WindParams
    from .spectra import SPECTRA, VARIANCE_FACTOR

    p = WindParams(**params)
    spectral = p.method == "spectral"
    # the spectral generator is not needed for the targets (its ensemble is the target)
    field = WindField(replace(p, turbulence=False) if spectral else p, WindBuild(**(build or {})))
    f_all, _ = signal.welch(np.zeros(nperseg), fs=1.0 / p.sample_interval, window="hann",
                            nperseg=nperseg)
    f = f_all[f_all > 0]
    nb = (len(f_all) - 1) // band_bins
    fb = f_all[1 + np.arange(nb * band_bins).reshape(nb, band_bins)].mean(1)
    i = field.build.points_per_wire // 2
    names = (p.spectrum_along, p.spectrum_cross, p.spectrum_vertical)
    out = {"params": asdict(p), "f": f_all, "f_band": fb, "point": i, "points": field.points,
           "points_per_wire": field.build.points_per_wire, "mean_velocity": field.mean_velocity,
           "mean_speed": field.mean_speed, "axes": field.axes,
           "friction_velocity": p.friction_velocity, "target_psd": [], "continuous_psd": [],
           "model_psd": [], "variance_target": [], "model_coherence": [],
           "model_label": "spectral (= target)" if spectral else f"AR({p.ar_order}) model"}
    z, U = field.points[i, 2], field.mean_speed[i]
    D = coherence_distance(field.points, p.coherence_cx, p.coherence_cy, p.coherence_cz)
    fbins = f_all[1 + np.arange(nb * band_bins)]
    for c, name in enumerate(names):
        Sar = None if spectral else field.models[c].spectrum(fbins)
        target = sample_target_spectrum(p, SPECTRA[name], f, z, U)
        out["target_psd"].append(target)
        out["continuous_psd"].append(SPECTRA[name](f, z, U, p.friction_velocity))
        out["variance_target"].append(VARIANCE_FACTOR[name] * p.friction_velocity**2)
        # the co-coherence of a band as the estimator forms it: the band sums of the model's
        # cross- and auto-spectra over the band's bins (not the coherence at the band centre,
        # which differs where the coherence curves within a band)
        coh = []
        for k in partner_offsets:
            j = i + k
            if spectral:
                Sj = SPECTRA[name](fbins, field.points[j, 2], field.mean_speed[j],
                                   p.friction_velocity)
                Si = SPECTRA[name](fbins, z, U, p.friction_velocity)
                Sij = np.sqrt(Si * Sj) * davenport(fbins, D[i, j], 0.5 * (U + field.mean_speed[j]))
            else:
                Sm = Sar[:, [i, j]][:, :, [i, j]]
                Si, Sj, Sij = Sm[:, 0, 0], Sm[:, 1, 1], Sm[:, 0, 1]
            coh.append(Sij.reshape(nb, band_bins).sum(1) / np.sqrt(
                Si.reshape(nb, band_bins).sum(1) * Sj.reshape(nb, band_bins).sum(1)))
        out["model_coherence"].append(coh)
        out["model_psd"].append(target if spectral else field.models[c].spectrum(f)[:, i, i])
    return out
