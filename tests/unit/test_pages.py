"""The report page of a run and the study's claims: what the page says, escaped, relative and
without script, and the verdicts of :mod:`ocsim.line.study.claims` on known numbers.

The run page is also rendered in headless Chromium (:mod:`browser`): every image loaded,
nothing wider than the window; the screenshot is kept (``screenshots`` fixture, path printed).
"""
import json
import math

import numpy as np
import pandas as pd
import pytest

import browser
from ocsim.line import plots
from ocsim.line.report_page import overrides_of, write_run_page
from ocsim.line.study.claims import Claim, judge, parse_claims
from ocsim.line.study.spec import StudyError

SCENARIO = """title = "x"
[simulation]
stop_time = 4.6

# overrides applied by the caller (not TOML of this file):
#   simulation.stop_time = 4.6
#   instances.wind.parameters.mean_speed = 'high <b>'
"""


def _run_folder(tmp_path, status="completed", sim_time=4.6):
    d = tmp_path / "run"
    d.mkdir()
    manifest = {"ocsim_results_version": 1, "title": 'EN 50318 <300> & "quotes"',
                "status": status, "started": "2026-12-24T10:00:00+00:00",
                "scenario_path": "scenarios/en50318_2002_300.toml", "scenario": SCENARIO,
                "step_size": 0.001, "start_time": 0.0, "stop_time": 4.6, "sim_time_s": sim_time,
                "wall_time_s": 5.0, "postprocess": {"spans": [5, 6], "en50318_speed": 300},
                "versions": {"python": "3.11"},
                "fmus": {"catenary": {"kind": "catenary", "path": "build/x/Catenary.fmu",
                                      "guid": "g-1", "generation_tool": "PythonFMU 0.7.0",
                                      "build_options": {"counts": {"spans": 10}}}}}
    (d / "manifest.json").write_text(json.dumps(manifest))
    stats = {"mean": 117.4, "std": 45.0, "stat_max": 219.2, "stat_min": 15.6, "max": 207.5,
             "min": 53.5, "uplift_max_mm": 61.8, "contact_loss_percent": 0.0,
             "spans_evaluated": [5, 6]}
    summary = {"pantographs": {"pantograph1": stats}, "sim_time_s": sim_time, "wall_time_s": 5.0,
               "displacement_indices": {"b_p": 0.1, "b_v": 0.05, "b_g": 0.12,
                                        "reference": "still-air equilibrium", "x": 225.0,
                                        "exact_midspan": True}}
    (d / "summary.json").write_text(json.dumps(summary))
    x = np.linspace(0.0, 383.0, 4600)
    f = 117 + 30 * np.sin(2 * np.pi * x / 60.0)
    png = plots.plot_contact_force(d / "plots" / "contact_force_pantograph1.png", x, f, f, stats,
                                   spans=[5, 6], span_length=60.0)
    return d, [png]


def test_run_page_shows_the_table_against_the_ranges_escaped_and_relative(tmp_path, screenshots):
    d, pngs = _run_folder(tmp_path)
    page = write_run_page(d, pngs)
    text = page.read_text()
    assert page == d / "report.html"
    assert "<script" not in text and "http" not in text.replace("http-equiv", "")
    assert "EN 50318 &lt;300&gt; &amp; &quot;quotes&quot;" in text      # the title escaped
    assert "110 – 120" in text and "32 – 40" in text                    # the 300 km/h ranges
    assert text.count('<span class="out">OUT</span>') == 1              # σ = 45 N is out
    assert "7 of 8</span> quantities inside" in text
    assert 'src="plots/contact_force_pantograph1.png"' in text          # relative
    assert "high &lt;b&gt;" in text and "2 override(s)" in text
    assert "Catenary.fmu" in text and "{&quot;spans&quot;: 10}" in text
    found = browser.assert_page_reads(page, screenshots / "unit_run_report.png", width=900)
    assert [i["ok"] for i in found["images"]] == [True]
    assert found["images"][0]["shown"] <= 900          # scaled into the window


def test_a_partial_run_says_so_at_the_top(tmp_path):
    d, pngs = _run_folder(tmp_path, status="interrupted", sim_time=2.0)
    text = write_run_page(d, pngs, note="partial run (status \"interrupted\"; 2 of 4.6 s "
                                        "simulated)").read_text()
    assert text.index('class="note"') < text.index('id="summary"')
    assert "partial run (status &quot;interrupted&quot;; 2 of 4.6 s simulated)" in text


