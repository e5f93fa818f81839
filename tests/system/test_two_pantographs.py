"""Two pantographs through the FMUs (catenary built with K = 2): short runs on small builds of
the two shipped two-pantograph scenarios (EN 50318, no wind; the seed catenary in the seed's
wind) in which the trailing pantograph is far enough behind that nothing it does can reach the
leading one within the run, so the leading one must see what it sees alone.

Glossary: c = sqrt(T/rho) transverse wave speed, c_ax = sqrt(EA/rho) axial wave speed, the
larger of contact wire and messenger; v = 83.3 m/s; a transverse wave from the trailing
pantograph closes on the leading one at (c - v), so over a gap g it needs g/(c - v) s.
- EN 50318: c = sqrt(16000/1.07) = 122.3 m/s (messenger; contact wire sqrt(20000/1.35) =
  121.7 m/s), c_ax = sqrt(1.4e7/1.07) = 3617 m/s.
- seed: c = sqrt(27000/1.082) = 158.0 m/s (contact wire; messenger sqrt(21000/1.068) =
  140.2 m/s), c_ax = sqrt(1e6/1.068) = 967.6 m/s (messenger).
The wind FMU's field depends on the seed and the wind-point layout only, so both runs of a pair
(same seed, same spans) get the same wind."""
import json

import numpy as np
import pytest

from ocsim.cosim.results import read_results

V, GAP, STOP = 83.33333333333333, 100.0, 0.4

#: 0.5 m elements, 0.5 ms steps: small and coarse, the same in both runs of a pair
_COMMON = {"instances__catenary__parameters__element_length": 0.5,
           "instances__catenary__parameters__time_step": 0.0005,
           "simulation__step_size": 0.0005, "simulation__stop_time": STOP,
           "instances__pantograph1__parameters__time_step": 0.0005,
           "instances__pantograph1__parameters__x0": GAP}
CASES = {
    # 4 spans of 60 m (240 m)
    "en50318": dict(single="en50318_2002_300.toml", two="en50318_2002_300_two_pantographs.toml",
                    c=122.3, c_axial=3617.0, small={"fmus__catenary__counts__spans": 4,
                                                    "postprocess__spans": [3]},
                    paths=lambda k: {"fmus__catenary__path": f"../build/fmus/small_k{k}/Catenary.fmu"}),
    # 3 spans of 50 m (150 m): the leading one ends the run at 133 m
    "wind": dict(single="wind_pantograph_300.toml", two="wind_two_pantographs_300.toml",
                 # the reference path in both runs (both scenarios ship the fast path since
                 # issue 10): on the fast path the leading force differs by 1.7e-6 N
                 # before the axial front, beyond this test's 1e-6 N
                 c=158.0, c_axial=967.6, small={"instances__catenary__parameters__solver": "nonlinear",
                                                "fmus__catenary__counts__spans": 3,
                                                "fmus__wind__counts__spans": 3,
                                                "postprocess__spans": [3],
                                                "postprocess__midspan_span": 3},
                 paths=lambda k: {"fmus__catenary__path": f"../build/fmus/small_seed_s3_k{k}/Catenary.fmu",
                                  "fmus__wind__path": "../build/fmus/small_seed_s3/WindField.fmu"}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_trailing_pantograph_far_behind_leaves_the_leading_one_unchanged(run, case):
    cc = CASES[case]
    assert GAP / (cc["c"] - V) > 2 * STOP        # no transverse wave of the trailing one arrives
    small = {**_COMMON, **cc["small"]}
    _, _, one = run(cc["single"], f"{case}_one", **small, **cc["paths"](1))
    _, res, two = run(cc["two"], f"{case}_two", **small, **cc["paths"](2),
                      instances__pantograph2__parameters__time_step=0.0005,
                      instances__pantograph2__parameters__x0=0.0)
    r1, r2 = read_results(one / "results.h5"), read_results(two / "results.h5")
    np.testing.assert_array_equal(r1.time, r2.time)
    lead_alone = np.asarray(r1["pantograph1.contact_force"])
    lead = np.asarray(r2["pantograph1.contact_force"])
    trail = np.asarray(r2["pantograph2.contact_force"])
    # the trailing one moves on the integer time grid (both start from static contact on a
    # wire at its equilibrium and may lose contact briefly at the start: measured for the
    # leading one alone too, so not a two-pantograph effect)
    np.testing.assert_allclose(np.asarray(r2["pantograph2.x"]), V * r2.time, rtol=0, atol=1e-9)
    # the trailing one does its own dynamics (its force varies by more than a newton)
    assert np.ptp(trail) > 1.0
    # the leading one: untouched (to round-off: the implicit Newmark solve lets a disturbance
    # run slightly ahead of a front; measured max 8e-10 N on the EN build, 4e-11 N on the seed
    # build) until the axial front of the trailing one's force arrives; 1e-6 N is 1e-8 of a
    # 100 N static force
    before = r2.time < GAP / cc["c_axial"]
    assert before.sum() > 40
    assert np.max(np.abs(lead - lead_alone)[before]) < 1e-6
    # after it, the tension coupling (second order in the wire slope) changes the statistics
    # by a small amount: measured on the EN build -0.01 % (mean), -0.24 % (std), -0.03 % (max),
    # +0.06 % (min); on the seed build in wind <= 0.004 % each; 1 % is far inside the EN 50318
    # sigma band (32-40 N, +-11 %), i.e. "unchanged" for any validation
    s1 = json.loads((one / "summary.json").read_text())["pantographs"]["pantograph1"]
    s2 = json.loads((two / "summary.json").read_text())["pantographs"]
    assert "pantograph2" in s2
    for key in ("mean", "std", "max", "min"):
        assert s2["pantograph1"][key] == pytest.approx(s1[key], rel=0.01), key
