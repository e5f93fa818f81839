"""Allowed ranges of the wind field's parameters and the size estimate of its AR model.

Each bound has a one-line reason: a standard, REFERENCE-DATA.md, or "choice: ..." (ours).
Fields not listed keep only their own checks in :mod:`.parameters` (the names of the spectra are
checked against the registry; ``turbulence`` is a boolean). The table tolerates parameters it
does not list; ``tests/unit/test_ranges.py`` lists those without a range.
"""
from __future__ import annotations

import math

from .bounds import LAYOUT_RANGES, LINE_RANGES, Range, check_ranges, check_size
from .errors import ParameterError

_COHERENCE = Range(0.5, 50.0, "REFERENCE-DATA 5: reported decay coefficients are 3-16; "
                   "choice: 0.5-50 (near 0 points on a wire become one and the AR fit is "
                   "singular, measured)")
_SEED = Range(0, 2 ** 31 - 1, "an FMI 2.0 Integer is a 32-bit signed integer")

WIND_RANGES = {
    "mean_speed": Range(0.5, 70.0, "choice: seed 4 studies up to 30 m/s; 70 m/s is a "
                        "category-5 hurricane's sustained wind, beyond the strongest winds at "
                        "rail level; below 0.5 m/s (calm) the AR fit is singular (measured at "
                        "0.008 m/s): set `turbulence` off or leave the wind out"),
    "reference_height": Range(1.0, 200.0, "choice: anemometer heights from 1 m to the "
                              "highest viaducts (~200 m)"),
    "roughness_length": Range(1e-4, 2.0, "EN 1991-1-4 terrain categories: z0 = 0.003 m "
                              "(sea) to 1 m (city centres); a decade of margin below, 2x above"),
    "deflection_angle": Range(0.0, 180.0, "any direction of the mean wind relative to +X "
                              "(symmetry covers the rest)"),
    "attack_angle": Range(-90.0, 90.0, "a vertical wind has no cross-section direction",
                          low_open=True, high_open=True),
    "coherence_cx": _COHERENCE,
    "coherence_cy": _COHERENCE,
    "coherence_cz": _COHERENCE,
    "ar_order": Range(1, 128, "choice: the seed uses p = 4, the statistics tests 64 (the "
                      "size estimate bounds the p^2 N^2 memory)"),
    "harmonics": Range(16, 65536, "choice: 16 harmonics still span the band to Nyquist; the "
                       "default is 4096 (the size estimate bounds the 48 N K bytes)"),
    "sample_interval": Range(0.005, 5.0, "choice: the field resolves <= 100 Hz at 5 ms; "
                             "above 5 s it misses the 0.1-2 Hz band that loads the catenary"),
    "max_frequency": Range(0.0, 50.0, "choice: EN 50317 assesses 0-20 Hz; wind energy above "
                           "a few Hz is negligible", low_open=True),
    "seed": _SEED,
    **LINE_RANGES,
}

BUILD_RANGES = dict(LAYOUT_RANGES)

#: [B] peak bytes of the correlation, AR fit and generator per N^2 (N wind points, order p):
#: 8 (3 p^2 + 8 p + 150). Measured with tracemalloc (10 spans, N = 102 and 202): 187 doubles
#: per N^2 at p = 4 and 310 at p = 8; the formula gives 230 and 406 (upper bound, tested)
def ar_bytes(n_points: int, order: int) -> float:
    return 8.0 * n_points ** 2 * (3 * order ** 2 + 8 * order + 150)


#: choice: the Gauss-Legendre quadrature of the coherent cross-correlations may use at most
#: this many nodes (the seed case needs 2 000, U = 70 m/s 5 300; each node costs O(N^2))
MAX_QUADRATURE_NODES = 1_000_000
#: [B] per quadrature panel: the Python list of edges and the arrays of nodes and weights
PANEL_BYTES = 400


def check_params(params) -> None:
    """Refuse any listed parameter of ``params`` (a WindParams) outside its range."""
    check_ranges(params, WIND_RANGES, ParameterError)


def check_build(build) -> None:
    check_ranges(build, BUILD_RANGES, ParameterError)


def quadrature_panels(n_cut: float, tau_max: float) -> int:
    """Number of panels :func:`.correlation._panels` makes up to ``n_cut`` [Hz], counted
    without making them: geometric (ratio 1.15 from 1e-5 Hz) until the width reaches
    1/(8 tau_max), then uniform."""
    if n_cut <= 1e-5:
        return 1
    cap = math.inf if tau_max == 0 else 1.0 / (8.0 * tau_max)
    knee = min(n_cut, cap / 0.15)
    panels = 1 + math.ceil(math.log(knee / 1e-5) / math.log(1.15))
    if n_cut > knee:
        panels += math.ceil((n_cut - knee) / cap)
    return panels


