"""The messenger's stagger (`messenger_stagger_share`): staggered with the contact wire (1, the
droppers vertical) or on the track centre line (0, the droppers inclined in plan).

Symbol glossary
---------------
s [m]   stagger;  r [1] messenger_stagger_share (the messenger at r·s at the supports)
H_w [N] a wire's horizontal tension (its design tension);  F [N] a dropper's axial force
"""

import numpy as np
import pytest

from ocsim_catenary import CatenaryBuild, CatenaryModel, CatenaryParams, ParameterError

B = CatenaryBuild(spans=4)


def _wires(m):
    ff = m.formfound
    return ff, ff.contact_xyz, ff.messenger_xyz, ff.mesh.dropper_node, ff.mesh.support_node


@pytest.mark.parametrize("share", [0.0, 0.5])
@pytest.mark.parametrize("solver", ["nonlinear", "fast"])
def test_a_messenger_off_the_contact_wire_leans_the_droppers_and_is_an_equilibrium(share, solver):
    p = CatenaryParams(messenger_stagger_share=share, solver=solver, kernel="numpy")
    m = CatenaryModel(p, B)
    ff, c, w, dn, sn = _wires(m)
    # supports: the contact wire at ±s, the messenger at ±r·s
    zig = p.stagger * (-1.0) ** np.arange(B.spans + 1)
    np.testing.assert_allclose(c[sn, 1], zig, rtol=0, atol=1e-15)
    np.testing.assert_allclose(w[sn, 1], share * zig, rtol=0, atol=1e-15)
    # the leaning droppers pull the wires off the straight zig-zag by millimetres
    straight = np.interp(c[:, 0], c[sn, 0], zig)
    assert 1e-4 < np.max(np.abs(c[:, 1] - straight)) < 0.01
    # every dropper's installed length is the 3D distance, its cut length that less F/k
    d = np.linalg.norm(w[dn] - c[dn], axis=1)
    np.testing.assert_allclose(ff.dropper_installed_length, d, rtol=1e-14)
    np.testing.assert_allclose(ff.dropper_length, d - ff.dropper_force / p.dropper_stiffness,
                               rtol=1e-14)
    # the contact wire stays at its design height at the droppers; the form-found state is the
    # static equilibrium of the finite elements (the structure's build checks the residual)
    np.testing.assert_allclose(c[dn, 2], p.contact_wire_height, rtol=0, atol=1e-12)
    assert np.max(np.abs(m.static_solution())) < 1e-9
    # lateral balance at every dropper node of both wires: H_w Δ²y ± F_y = 0, F_y = F Δy/l
    f_y = ff.dropper_force * (w[dn, 1] - c[dn, 1]) / d
    dx = np.diff(c[:, 0])
    for xyz, tension, sign in ((c, p.contact_tension, 1.0), (w, p.messenger_tension, -1.0)):
        slope = np.diff(xyz[:, 1]) / dx
        kink = tension * (slope[dn] - slope[dn - 1])
        np.testing.assert_allclose(kink + sign * f_y, 0.0, atol=1e-9 * tension)
    assert np.max(np.abs(f_y)) > 5.0 if share == 0.0 else np.max(np.abs(f_y)) > 2.0


def test_the_default_messenger_is_directly_above_the_contact_wire():
    m = CatenaryModel(CatenaryParams(), B)
    _, c, w, dn, _ = _wires(m)
    np.testing.assert_array_equal(w[:, 1], c[:, 1])          # the droppers vertical


def test_a_share_outside_zero_to_one_is_refused():
    for bad in (-0.1, 1.5):
        with pytest.raises(ParameterError, match="messenger_stagger_share"):
            CatenaryParams(messenger_stagger_share=bad)
