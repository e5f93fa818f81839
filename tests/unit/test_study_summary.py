"""`summary.json` mid-span displacement statistics (closed forms on synthetic records)."""

import numpy as np
import pytest

from ocsim.cosim.results import Results
from ocsim.line.summary import DISPLACEMENT_KEYS, midspan_statistics, summarize

# n samples of a ramp a·k: mean a(n−1)/2, quartiles by linear interpolation a(n−1)·q,
# population σ = a·sqrt((n² − 1)/12)
N, A = 401, 0.001


def _results():
    t = np.arange(N) * 0.02
    k = np.arange(N, dtype=float)
    signals = {"catenary.midspan_cw_dy[5]": A * k, "catenary.midspan_cw_dz[5]": -A * k,
               "catenary.midspan_cw_dy[6]": np.full(N, 0.25),
               "catenary.midspan_cw_dz[6]": np.zeros(N)}
    return Results(t, signals, {s: "m" for s in signals}, {})


POST = {"catenary": "catenary", "spans": [5, 6, 7], "span_length": 50.0, "pantographs": []}


def test_statistics_of_every_evaluated_span_with_a_recorded_midspan():
    out = midspan_statistics(_results(), "catenary", POST)
    assert sorted(out) == ["5", "6"]          # span 7's mid-span is not recorded: left out
    lat = out["5"]["lateral"]
    assert tuple(lat) == DISPLACEMENT_KEYS
    assert lat["mean"] == pytest.approx(A * (N - 1) / 2, rel=1e-12)
    assert lat["std"] == pytest.approx(A * np.sqrt((N**2 - 1) / 12), rel=1e-12)
    assert (lat["q1"], lat["median"], lat["q3"]) == pytest.approx(
        (A * (N - 1) * 0.25, A * (N - 1) * 0.5, A * (N - 1) * 0.75), rel=1e-12)
    assert (lat["min"], lat["max"]) == (0.0, A * (N - 1))
    ver = out["5"]["vertical"]
    assert (ver["min"], ver["max"], ver["median"]) == pytest.approx((-A * (N - 1), 0.0,
                                                                     -A * (N - 1) / 2), rel=1e-12)
    assert out["6"]["lateral"]["std"] == 0.0 and out["6"]["lateral"]["mean"] == 0.25
    assert out["5"]["x"] == 225.0 and out["5"]["exact_midspan"] is True


def test_summary_carries_them():
    s = summarize(_results(), POST, 0.02)
    assert s["midspan_displacement"]["6"]["lateral"]["max"] == 0.25
