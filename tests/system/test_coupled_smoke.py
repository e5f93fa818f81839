"""Short coupled runs through the real FMUs: catenary ↔ pantograph on a small build, and
wind → catenary → pantograph. Each checks that the run reached its stop time (the fixture) and
that the summary has its keys."""
import json

import numpy as np
import pytest

from ocsim.line.postprocess import STATISTICS_KEYS
from ocsim.cosim.results import read_results

#: 2 spans, 1 m elements, 0.3 s: the smallest coupled system that still has droppers, steady arms
#: and a support between the spans
SMALL = {"fmus__catenary__counts__spans": 2, "instances__catenary__parameters__element_length": 1.0,
         "simulation__stop_time": 0.3, "postprocess__spans": [1],
         "postprocess__en50318_speed": 300}


def test_small_catenary_pantograph_run(run):
    sc, res, out = run("en50318_2002_300.toml", "smoke", **SMALL,
                       fmus__catenary__path="../build/fmus/small/Catenary.fmu")
    summary = json.loads((out / "summary.json").read_text())
    stats = summary["pantographs"]["pantograph1"]
    assert set(stats) == set(STATISTICS_KEYS)
    r = read_results(out / "results.h5")
    f, x = r["pantograph1.contact_force"], r["pantograph1.x"]
    # static contact at t0: the pantograph starts with its 120 N static force
    assert f[0] == pytest.approx(120.0, abs=1e-9)
    assert np.all(np.isfinite(f)) and np.all(f >= 0.0)
    # x = x0 + v t on the integer time grid
    np.testing.assert_allclose(x, 83.33333333333333 * r.time, rtol=0, atol=1e-9)
    assert r.time[-1] == pytest.approx(0.3)


def test_wind_catenary_pantograph_run(run):
    small = {"fmus__wind__counts__spans": 2, "fmus__catenary__counts__spans": 2,
             "fmus__wind__path": "../build/fmus/small_seed/WindField.fmu",
             "fmus__catenary__path": "../build/fmus/small_seed/Catenary.fmu",
             "instances__catenary__parameters__element_length": 1.0,
             "simulation__stop_time": 0.6, "postprocess__spans": [1], "postprocess__midspan_span": 1}
    sc, res, out = run("wind_pantograph_300.toml", "wind_smoke", **small)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["pantographs"]["pantograph1"]) == set(STATISTICS_KEYS)
    b = summary["displacement_indices"]
    assert {"b_p", "b_v", "b_g", "exact_midspan"} <= set(b) and b["exact_midspan"] is True
    assert b["b_g"] >= max(b["b_p"], b["b_v"]) > 0.0          # the norm bounds both parts
    r = read_results(out / "results.h5")
    # the wind moves the contact wire sideways at mid-span 1 (γ = 80°: the wind blows to +Y)
    dy = r["catenary.midspan_cw_dy[1]"]
    assert np.max(np.abs(dy)) > 1e-4
    # the wind FMU steps every 10th communication step, the others every step
    assert res.counters["slave_steps"]["wind"] * 10 == res.counters["slave_steps"]["catenary"]
