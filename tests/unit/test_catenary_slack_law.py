"""The dropper slack law (``elements``: tension only, the slack decision, the force a slack set
transmits) and the copy the compiled kernels keep of it (``kernels/slack_law.py``): the same
outputs, bit for bit, on the same inputs, the edge cases of a dropper going slack or taut
(±0, the smallest subnormals, ±inf, NaN) included; and the kernels' callers use the copy."""

import numpy as np

from ocsim_catenary import elements
from ocsim_catenary.elements import is_slack, tension_only, transmitted

EDGES = np.array([-np.inf, -1e300, -1.0, -1e-300, -5e-324, -0.0, 0.0, 5e-324, 1e-300, 1.0,
                  1e300, np.inf, np.nan])


def _bits(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


def _inputs():
    rng = np.random.default_rng(3)
    return np.concatenate([EDGES, rng.standard_normal(200) * 10.0 ** rng.integers(-8, 4, 200)])


def test_the_law_on_its_edges():
    x = _inputs()
    t = tension_only(x)
    assert np.array_equal(_bits(t[x > 0.0]), _bits(x[x > 0.0]))      # taut: its force itself
    assert np.all(_bits(t[x <= 0.0]) == 0)                             # slack: exactly +0
    assert np.isnan(tension_only(np.array([np.nan]))).all()
    assert list(is_slack(np.array([-1.0, -0.0, 0.0, 5e-324, np.nan]))) == [True, True, True,
                                                                         False, False]
    slack = np.arange(x.size) % 2 == 0
    f = transmitted(x, slack)
    assert np.all(_bits(f[slack]) == 0) and np.array_equal(_bits(f[~slack]), _bits(t[~slack]))
    # the reference path's bar forces and strain energy take the same law for the droppers
    n = elements.bar_axial_force(np.abs(x[:20]) + 1.0, np.ones(20) + 0.5, np.ones(20), 10)
    assert np.array_equal(_bits(n[10:]), _bits(tension_only((np.abs(x[10:20]) + 1.0) - 1.5)))


def test_the_compiled_copy_is_the_law():
    from ocsim_catenary.kernel_loader import load_kernels

    law = load_kernels().slack_law
    x = _inputs()
    assert np.array_equal(_bits([law.tension_only(v) for v in x]), _bits(tension_only(x)))
    assert [law.is_slack(v) for v in x] == list(is_slack(x))
    for s in (False, True):
        got = [law.transmitted(v, s) for v in x]
        assert np.array_equal(_bits(got), _bits(transmitted(x, np.full(x.size, s))))


def test_the_compiled_dropper_forces_apply_the_law():
    # the kernels' dropper forces (kernels/slack.py) of a structure's droppers, taut and slack,
    # slack sets or none: the law applied to the compiled elastic forces, bit for bit (the
    # elastic forces themselves equal the numpy path's to round-off: another summation order)
    from ocsim_catenary import CatenaryModel, build_for, get_parameter_set

    par = get_parameter_set("en50318-2002").with_values(solver="fast")
    model = CatenaryModel(par, build_for(par, spans=2, wind_points_per_span=2, pantographs=1))
    d = model.dynamics
    nj = d._n0.size
    rng = np.random.default_rng(5)
    seen_slack = False
    for u_scale in (0.0, 1e-3, 0.05):
        u = u_scale * rng.standard_normal(d.u.size)
        u[d._fixed] = 0.0
        taut = d.compiled.dropper_forces(u, np.zeros(nj, dtype=bool))     # tension_only(n)
        seen_slack |= bool(np.any(taut == 0.0))
        for _ in range(3):
            s = rng.random(nj) < 0.5
            got = d.compiled.dropper_forces(u, s)
            assert np.array_equal(_bits(got), _bits(transmitted(taut, s)))
        d.kernel = "numpy"
        try:
            want = d.dropper_force(u, np.zeros(nj, dtype=bool))
        finally:
            d.kernel = "compiled"
        assert np.array_equal(taut == 0.0, want == 0.0)
        np.testing.assert_allclose(taut, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))
    assert seen_slack               # droppers pushed slack by the larger displacements
