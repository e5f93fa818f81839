"""Where the wind points are: W = S*P + 1 points per wire, ordered by X.

Points 1..W lie on the contact wire at ``contact_wire_height``, laterally on the stagger
zig-zag (+stagger at even supports, -stagger at odd ones, linear between); points W+1..2W
lie on the messenger at ``contact_wire_height + encumbrance`` above them, laterally at
``messenger_stagger_share`` times the contact wire's offset (1, the default: directly above,
the droppers vertical; 0: on the track centre line; one geometry for both FMUs,
``tests/unit/test_wind_point_layout.py``). Sag is ignored here: the wind
statistics depend on heights through the log law only weakly over the sag (< 2 %).

:func:`wind_sites` computes, once per field, what both the size estimate
(:func:`.ranges.check_field_size`) and the generator (:class:`.WindField`) need of the points:
the points, their log-law mean speeds and their weighted separations. The parameters and the
build are read by attribute (``parameters.py`` imports the ranges, which take the sites: no
import runs back here).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .correlation import coherence_distance

if TYPE_CHECKING:
    from .parameters import WindBuild, WindParams


def stagger_offset(x, span_length: float, stagger: float):
    """[m] lateral position of the contact wire at track position x (zig-zag)."""
    s = np.asarray(x, dtype=float) / span_length
    k = np.floor(s)
    frac = s - k
    sign0 = np.where(k % 2 == 0, 1.0, -1.0)
    return stagger * sign0 * (1.0 - 2.0 * frac)


def wind_points(params: WindParams, build: WindBuild) -> np.ndarray:
    """[m] coordinates of the N = 2W wind points, shape (N, 3), columns X, Y, Z."""
    W = build.points_per_wire
    x = params.span_length * np.arange(W) / build.wind_points_per_span
    cw = np.column_stack([x, stagger_offset(x, params.span_length, params.stagger),
                          np.full(W, params.contact_wire_height)])
    mw = np.column_stack([cw[:, 0], params.messenger_stagger_share * cw[:, 1],
                          np.full(W, params.contact_wire_height + params.encumbrance)])
    return np.vstack([cw, mw])


@dataclass(frozen=True)
class WindSites:
    """The wind points of one field and what is derived from them, computed once.

    ``points`` [m] (N, 3) and ``mean_speed`` [m/s] (N,) are made with the record (O(N));
    the (N, N) matrices are made at their first use, so a size estimate can refuse a field
    from N alone before any of them is allocated."""

    points: np.ndarray
    mean_speed: np.ndarray
    #: (cx, cy, cz) Davenport decay coefficients [-]
    coefficients: tuple

    @property
    def n_points(self) -> int:
        return len(self.points)

    @cached_property
    def distance(self) -> np.ndarray:
        """[m] weighted separations D_ij (:func:`.correlation.coherence_distance`), (N, N)."""
        return coherence_distance(self.points, *self.coefficients)

    @cached_property
    def decay_rate(self) -> np.ndarray:
        """[s] coherence decay per Hz, D_ij / U_ij with U_ij = (U_i + U_j) / 2, (N, N)."""
        return self.distance / (0.5 * (self.mean_speed[:, None] + self.mean_speed[None, :]))


def wind_sites(params: WindParams, build: WindBuild) -> WindSites:
    """The :class:`WindSites` of the field of ``params`` on ``build``: the points
    (:func:`wind_points`), the mean speed at their heights (``params.mean_speed_at``)."""
    points = wind_points(params, build)
    return WindSites(points, params.mean_speed_at(points[:, 2]),
                     (params.coherence_cx, params.coherence_cy, params.coherence_cz))
