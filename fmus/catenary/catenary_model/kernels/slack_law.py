"""The dropper slack law, compiled (numba, one dropper at a time): the copy the kernels keep
of :func:`~..elements.tension_only`, :func:`~..elements.is_slack` and
:func:`~..elements.transmitted` (the law's one definition and its equations; a test holds
these to it on the same inputs, ±0, ±inf and NaN included).

    tension_only(n) = 0 if n ≤ 0 else n,   is_slack(T) = T ≤ 0,   transmitted(n, S) = 0 if S
"""

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def tension_only(x):
    """A dropper's elastic force ``x`` where positive, exactly +0 where ≤ 0; NaN stays NaN."""
    return 0.0 if x <= 0.0 else x


@njit(cache=True, error_model="numpy", inline="always")
def is_slack(total):
    """Whether a dropper of total axial force ``total`` [N] is slack (≤ 0)."""
    return total <= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def transmitted(n, slack):
    """[N] the force a dropper of elastic force ``n`` transmits: 0 when ``slack``."""
    return 0.0 if slack else tension_only(n)