def test_overrides_are_read_back_from_the_scenario_text():
    assert overrides_of(SCENARIO) == [("simulation.stop_time", "4.6"),
                                      ("instances.wind.parameters.mean_speed", "'high <b>'")]
    assert overrides_of("title = 'x'\n") == []


@pytest.mark.parametrize("row, message", [
    ({"figure": "b_indices"}, r"`claims\[0\].seed` is required"),
    ({"figure": "b", "seed": "s", "quantity": "b_g"}, r"`quantity` and `trend` go together"),
    ({"figure": "b", "seed": "s", "quantity": "b_g", "trend": "rising"},
     r"`claims\[0\].trend` = 'rising' must be one of"),
    ({"figure": "b", "seed": "s", "quantity": "b_g", "trend": "minimum"},
     r"a minimum claim needs the x value"),
    ({"figure": "b", "seed": "s", "quantity": "b_g", "trend": "flat"},
     r"a flat claim needs a relative tolerance"),
    ({"figure": "b", "seed": "s", "quantity": "b_g", "trend": "increasing", "x_range": [1, 0]},
     r"`claims\[0\].x_range` = \[1, 0\] must be \[low, high\]"),
    ({"figure": "b", "seed": "s", "verdict": "agrees"}, r"unknown key `verdict`"),
])
def test_bad_claims_are_errors_naming_the_key(row, message):
    with pytest.raises(StudyError, match=message):
        parse_claims([row], "U")


def _aggregates(means, cis=None, U=(10.0, 20.0, 30.0)):
    cis = cis or [math.nan] * len(means)
    return pd.DataFrame({"U": list(U), "n": 2, "b_g.mean": means, "b_g.ci95": cis})


@pytest.mark.parametrize("trend, means, cis, verdict, within", [
    ("increasing", [1.0, 2.0, 4.0], [0.1, 0.1, 0.1], "agrees", False),
    ("increasing", [1.0, 2.0, 4.0], [0.1, 1.5, 0.1], "agrees", True),    # 1→2 inside the CIs
    ("increasing", [1.0, 3.0, 2.0], None, "disagrees", False),
    ("decreasing", [3.0, 2.0, 1.0], None, "agrees", False),
])
def test_trend_verdicts(trend, means, cis, verdict, within):
    v = judge(Claim("b_indices", "seed", "b_g", trend), _aggregates(means, cis), "U", [])
    assert (v.verdict, v.within_ci) == (verdict, within)
    assert "b_g" in v.evidence and "(U = 30)" in v.evidence


def test_flat_minimum_and_range_verdicts():
    agg = _aggregates([3.30, 3.31, 2.0])
    flat = Claim("b", "s", "b_g", "flat", x_range=(10.0, 20.0), tolerance=0.02)
    assert judge(flat, agg, "U", []).verdict == "agrees"          # 0.3 % in [10, 20]
    assert judge(Claim("b", "s", "b_g", "flat", tolerance=0.02), agg, "U", []).verdict == "disagrees"
    assert judge(Claim("b", "s", "b_g", "minimum", at=30.0), agg, "U", []).verdict == "agrees"
    assert judge(Claim("b", "s", "b_g", "minimum", at=10.0), agg, "U", []).verdict == "disagrees"
    not_run = judge(Claim("b", "s", "b_g", "minimum", at=25.0), agg, "U", [])
    assert not_run.verdict == "not checked" and "U = 25 was not run" in not_run.evidence
    one = judge(Claim("b", "s", "b_g", "increasing", x_range=(25.0, 35.0)), agg, "U", [])
    assert one.verdict == "not checked" and "fewer than two" in one.evidence
    assert judge(Claim("b", "s", "b_p", "increasing"), agg, "U", []).verdict == "not checked"
    assert judge(Claim("b", "s"), agg, "U", []).verdict == "not checked"


def test_a_trend_must_hold_in_every_series():
    agg = pd.DataFrame({"gamma": [0.0, 90.0, 0.0, 90.0], "U": [10.0, 10.0, 20.0, 20.0],
                        "b_g.mean": [1.0, 2.0, 2.0, 1.5], "b_g.ci95": [math.nan] * 4})
    v = judge(Claim("b", "s", "b_g", "increasing"), agg, "gamma", ["U"])
    assert v.verdict == "disagrees" and "U = 10: " in v.evidence and "U = 20: " in v.evidence
    assert Claim("midspan_boxplots", "s").matches("midspan_boxplots_U20")
