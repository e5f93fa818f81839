"""The wind-point layout of SPEC §3 is computed twice, once in each model package
(``ocsim_wind.wind_points`` for the WindField FMU, ``ocsim_catenary.wind_points`` for the
Catenary FMU, whose model interpolates the wind to its elements by the points' X): built
from the same geometry, the two must agree point by point.

Symbol glossary
---------------
S, P      spans, wind points per span (build counts); W = S·P + 1 per wire, N = 2W
L [m]     span_length; H [m] contact_wire_height; e [m] encumbrance; s [m] stagger
r [1]     messenger_stagger_share: the messenger's offset at the supports is r·s
"""
import numpy as np
import pytest

import ocsim_catenary
import ocsim_wind

#: geometries that differ from the defaults in every entry (and an odd span count, so the
#: last support has the stagger of the other sign)
GEOMETRIES = [
    dict(spans=2, points_per_span=5, span_length=50.0, height=5.3, encumbrance=1.6,
         stagger=0.3),
    dict(spans=3, points_per_span=4, span_length=63.0, height=5.08, encumbrance=1.2,
         stagger=-0.25),
    dict(spans=3, points_per_span=5, span_length=50.0, height=5.3, encumbrance=1.6,
         stagger=0.3, share=0.0),                  # the messenger on the track centre line
    dict(spans=2, points_per_span=4, span_length=55.0, height=5.3, encumbrance=1.4,
         stagger=-0.4, share=0.5),
]
#: [m] the two packages write the same zig-zag with other float expressions (wind: a
#: fraction of the span; catenary: a linear interpolation between supports): they may differ
#: by a few ulp of the span length, far below 1e-12 m
ZIGZAG_TOL = 1e-12


def _both(g):
    share = g.get("share", 1.0)
    wp = ocsim_wind.WindParams(span_length=g["span_length"],
                               contact_wire_height=g["height"],
                               encumbrance=g["encumbrance"], stagger=g["stagger"],
                               messenger_stagger_share=share)
    wb = ocsim_wind.WindBuild(spans=g["spans"], wind_points_per_span=g["points_per_span"])
    cp = ocsim_catenary.CatenaryParams(span_length=g["span_length"],
                                       contact_wire_height=g["height"],
                                       encumbrance=g["encumbrance"], stagger=g["stagger"],
                                       messenger_stagger_share=share)
    cb = ocsim_catenary.CatenaryBuild(spans=g["spans"],
                                      wind_points_per_span=g["points_per_span"])
    return ocsim_wind.wind_points(wp, wb), ocsim_catenary.wind_points(cp, cb)


@pytest.mark.parametrize("g", GEOMETRIES)
def test_both_packages_place_the_wind_points_alike(g):
    wind, cat = _both(g)
    W = g["spans"] * g["points_per_span"] + 1
    assert wind.shape == cat.shape == (2 * W, 3)
    # X: the same expression L·k/P in both packages, exact; contact wire first, then the
    # messenger, each ordered by X
    np.testing.assert_array_equal(wind[:, 0], cat[:, 0])
    np.testing.assert_array_equal(cat[:W, 0], g["span_length"] * np.arange(W)
                                  / g["points_per_span"])
    np.testing.assert_array_equal(cat[W:, 0], cat[:W, 0])
    # heights: nominal, exact
    np.testing.assert_array_equal(wind[:, 2], cat[:, 2])
    np.testing.assert_array_equal(cat[:W, 2], g["height"])
    np.testing.assert_array_equal(cat[W:, 2], g["height"] + g["encumbrance"])
    # contact wire Y: the stagger zig-zag, +s at support 0, ±s alternating at supports
    np.testing.assert_allclose(wind[:W, 1], cat[:W, 1], rtol=0, atol=ZIGZAG_TOL)
    supports = cat[:W:g["points_per_span"], 1]
    np.testing.assert_allclose(supports, g["stagger"] * (-1.0) ** np.arange(g["spans"] + 1),
                               rtol=0, atol=ZIGZAG_TOL)


@pytest.mark.parametrize("g", GEOMETRIES)
def test_messenger_points_have_the_same_lateral_position(g):
    wind, cat = _both(g)
    W = g["spans"] * g["points_per_span"] + 1
    np.testing.assert_allclose(wind[W:, 1], cat[W:, 1], rtol=0, atol=ZIGZAG_TOL)
    # r·s at the supports: above the contact wire (r = 1), on the centre line (r = 0)
    np.testing.assert_allclose(cat[W:, 1], g.get("share", 1.0) * cat[:W, 1], rtol=0,
                               atol=ZIGZAG_TOL)


def test_catenary_model_samples_the_wind_at_the_layout_x():
    """The model's own abscissae of the wind points are the layout's X (one definition)."""
    params = ocsim_catenary.CatenaryParams(element_length=5.0)
    build = ocsim_catenary.CatenaryBuild(spans=2)
    m = ocsim_catenary.CatenaryModel(params, build)
    np.testing.assert_array_equal(m.x_points,
                                  ocsim_catenary.wind_points(params, build)[:build.wire_points, 0])
