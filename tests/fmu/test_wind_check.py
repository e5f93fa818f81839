"""``ocsim wind-check`` on both generators: the spectral path end to end on a small build.

Glossary: S the continuous target (seed Table 2), band-limited at f_N = 1/(2 dt) for
``sample_target = "band-limited"``; Davenport coh = exp(-n D/U); z a band's (simulated - target)
over its standard error across the K segments (spectral: K seeds, one segment each). Tolerance:
4 standard errors (the house rule for seeded ensembles, tests/unit/test_wind_spectral.py).
The check runs in a subprocess (``python -m ocsim.cli``): the FMU ships its own
``ocsim_wind`` and this test process imports the source tree's.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from ocsim_wind import SPECTRA
from ocsim_wind.correlation import coherence_distance
from ocsim_wind.validation import check_targets

BUILD = {"spans": 1, "wind_points_per_span": 5}     # 12 points: fast (one FMU per segment)
# choice: the wind-check default, 32 seeds of 204.8 s (about 45 s of CPU; 11 min wall on the
# loaded 2-core machine). With 16 seeds one coherence band (cross-wind, 50 m) reached
# |z| = 4.3: the jackknife SE of 4-bin bands is optimistic with few realisations
SEGMENTS = 32
Z_TOL = 4.0


def test_spectral_targets_are_the_continuous_spectrum_and_exact_davenport():
    t = check_targets({"method": "spectral", "sample_target": "band-limited"}, 2048, 4, [1, 5],
                      build=BUILD)
    f = np.asarray(t["f"])[1:]
    i, pts, U = t["point"], np.asarray(t["points"]), np.asarray(t["mean_speed"])
    S = SPECTRA["kaimal"](f, pts[i, 2], U[i], t["friction_velocity"])
    np.testing.assert_allclose(t["target_psd"][0], S, rtol=1e-14)
    np.testing.assert_allclose(t["model_psd"][0], S, rtol=1e-14)
    # co-coherence of a band of 4 bins: sum of sqrt(S_i S_j) coh over sqrt(sum S_i sum S_j)
    D = coherence_distance(pts, 16.0, 6.0, 10.0)
    j = i + 5
    fbins = np.asarray(t["f"])[1:1 + 4 * len(t["f_band"])]
    Si, Sj = (SPECTRA["panofsky"](fbins, pts[k, 2], U[k], t["friction_velocity"]) for k in (i, j))
    coh = np.exp(-fbins * D[i, j] / (0.5 * (U[i] + U[j])))
    expected = (np.sqrt(Si * Sj) * coh).reshape(-1, 4).sum(1) / np.sqrt(
        Si.reshape(-1, 4).sum(1) * Sj.reshape(-1, 4).sum(1))
    np.testing.assert_allclose(t["model_coherence"][2][1], expected, rtol=1e-12)
    # the AR path's model coherence is its own, not Davenport (0.48 against 0.92 at 0.01 Hz,
    # vertical, README): the two paths do differ
    a = check_targets({"method": "ar", "sample_target": "aliased"}, 2048, 4, [1, 5], build=BUILD)
    assert np.max(np.abs(np.asarray(a["model_coherence"][2][0]) -
                         np.asarray(t["model_coherence"][2][0]))) > 0.05


def test_wind_check_of_the_spectral_generator_passes_on_its_targets(tmp_path):
    cmd = [sys.executable, "-m", "ocsim.cli", "wind-check", "--method", "spectral",
           "--sample-target", "band-limited", "--spans", "1", "--wind-points-per-span", "5",
           "--segments", str(SEGMENTS), "--fmu-dir", str(tmp_path / "fmu"),
           "--out", str(tmp_path / "out"), "--quiet"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = json.loads((tmp_path / "out" / "wind_check.json").read_text())
    assert s["method"] == "spectral" and s["segments_from"].startswith("seeds 1..32")
    for name, c in s["components"].items():
        assert np.all(np.abs(c["z_scores"]) < Z_TOL), (name, c["z_scores"])
    for name, c in s["coherence"].items():
        for sep, v in c.items():
            assert v["max_abs_z_simulated_vs_model"] < Z_TOL, (name, sep, v)
    assert all((tmp_path / "out" / p).exists()
               for p in ("spectra.png", "coherence.png", "timeseries.png"))
