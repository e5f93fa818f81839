"""The modal definitions of `ocsim modes` (ocsim_catenary.modal): closed forms on taut strings,
the family and crossing rules on a small structure and on synthetic modes.

Symbol glossary
---------------
L   [m]     span (between fixed ends or supports);  T [N] tension;  m [kg/m] mass per length
c   [m/s]   wave speed sqrt(T/m);  f_n = n c / (2L) [Hz] the string's n-th frequency
k   [N/m]   lateral spring at the middle support of the two-span string
p_n [1]     participation of mode n at mid-span: 8/(n² π²) for odd n, 0 for even n
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from ocsim_catenary.modal import FAMILY_GAP, Modes, families, family_summary, modes_at_point
from ocsim_catenary.structure import taut_wire

L, T, m, EA = 50.0, 27000.0, 1.082, 1.0e6
c = np.sqrt(T / m)


def _lateral_only(s):
    """The structure with its Z DOFs fixed (no degenerate Y/Z pairs)."""
    fixed = s.fixed.copy()
    fixed[2::3] = True
    return dataclasses.replace(s, fixed=fixed)


def _point(s, x):
    """(dofs, weights) of the Y displacement at X = x (a node of the mesh)."""
    node = int(np.argmin(np.abs(s.x0[0::3] - x)))
    return {1: (np.array([3 * node + 1]), np.array([1.0]))}


def test_taut_string_frequencies_and_midspan_participation_are_the_closed_forms():
    s = _lateral_only(taut_wire(L, T, m, EA, 40))
    wire = np.zeros(s.n_dof, dtype=int)
    modes = modes_at_point(s.tangent(s.x0), s.mass, s.free, wire, _point(s, L / 2), 12)
    lateral = np.nonzero(modes.direction() == 1)[0]
    f = modes.freq[lateral][:4]
    n = np.arange(1, 5)
    # the lumped-mass discrete string (N_e elements of h): ω_n = (2c/h) sin(nπh/(2L)) exactly,
    # shapes sin(nπx/L) at the nodes, and the mid-span flexibility L/(4T) exactly
    h = L / 40
    omega = 2 * c / h * np.sin(n * np.pi * h / (2 * L))
    np.testing.assert_allclose(f, omega / (2 * np.pi), rtol=1e-9)
    np.testing.assert_allclose(f, n * c / (2 * L), rtol=5e-3)      # the continuous string
    # share of the mid-span flexibility: (2/(mL)) sin²(nπ/2)/ω_n² / (L/(4T)), → 8/(n²π²) for
    # odd n as h → 0, 0 for even n
    p = modes.participation[lateral][:4, 1]
    expected = 2 / (m * L) * np.sin(n * np.pi / 2) ** 2 / omega ** 2 / (L / (4 * T))
    np.testing.assert_allclose(p, expected, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(p[[0, 2]], 8.0 / (n[[0, 2]] ** 2 * np.pi ** 2), rtol=5e-3)
    # one span: the first lateral family is the one mode; a string moves in one wire only
    summary = family_summary(modes)
    fam = summary["families"]["lateral_contact"]
    assert fam["count"] == 1 and fam["complete"]
    assert fam["lowest"] == pytest.approx(c / (2 * L), rel=2e-3)
    assert summary["lateral"]["frequency"] == fam["lowest"]
    assert summary["lateral"]["contact_share"] == pytest.approx(1.0)
    assert summary["families"]["lateral_messenger"]["count"] == 0
    assert not summary["crossing"]


def test_two_span_string_on_a_lateral_spring_has_a_family_of_two_modes():
    # a 2L wire fixed at its ends, its middle node on a lateral spring k: the antisymmetric
    # mode leaves the middle at rest (f = c/(2L)); the symmetric one satisfies
    # tan(βL) = −2Tβ/k (slope jump at the spring), β = 2πf/c
    k = 1.0e5
    s = taut_wire(2 * L, T, m, EA, 80)
    mid = 40
    s = dataclasses.replace(_lateral_only(s), spring_dof=np.array([3 * mid + 1]),
                            spring_k=np.array([k]), spring_preload=np.zeros(1))
    beta = brentq(lambda b: np.tan(b * L) + 2 * T * b / k, np.pi / (2 * L) * 1.0001,
                  np.pi / L * 0.9999)
    f_sym = beta * c / (2 * np.pi)
    modes = modes_at_point(s.tangent(s.x0), s.mass, s.free, np.zeros(s.n_dof, dtype=int),
                           _point(s, L / 2), 10)
    fam = family_summary(modes)["families"]["lateral_contact"]
    assert fam["count"] == 2 and fam["complete"]
    assert fam["lowest"] == pytest.approx(f_sym, rel=2e-3)
    assert fam["highest"] == pytest.approx(c / (2 * L), rel=2e-3)
    assert f_sym < c / (2 * L) * (1 + FAMILY_GAP)
    # the next lateral mode (two half-waves per span) lies beyond the gap
    lateral = np.nonzero(modes.direction() == 1)[0]
    assert modes.freq[lateral[2]] > fam["highest"] * (1 + FAMILY_GAP)
    # at the middle of span 1 both modes take part, the family carries most of the flexibility
    parts = [mo["participation_lateral"] for mo in fam["modes"]]
    assert min(parts) > 0.1 and 0.75 < fam["participation_lateral"] < 1.0


def _synthetic(freq, lateral_cw_share, participation):
    """Modes all lateral, with the contact wire's share of the lateral energy given."""
    n = len(freq)
    shares = np.tile([0.0, 1.0, 0.0], (n, 1))
    ws = np.zeros((n, 2, 3))
    ws[:, 0, 1] = lateral_cw_share
    ws[:, 1, 1] = 1.0 - np.asarray(lateral_cw_share)
    part = np.zeros((n, 3))
    part[:, 1] = participation
    return Modes(np.asarray(freq, float), shares, ws, part)


def test_families_end_at_the_gap_and_crossing_is_flagged():
    # messenger band 1.40-1.41, contact-wire band 1.60-1.61: apart, clean
    apart = _synthetic([1.40, 1.41, 1.60, 1.61, 3.2], [0.1, 0.1, 0.9, 0.9, 0.9],
                       [0.02, 0.03, 0.3, 0.4, 0.01])
    fam = families(apart)
    assert fam["lateral_messenger"] == [0, 1] and fam["lateral_contact"] == [2, 3]
    out = family_summary(apart)
    assert not out["crossing"] and out["lateral_family"] == "lateral_contact"
    assert out["lateral"]["frequency"] == 1.61
    # bands within the gap of each other and mixed modes: a crossing; the family of the larger
    # summed participation gives the table's value even where one mode of the other is larger
    close = _synthetic([1.50, 1.51, 1.53, 1.54], [0.45, 0.45, 0.55, 0.55],
                       [0.25, 0.25, 0.35, 0.1])
    out = family_summary(close)
    assert out["crossing"] and "overlap" in out["crossing_reason"]
    assert "dominant wire below" in out["crossing_reason"]
    assert out["lateral_family"] == "lateral_messenger" and out["lateral"]["frequency"] == 1.50
