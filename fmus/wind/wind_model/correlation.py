"""Spatial coherence and correlation matrices of the target cross-spectra.

Davenport coherence between points i and j (REFERENCE-DATA.md §5):
    coh_ij(n) = exp(-n * D_ij / U_ij),  D_ij = sqrt((Cx dx)^2 + (Cy dy)^2 + (Cz dz)^2),
    U_ij = (U_i + U_j) / 2,   S_ij(n) = sqrt(S_i(n) S_j(n)) coh_ij(n).
Wiener-Khinchin (seed eq. 2, read over frequency in Hz, SPEC.md §6):
    R_ij(tau) = integral_0^inf S_ij(n) cos(2 pi n tau) dn    for one-sided S in (m/s)^2/Hz.
Auto-correlations (D = 0) are integrated to infinity with QUADPACK's Fourier-weighted rule
(scipy.integrate.quad, weight="cos"); pairs with D > 0 by composite Gauss-Legendre on
geometrically graded panels up to where the coherence has decayed below exp(-40).
"""
from __future__ import annotations

import numpy as np
from scipy import integrate

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_DECAY = 40.0   # coherence below exp(-40) is treated as zero


def coherence_distance(points: np.ndarray, cx: float, cy: float, cz: float) -> np.ndarray:
    """[m] weighted separation D_ij, shape (N, N), from ``points`` [m] shape (N, 3)."""
    d = points[:, None, :] - points[None, :, :]
    return np.sqrt((cx * d[..., 0]) ** 2 + (cy * d[..., 1]) ** 2 + (cz * d[..., 2]) ** 2)


def davenport(n, distance, mean_speed_pair):
    """[-] Davenport coherence exp(-n D / U) for n [Hz], D [m], U [m/s] (broadcast)."""
    return np.exp(-np.asarray(n) * distance / mean_speed_pair)


def _quad_correlation(func, tau: float, band=None) -> float:
    """∫ func(n) cos(2π n τ) dn from 0 to ``band`` [Hz] (None: to infinity), by QUADPACK.
    The integral is split at the spectral knee (1 Hz) so QUADPACK sees the decay, except the
    Fourier integral to infinity (QAWF takes the whole half-line)."""
    top = np.inf if band is None else band
    if tau == 0.0:
        options = dict(limit=500, epsabs=0.0, epsrel=1e-10)
    else:
        options = dict(weight="cos", wvar=2.0 * np.pi * tau, limit=500)
        if band is None:
            options["limlst"] = 200
    split = top > 1.0 and (tau == 0.0 or band is not None)
    cuts = [0.0, 1.0, top] if split else [0.0, top]
    total = 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        val, _ = integrate.quad(func, a, b, **options)
        total += val
    return total


def _panels(n_cut: float, tau_max: float) -> np.ndarray:
    """Panel edges [Hz] from 0 to n_cut: one panel to 1e-5 Hz, then geometric (ratio 1.15),
    with a width cap of 1/(8 tau_max) so the cosine is resolved at every lag."""
    edges = [0.0, 1e-5]
    cap = np.inf if tau_max == 0 else 1.0 / (8.0 * tau_max)
    while edges[-1] < n_cut:
        edges.append(min(edges[-1] + min(0.15 * edges[-1], cap), n_cut))
    return np.asarray(edges)


def correlation_matrices(spectrum, points, mean_speed, u_star, coefficients, dt, order,
                         band=None, weight=None, distance=None):
    """Correlation matrices R(j dt), j = 0..order, of one wind component.

    With ``band`` [Hz] (and ``weight``, a callable factor on the spectrum, [-]) the integral is
    R_ij(tau) = integral_0^band S_ij(n) weight(n) cos(2 pi n tau) dn instead (the target the
    samples must carry, :mod:`.interpolation`); without, to infinity (the seed's).

    Parameters
    ----------
    spectrum : callable, S(n, z, U, u_star) [(m/s)^2/Hz]
    points : ndarray, [m] shape (N, 3)
    mean_speed : ndarray, [m/s] mean speed at each point, shape (N,)
    u_star : float, [m/s] friction velocity
    coefficients : (cx, cy, cz) Davenport decay coefficients [-]
    dt : float, [s] sample interval
    order : int, AR order p
    distance : ndarray or None, [m] the points' weighted separations D, shape (N, N), when the
        caller has them (:attr:`.geometry.WindSites.distance`); None: computed here

    Returns
    -------
    ndarray, [(m/s)^2] shape (order + 1, N, N), each R(j dt) symmetric.
    """
    N = len(points)
    z = points[:, 2]
    D = coherence_distance(points, *coefficients) if distance is None else distance
    Ubar = 0.5 * (mean_speed[:, None] + mean_speed[None, :])
    lags = dt * np.arange(order + 1)
    R = np.zeros((order + 1, N, N))

    # pairs whose coherence is 1 at every frequency (D ~ 0, the diagonal among them):
    # exact integration of sqrt(S_i S_j) per distinct pair of (height, speed)
    tiny = 1e-9 * max(1.0, float(np.max(D)))
    same = D <= tiny
    keys = {}
    for i, j in zip(*np.nonzero(same)):
        keys.setdefault((z[i], mean_speed[i], z[j], mean_speed[j]), []).append((i, j))
    for (zi, ui, zj, uj), pairs in keys.items():
        def func(n, zi=zi, ui=ui, zj=zj, uj=uj):
            s = np.sqrt(spectrum(n, zi, ui, u_star) * spectrum(n, zj, uj, u_star))
            return s if weight is None else s * weight(n)
        vals = [_quad_correlation(func, tau, band) for tau in lags]
        ii, jj = np.array(pairs).T
        R[:, ii, jj] = np.array(vals)[:, None]

    iu, ju = np.triu_indices(N, k=1)
    keep = ~same[iu, ju]
    iu, ju = iu[keep], ju[keep]
    if len(iu):
        rate = D[iu, ju] / Ubar[iu, ju]                  # [s] coherence decay per Hz
        order_ = np.argsort(rate)
        iu, ju, rate = iu[order_], ju[order_], rate[order_]
        n_cut = _DECAY / float(rate[0])                  # exp(-40) ~ 4e-18
        if band is not None:
            n_cut = min(n_cut, band)
        edges = _panels(n_cut, lags[-1])
        a, b = edges[:-1], edges[1:]
        nodes = (0.5 * (b - a)[:, None] * _GL_NODES[None, :] + 0.5 * (a + b)[:, None]).ravel()
        weights = (0.5 * (b - a)[:, None] * _GL_WEIGHTS[None, :]).ravel()
        acc = np.zeros((order + 1, len(iu)))
        chunk = 64
        for start in range(0, len(nodes), chunk):
            n = nodes[start:start + chunk]
            w = weights[start:start + chunk]
            # only pairs whose coherence at the chunk's lowest frequency exceeds exp(-40)
            k = int(np.searchsorted(rate, _DECAY / max(n[0], 1e-300), side="right"))
            if k == 0:
                continue
            s = np.sqrt(spectrum(n[:, None], z[None, :], mean_speed[None, :], u_star))  # (c, N)
            kernel = s[:, iu[:k]] * s[:, ju[:k]] * np.exp(-n[:, None] * rate[None, :k])
            if weight is not None:
                kernel = kernel * weight(n)[:, None]
            cosines = w[None, :] * np.cos(2.0 * np.pi * lags[:, None] * n[None, :])
            acc[:, :k] += cosines @ kernel
        R[:, iu, ju] = acc
        R[:, ju, iu] = acc
    return 0.5 * (R + np.transpose(R, (0, 2, 1)))
