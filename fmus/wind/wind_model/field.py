"""The streaming 3D stochastic wind field at the N points along both wires."""
from __future__ import annotations

import numpy as np

from . import memo
from .autoregressive import ARModel, fit_ar
from .correlation import correlation_matrices
from .errors import WindError
from .geometry import wind_sites
from .interpolation import sample_design
from .parameters import WindBuild, WindParams
from .ranges import check_field_size, check_samples_size
from .rotation import wind_axes
from .spectra import SPECTRA
from .spectral import SpectralGenerator

#: samples per block of :meth:`.SpectralGenerator.samples` (its working memory: :func:`.ranges.samples_bytes`)
SAMPLES_BLOCK = 512
#: wind-axis components, in the order of the rotation's columns
COMPONENTS = ("along", "cross", "vertical")
#: the AR fits of this process (:mod:`.memo`: exact, keyed by the digest of every input of
#: :func:`.correlation.correlation_matrices` and :func:`.autoregressive.fit_ar` — spectrum,
#: points, mean speeds, friction velocity, coherence, sample interval, order, sample target —
#: never the seed, so the seeds of a study point fit once). Choice: 64 MiB, about 13 fits of
#: the seed's 102 points at AR(4) (three components of 1.6 MiB each).
AR_FITS = memo.Memo("wind AR fit", 64 * 2 ** 20)


def _read_only(model: ARModel) -> ARModel:
    """``model`` with its arrays read-only: a fit kept in :data:`AR_FITS` is shared."""
    for a in (model.coefficients, model.noise_factor, model.history_factor):
        a.setflags(write=False)
    return model


class WindField:
    """Total wind velocity (mean + fluctuation) in the global frame at N points.

    All coefficients are computed once, here. Samples are generated on demand as time
    advances (memory does not grow with duration) at ``sample_interval`` and linearly
    interpolated in between, so the value at a time t does not depend on the steps taken
    to reach it. Random draws: one (3, N) standard-normal block per sample, from a PCG64
    generator seeded with ``seed``.
    """

    def __init__(self, params: WindParams, build: WindBuild | None = None):
        self.params = params
        self.build = build or WindBuild()
        # the points, their mean speeds and separations: made once, checked, then used
        sites = wind_sites(params, self.build)
        check_field_size(params, sites)          # refuse before allocating
        self.points = sites.points
        self.mean_speed = sites.mean_speed                           # (N,) [m/s]
        self.axes = wind_axes(params.deflection_angle, params.attack_angle)
        self.mean_velocity = self.mean_speed[:, None] * self.axes[:, 0][None, :]  # (N, 3)
        self.dt = params.sample_interval
        self.models: list[ARModel] = []
        self.spectral: SpectralGenerator | None = None
        self._drawn = 0                       # spectral: index of the next sample to draw
        N = len(self.points)
        names = (params.spectrum_along, params.spectrum_cross, params.spectrum_vertical)
        band, weight = sample_design(params.sample_target, self.dt)
        if params.turbulence and params.method == "spectral":
            self.spectral = SpectralGenerator(
                [SPECTRA[name] for name in names], self.points, self.mean_speed,
                params.friction_velocity,
                (params.coherence_cx, params.coherence_cy, params.coherence_cz),
                self.dt, params.harmonics, params.seed, weight=weight,
                decay_rate=sites.decay_rate)
        elif params.turbulence:
            coeffs = (params.coherence_cx, params.coherence_cy, params.coherence_cz)
            distance = sites.distance
            for name in (params.spectrum_along, params.spectrum_cross, params.spectrum_vertical):
                def fit(name=name):
                    R = correlation_matrices(SPECTRA[name], self.points, self.mean_speed,
                                             params.friction_velocity, coeffs, self.dt,
                                             params.ar_order, band=band, weight=weight,
                                             distance=distance)
                    return _read_only(fit_ar(R, self.dt))
                # every input of the fit, not the seed: the seeds of a study point share it
                key = memo.digest("ar-fit", name, self.points, self.mean_speed,
                                  params.friction_velocity, coeffs, self.dt, params.ar_order,
                                  params.sample_target, distance)
                self.models.append(AR_FITS.get(key, fit))
            p = params.ar_order
            self._stacked = np.stack([m.stacked for m in self.models])       # (3, N, pN)
            self._noise = np.stack([m.noise_factor for m in self.models])    # (3, N, N)
            self._rng = np.random.Generator(np.random.PCG64(params.seed))
            # exact stationary start: history [V(-dt); ...; V(-p dt)] ~ N(0, Gamma)
            q = self._rng.standard_normal((3, p * N))
            self._history = np.stack(
                [m.history_factor @ q[c] for c, m in enumerate(self.models)])  # (3, pN)
        self._index = -1                      # index of the newest generated sample
        self._fluct = np.zeros((2, N, 3))     # global fluctuation at samples index-1, index
        self._advance_to(1)

    # -- sampling ----------------------------------------------------------------------
    def _next_sample(self) -> np.ndarray:
        """Generate the next sample of the three components, (3, N) in wind axes."""
        if self.spectral is not None:
            self._drawn += 1
            return self.spectral.sample(self._drawn - 1)
        N = self.points.shape[0]
        q = self._rng.standard_normal((3, N))
        v = np.einsum("cij,cj->ci", self._stacked, self._history) + \
            np.einsum("cij,cj->ci", self._noise, q)
        self._history = np.concatenate([v, self._history[:, :-N]], axis=1)
        return v

    def _advance_to(self, index: int) -> None:
        while self._index < index:
            self._fluct[0] = self._fluct[1]
            if self.models or self.spectral is not None:
                self._fluct[1] = self._next_sample().T @ self.axes.T
            self._index += 1

    def fluctuation_samples(self, count: int) -> np.ndarray:
        """Draw the next ``count`` samples and return them in wind axes, shape
        (count, 3, N) [m/s]; for statistics and benchmarks (not for stepping). A ``count``
        whose result would not fit in memory is refused before anything is allocated
        (:func:`.ranges.check_samples_size`)."""
        if not self.models and self.spectral is None:
            raise WindError("`turbulence` is off: there are no fluctuations to sample")
        check_samples_size(count, self.points.shape[0], self.params, SAMPLES_BLOCK)
        if self.spectral is not None:
            self._drawn += count
            return self.spectral.samples(self._drawn - count, count, SAMPLES_BLOCK)
        out = np.empty((count, 3, self.points.shape[0]))
        for k in range(count):
            out[k] = self._next_sample()
        return out

    def velocity(self, t: float) -> np.ndarray:
        """[m/s] total wind velocity at time t [s] (t >= 0), shape (N, 3), global X, Y, Z."""
        if not np.isfinite(t) or t < 0:
            raise WindError(f"time `t` must be finite and >= 0 s, got {t!r}")
        # time in sample units, quantised to 1e-9 of a sample so that times reached by
        # different step sequences (t0 + k*h for other h) that differ by rounding only
        # give bit-identical values
        r = round(t / self.dt, 9)
        j = int(np.floor(r))
        w = r - j
        if j < self._index - 1:
            raise WindError(
                f"time t = {t!r} s lies before the wind samples kept in memory "
                f"(streaming generator: restore an FMU state to go back in time)")
        self._advance_to(j + 1)
        # after _advance_to(j + 1) the samples j and j + 1 are in _fluct[0] and _fluct[1]
        return self.mean_velocity + ((1.0 - w) * self._fluct[0] + w * self._fluct[1])
