"""What the wind samples must carry so that the wind the catenary reads has the target spectrum.

The field generates samples every dt = ``sample_interval`` and interpolates linearly between
them (``field.py``); a master reads it every communication step h. Read at h << dt, linear
interpolation is the convolution of the samples with a triangle of half-width dt, whose power
transfer is

    T(f) = sinc^4(f dt) = [sin(pi f dt) / (pi f dt)]^4      (0.94 at 1 Hz, 0.77 at 2 Hz, 0.16 at
                                                            f_N = 5 Hz for dt = 0.1 s)

(for h = dt/L, L an integer, exactly [sin(pi f dt) / (L sin(pi f h))]^4: within 0.1 % of T
below 2 Hz for L >= 20, 1 % for L >= 5; at L = 1 the samples are read as they are, T = 1).

``sample_target`` says which spectrum the *samples* carry on (0, f_N), f_N = 1/(2 dt):

- ``"aliased"``: the samples of the continuous target process, S_a(f) = sum_m S(f + m/dt) +
  S(m/dt - f) (the seed's AR fit: Wiener-Khinchin of the continuous spectrum to infinity, read
  at the lags j dt). ``ar`` only. Read through the interpolation: S_a(f) T(f).
- ``"band-limited"``: S(f) on (0, f_N), nothing above (the target band-limited at Nyquist before
  Wiener-Khinchin). Read through the interpolation: S(f) T(f).
- ``"received"``: S(f) / T(f) on (0, f_N): the band-limited target divided by the interpolation's
  transfer, so that the interpolated wind read at h << dt has S(f) on (0, f_N). The price: the
  samples themselves carry more than the target near f_N (x 6.1 at f_N), and the images the
  interpolation leaves above f_N are that much stronger (measured in the wind README).
"""
from __future__ import annotations

import numpy as np

#: the choices of ``sample_target`` (``parameters.py`` checks the name)
SAMPLE_TARGETS = ("received", "band-limited", "aliased")


def linear_interpolation_transfer(f, dt: float) -> np.ndarray:
    """[-] power transfer of linear interpolation between samples dt [s] apart, read
    continuously, at f [Hz]: sinc^4(f dt)."""
    return np.sinc(np.asarray(f, dtype=float) * dt) ** 4


def sample_design(target: str, dt: float):
    """``(band, weight)`` of the spectrum the samples carry: ``band`` [Hz] the upper limit of the
    Wiener-Khinchin integral (None: to infinity, ``"aliased"``) and ``weight(f)`` [-] the factor
    on the target spectrum below it."""
    nyquist = 0.5 / dt
    if target == "aliased":
        return None, None
    if target == "band-limited":
        return nyquist, lambda f: np.ones_like(np.asarray(f, dtype=float))
    if target == "received":
        return nyquist, lambda f: 1.0 / linear_interpolation_transfer(f, dt)
    raise ValueError(f"unknown sample target {target!r}")