def check_field_size(params, sites) -> None:
    """Estimate what :class:`.WindField` would allocate and refuse it before it does: the AR
    model (N x N x p coefficients, the pN x pN Yule-Walker matrix) and the coherence
    quadrature (its number of nodes grows as mean_speed / (coherence x distance)).
    ``sites``: the field's :class:`.geometry.WindSites`; its (N, N) separations are made
    only once the memory of the model has been checked, and the field uses them after."""
    if not params.turbulence:
        return
    if params.method == "spectral":
        N, K = sites.n_points, params.harmonics
        # the coefficients G (3N x 2K doubles) kept for streaming, and one N x N cross-spectral
        # matrix and its factor at a time while they are computed
        check_size(f"the spectral wind model of {N} points and {K} harmonics",
                   48 * N * K + 16 * N * N,
                   f"8 B x (6 N K + 2 N^2), N = {N} points, K = `harmonics` = {K}",
                   "use fewer spans or `wind_points_per_span`, or fewer `harmonics`",
                   ParameterError)
        return
    N, p = sites.n_points, params.ar_order
    check_size(f"the AR({p}) wind model of {N} points", ar_bytes(N, p),
               f"8 B x N^2 x (3 p^2 + 8 p + 150), N = {N} points, p = `ar_order` = {p}",
               "use fewer spans or `wind_points_per_span`, or a lower `ar_order`",
               ParameterError)
    from .correlation import _DECAY
    import numpy as np

    D = sites.distance
    rate = sites.decay_rate[D > 1e-9 * max(1.0, float(np.max(D)))]
    if rate.size == 0:
        return                                   # full coherence: no quadrature
    n_cut = _DECAY / float(np.min(rate))
    panels = quadrature_panels(n_cut, p * params.sample_interval)
    check_size("the coherence quadrature of the wind correlations", panels * PANEL_BYTES,
               f"{panels:.3g} panels up to {n_cut:.3g} Hz", "raise `coherence_c*`",
               ParameterError)
    nodes = 8 * panels
    if nodes > MAX_QUADRATURE_NODES:
        raise ParameterError(
            f"the coherence quadrature of the wind correlations would need {nodes:.3g} nodes "
            f"(up to {n_cut:.3g} Hz, where the Davenport coherence of the closest points "
            f"decays to exp(-{_DECAY:g})), more than the limit of {MAX_QUADRATURE_NODES:.3g} "
            f"(choice: 190x the seed case, each node costs N^2 = {N ** 2} products): raise "
            f"`coherence_cx/cy/cz` (now {params.coherence_cx:g}, {params.coherence_cy:g}, "
            f"{params.coherence_cz:g}) or lower `mean_speed`")


def samples_bytes(count: int, n_points: int, params, block: int) -> float:
    """[B] what :meth:`.WindField.fluctuation_samples` allocates for ``count`` samples of
    ``n_points`` points: the (count, 3, N) result, plus the working memory of one step: for
    the spectral method the phasors of a block of ``block`` samples (four K x B complex
    arrays at the peak: the phasors, numpy's copy of the broadcast rotation cumprod reads, the
    cumulative product, its product with the anchor: 64 K B bytes, K = ``harmonics``) and the
    block's 3N x B product (24 N B bytes), for the
    AR method the new history next to the old one and the noise (8 x 3 N (2 p + 3) bytes)."""
    if params.method == "spectral":
        work = (64.0 * params.harmonics + 24.0 * n_points) * min(block, count)
    else:
        work = 24.0 * n_points * (2 * params.ar_order + 3)
    return 24.0 * count * n_points + work


def check_samples_size(count, n_points: int, params, block: int) -> None:
    """Refuse a ``count`` of samples that is not a positive integer or whose result would
    not fit in memory (:func:`samples_bytes`), before allocating it."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ParameterError(f"`count` must be an integer >= 1, got {count!r}")
    detail = f"8 B x 3 x `count` x N, `count` = {count}, N = {n_points} points, + the work of a step"
    check_size(f"{count} wind samples at {n_points} points",
               samples_bytes(count, n_points, params, block), detail,
               "draw them in several calls of fewer samples", ParameterError)


__all__ = ["WIND_RANGES", "BUILD_RANGES", "check_params", "check_build", "check_field_size",
           "check_samples_size"]
