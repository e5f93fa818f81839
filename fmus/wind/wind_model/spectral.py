"""Spectral-representation generator of the multivariate wind field, streamed sample by sample.

Method (Shinozuka & Deodatis 1991, Appl. Mech. Rev. 44(4) 191-204; Deodatis 1996, J. Eng.
Mech. 122(8) 778-787; the scheme PyConTurb and TurbSim use): for each wind-axis component the
one-sided cross-spectral matrix S(f) = [sqrt(S_i S_j) coh_ij(f)] (seed Table 2 spectra,
Davenport coherence) is factorised per frequency, S(f_k) = H(f_k) H(f_k)^T, and

    V_j(t) = sum_k Re( C_jk exp(i 2 pi f_k t) ),   C_jk = sqrt(2 df) sum_m H_jm(f_k) exp(i phi_mk)

with independent phases phi_mk uniform on [0, 2 pi). Then E[V_j V_l] = sum_k S_jl(f_k) df:
the spectra and the coherence between *all* points are those of the target at every harmonic.

Choices of this implementation (each one stated in the wind README):

- harmonics k = 0..K-1 over [0, f_N), f_N = 1/(2 dt) the Nyquist frequency of the sample
  interval, df = f_N / K. Each frequency is drawn uniformly inside its bin,
  f_k = (k + u_k) df (frequency perturbation, Shinozuka & Jan 1972, J. Sound Vib. 25(1)
  111-128): the process is not periodic, and the ensemble spectrum is the target *pointwise*,
  E[S_sim(f)] = S(f) for 0 < f < f_N (the density of f_k in its bin is 1/df), not only at the
  harmonics. Nothing is generated above f_N, so the sampled series carries no aliased power
  (unlike the AR path, which matches the aliased target).
- the factor H is the lower Cholesky factor; where S(f_k) is not numerically positive definite
  (at the lowest frequencies the coherence tends to 1 and S to rank one) it is the symmetric
  square root with negative eigenvalues set to zero (the nearest positive semi-definite
  matrix); the largest eigenvalue so removed, relative to the trace, is kept in
  ``clipped_fraction``.
- streaming: only the coefficients are kept, G = [Re C, -Im C] of shape (3N, 2K) (16*3*N*K
  bytes: 20 MB for N = 102, K = 4096), whatever the duration. Sample n (t = n dt) costs one
  matrix-vector product, 2 * 3N * 2K flops (5 Mflop for the default), plus 2K sines and
  cosines of the phases 2 pi frac(f_k dt n). A sample is a pure function of the integer n, so
  any step sequence, any order and any restart give bit-identical values.
- random numbers: PCG64 seeded with ``seed``; first the K frequency offsets u_k (shared by the
  three components, independence comes from the phases), then the phases, (3, N, K).
"""
from __future__ import annotations

import numpy as np

from .correlation import coherence_distance
from .errors import ModelError

#: frequencies factorised per batch (memory of a batch: chunk * N^2 * 8 bytes)
_CHUNK = 128
_DECAY = 40.0


class SpectralCoefficients:
    """The fixed coefficients G (3N, 2K) and the cycles per sample nu_k = f_k dt (K,).
    Read-only, shared by copies (an FMU state's deep copy keeps the same arrays: they never
    change after construction), pickled whole."""

    def __init__(self, matrix: np.ndarray, cycles: np.ndarray):
        matrix.setflags(write=False)
        cycles.setflags(write=False)
        self.matrix = matrix
        self.cycles = cycles

    def __deepcopy__(self, memo):
        return self


def factorise(S: np.ndarray) -> tuple[np.ndarray, float]:
    """H with H H^T = S for each matrix of ``S`` (n, N, N) [(m/s)^2/Hz]: Cholesky, or the
    PSD square root where Cholesky fails. Returns (H, largest clipped eigenvalue / trace)."""
    try:
        return np.linalg.cholesky(S), 0.0
    except np.linalg.LinAlgError:
        pass
    H = np.empty_like(S)
    worst = 0.0
    for k, Sk in enumerate(S):
        try:
            H[k] = np.linalg.cholesky(Sk)
        except np.linalg.LinAlgError:
            w, Q = np.linalg.eigh(Sk)
            trace = float(np.sum(np.abs(w)))
            if trace > 0:
                worst = max(worst, float(-w.min()) / trace)
            H[k] = Q * np.sqrt(np.clip(w, 0.0, None))[None, :]
    return H, worst


