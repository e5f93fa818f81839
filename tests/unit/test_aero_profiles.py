"""Cross-sections of `ocsim aero` (orchestrator/aero/profiles.py): sizes against their sources,
the worn and iced states, and the checks that refuse a profile the mesh cannot take."""
import math

import numpy as np
import pytest

from ocsim.aero.profiles import (PROFILES, Profile, ProfileError, check_profile, circle,
                                        contact_wire_ac120, ellipse, iced, make_profile, worn)


def test_ac120_width_height_area_against_en50149_nominal():
    p = check_profile(contact_wire_ac120())
    w, h = p.extent
    assert w == pytest.approx(12.90e-3, abs=1e-6) and h == pytest.approx(12.90e-3, abs=1e-6)
    # 120 mm² nominal (EN 50149 AC-120): the chosen groove mapping gives 121.0 mm²
    assert p.area * 1e6 == pytest.approx(120.0, rel=0.02)
    assert p.reference == pytest.approx(12.9e-3)


def test_ac120_is_left_right_symmetric_and_not_top_bottom():
    p = contact_wire_ac120()
    poly = p.polygon()
    mirrored = poly * np.array([-1.0, 1.0])
    # every mirrored point lies on the boundary (nearest original point within 1 µm)
    d = np.min(np.linalg.norm(mirrored[:, None, :] - poly[None, :, :], axis=2), axis=1)
    assert d.max() < 1e-6
    flipped = poly * np.array([1.0, -1.0])
    d = np.min(np.linalg.norm(flipped[:, None, :] - poly[None, :, :], axis=2), axis=1)
    assert d.max() > 1e-4            # the grooves are on top only
    assert p.centroid[1] < -1e-5     # material missing on top: centroid below the centre


def test_circle_area_and_closure():
    p = check_profile(circle(0.014))
    assert p.area == pytest.approx(math.pi * 0.007 ** 2, rel=2e-3)   # polygon of 3° chords
    assert p.extent == pytest.approx((0.014, 0.014), rel=1e-9)


def test_worn_cuts_the_height_by_the_fraction_with_a_flat_bottom():
    base = contact_wire_ac120()
    p = check_profile(worn(base, 0.2))
    assert p.extent[1] == pytest.approx(0.8 * base.extent[1], rel=1e-9)
    assert p.area < base.area
    bottom = p.polygon()[:, 1].min()
    flat = [piece for piece in p.pieces if piece.shape[0] == 2 and np.ptp(piece[:, 1]) == 0]
    assert flat and flat[0][0, 1] == pytest.approx(bottom)
    with pytest.raises(ProfileError, match=r"`wear_fraction` = 0.6 must be in \(0, 0.5\)"):
        worn(base, 0.6)


def test_iced_crescent_adds_ice_on_the_windward_side():
    base = contact_wire_ac120()
    p = check_profile(iced(base, 3e-3, 180.0))
    assert p.area > base.area
    assert p.polygon()[:, 0].min() == pytest.approx(base.polygon()[:, 0].min() - 3e-3, abs=2e-5)
    assert p.polygon()[:, 0].max() == pytest.approx(base.polygon()[:, 0].max(), abs=1e-9)
    with pytest.raises(ProfileError, match="`thickness`"):
        iced(base, 20e-3)


def test_every_named_profile_is_valid():
    for name in PROFILES:
        p = make_profile(name)
        assert p.area > 0 and p.min_feature > 0
    with pytest.raises(ProfileError, match="`--profile` = 'hexagon' must be one of"):
        make_profile("hexagon")


def _square(gap=0.0, order=(0, 1, 2, 3)):
    pts = [np.array([[0, 0], [1, 0]]), np.array([[1, 0], [1, 1]]), np.array([[1, 1], [0, 1]]),
           np.array([[0, 1], [0, gap]])]
    return Profile("sq", tuple(np.asarray(pts[i], float) for i in order), 1.0, "test", "exact", 0.1)


def test_check_refuses_an_open_profile_naming_the_gap():
    check_profile(_square())
    with pytest.raises(ProfileError, match=r"does not close: the last piece's end and the first "
                                           r"piece's start are 0.1 m apart"):
        check_profile(_square(gap=0.1))


def test_check_refuses_a_self_intersecting_profile():
    bow = Profile("bow", (np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),),
                  1.0, "test", "exact", 0.1)
    with pytest.raises(ProfileError, match="intersects itself"):
        check_profile(bow)


def test_check_refuses_a_clockwise_or_degenerate_profile():
    cw = Profile("cw", tuple(p[::-1] for p in _square().pieces[::-1]), 1.0, "t", "t", 0.1)
    with pytest.raises(ProfileError, match="signed area .* counter-clockwise"):
        check_profile(cw)
    with pytest.raises(ProfileError, match=r"`diameter` = -1 must be a finite positive length"):
        circle(-1)
    with pytest.raises(ProfileError, match="`thickness` = 2 m must not exceed `chord`"):
        ellipse(1.0, 2.0)


def test_a_worn_round_wire_has_its_flat_at_the_bottom():
    base = circle(0.014)
    p = check_profile(worn(base, 0.1))
    assert p.extent[1] == pytest.approx(0.9 * 0.014, rel=1e-9)
    assert p.extent[0] == pytest.approx(0.014, rel=1e-9)
