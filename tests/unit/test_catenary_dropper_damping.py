"""Dropper damping across the slack transition.

Glossary: l, l0 current and unstressed dropper length [m]; N = k max(0, l - l0) the axial
force; the stiffness-proportional damping of a dropper is weighted by
w = clip((l - l0)/eps, 0, 1), eps = DROPPER_DAMPING_RAMP. A residual that jumps when a dropper
slackens has no root there: the nonlinear iteration then chatters (seen at 300 km/h on the
EN 50318 catenary before the ramp). These tests pin the continuity and the coupled run.
"""
import numpy as np
import pytest

from ocsim_catenary import CatenaryBuild, CatenaryModel, get_parameter_set
from ocsim_catenary.integrator import DROPPER_DAMPING_RAMP


def _model():
    p = get_parameter_set("en50318-2002")
    return CatenaryModel(p, CatenaryBuild(spans=3, droppers_per_span=9))


def test_dropper_damping_force_is_continuous_at_slack():
    m = _model()
    d = m.dynamics
    s = m.structure
    nc = s.n_cable
    rng = np.random.default_rng(0)
    v = rng.standard_normal(s.n_dof) * 0.1
    n_axial = np.zeros(s.elem_k.size)
    k = s.elem_k[nc:]
    # every dropper just slack, then just taut (elongation +-1e-9 m)
    slack = n_axial.copy()
    taut = n_axial.copy()
    taut[nc:] = k * 1e-9
    f_slack = d.damping_force(v, slack)
    f_taut = d.damping_force(v, taut)
    # the jump is the damping times 1e-9/eps of its full value: ~1e-5 of beta k |dv|
    full = d.damping_force(v, np.concatenate([n_axial[:nc], k * 2 * DROPPER_DAMPING_RAMP]))
    scale = np.max(np.abs(full - f_slack))
    assert scale > 0.0                       # the damping does act on taut droppers
    assert np.max(np.abs(f_taut - f_slack)) <= 2e-5 * scale


def test_en50318_run_through_dropper_slackening_converges():
    """The case that chattered: EN 50318 catenary, 2-mass pantograph at 300 km/h, 1 ms
    Gauss-Seidel coupling; the step ending at t = 1.523 s did not converge without the ramp."""
    from ocsim_catenary import build_for
    from ocsim_pantograph import Pantograph, PantographParams

    p = get_parameter_set("en50318-2002")
    cat = CatenaryModel(p, build_for(p))
    v = 300 / 3.6
    pan = Pantograph(PantographParams(model="en50318-2002", speed=v, x0=0.0, time_step=5e-4))
    pan.initialize(cat.contact_z(np.array([0.0]))[0], 0.0)
    h = 1e-3
    slack_seen = 0
    for k in range(1600):
        out = pan.outputs()
        cat.step(h, np.array([out["contact_force"]]), np.array([out["x"]]))
        x = v * (k + 1) * h
        pan.step(h, cat.contact_z(np.array([x]))[0], cat.contact_vz(np.array([x]))[0])
        slack_seen = max(slack_seen, cat.slack_droppers())
    assert cat.time == pytest.approx(1.6, abs=1e-12)
    assert slack_seen >= 1            # the run did go through slack droppers