class SpectralGenerator:
    """Fluctuations of the three wind-axis components at N points by spectral representation.

    Parameters
    ----------
    spectra : sequence of 3 callables, S(n, z, U, u_star) [(m/s)^2/Hz] (along, cross, vertical)
    points : ndarray, [m] shape (N, 3)
    mean_speed : ndarray, [m/s] shape (N,)
    u_star : float, [m/s] friction velocity
    coefficients : (cx, cy, cz) Davenport decay coefficients [-]
    dt : float, [s] sample interval
    harmonics : int, K harmonics between 0 and 1/(2 dt)
    seed : int
    weight : callable or None, [-] factor on every spectrum at f [Hz] (the sample target,
        :mod:`.interpolation`; None: 1, the band-limited target)
    decay_rate : ndarray or None, [s] the coherence decay per Hz D_ij / U_ij, shape (N, N),
        when the caller has it (:attr:`.geometry.WindSites.decay_rate`); None: computed here
    """

    def __init__(self, spectra, points, mean_speed, u_star, coefficients, dt, harmonics, seed,
                 weight=None, decay_rate=None):
        N = len(points)
        K = int(harmonics)
        self.dt = float(dt)
        self.df = 0.5 / self.dt / K
        rng = np.random.Generator(np.random.PCG64(seed))
        freqs = (np.arange(K) + rng.random(K)) * self.df                  # (K,) [Hz]
        phases = rng.uniform(0.0, 2.0 * np.pi, size=(3, N, K))
        z = points[:, 2]
        rate = decay_rate                                                # [s] decay per Hz
        if rate is None:
            D = coherence_distance(points, *coefficients)
            rate = D / (0.5 * (mean_speed[:, None] + mean_speed[None, :]))
        G = np.empty((3 * N, 2 * K))
        self.clipped_fraction = 0.0
        scale = np.sqrt(2.0 * self.df)
        for start in range(0, K, _CHUNK):
            f = freqs[start:start + _CHUNK]
            sl = slice(start, start + len(f))
            # coherence below exp(-40) is set to 0 (as in correlation.py): no subnormal
            # numbers, which slow the factorisation tenfold
            decay = f[:, None, None] * rate[None]
            coh = np.where(decay < _DECAY, np.exp(-np.minimum(decay, _DECAY)), 0.0)
            for c, spectrum in enumerate(spectra):
                s = np.sqrt(spectrum(f[:, None], z[None, :], mean_speed[None, :], u_star))
                if weight is not None:
                    s = s * np.sqrt(weight(f))[:, None]
                H, worst = factorise(s[:, :, None] * s[:, None, :] * coh)
                self.clipped_fraction = max(self.clipped_fraction, worst)
                ph = phases[c][:, sl].T[:, :, None]                            # (chunk, N, 1)
                rows = slice(c * N, (c + 1) * N)
                G[rows, sl] = scale * (H @ np.cos(ph))[:, :, 0].T              # Re C
                G[rows, K + start:K + start + len(f)] = -scale * (H @ np.sin(ph))[:, :, 0].T
        if not np.all(np.isfinite(G)):
            raise ModelError("spectral wind coefficients are not finite (check the spectra)")
        self.coefficients = SpectralCoefficients(G, freqs * self.dt)
        self.n_points = N
        self.harmonics = K

    @property
    def frequencies(self) -> np.ndarray:
        """[Hz] the K harmonic frequencies f_k."""
        return self.coefficients.cycles / self.dt

    @property
    def nbytes(self) -> int:
        """Bytes held by the generator: fixed by N and K, independent of the duration."""
        return self.coefficients.matrix.nbytes + self.coefficients.cycles.nbytes

    def sample(self, n: int) -> np.ndarray:
        """[m/s] fluctuation at t = n dt, shape (3, N) in wind axes (pure function of n)."""
        theta = 2.0 * np.pi * np.mod(self.coefficients.cycles * float(n), 1.0)
        w = np.concatenate([np.cos(theta), np.sin(theta)])
        return (self.coefficients.matrix @ w).reshape(3, self.n_points)

    def samples(self, start: int, count: int, block: int = 512) -> np.ndarray:
        """[m/s] samples start..start+count-1, shape (count, 3, N), by blocks of matrix
        products (for statistics and benchmarks: equal to :meth:`sample` to rounding, not
        bit for bit). The phasors exp(i 2 pi f_k t) are anchored exactly at each block's
        first sample and advanced by products within the block (a sine and a cosine per
        harmonic and block instead of per sample; the products drift by < 1e-13)."""
        out = np.empty((count, 3, self.n_points))
        cyc = self.coefficients.cycles
        rot = np.exp(2j * np.pi * cyc)                                        # (K,)
        for b0 in range(0, count, block):
            B = min(block, count - b0)
            anchor = np.exp(2j * np.pi * np.mod(cyc * float(start + b0), 1.0))
            z = np.empty((len(cyc), B), dtype=complex)
            z[:, 0] = anchor
            if B > 1:
                z[:, 1:] = anchor[:, None] * np.cumprod(
                    np.broadcast_to(rot[:, None], (len(cyc), B - 1)), axis=1)
            w = np.concatenate([z.real, z.imag])
            out[b0:b0 + B] = (self.coefficients.matrix @ w).T.reshape(B, 3, self.n_points)
        return out
