"""EN 50318:2002 reference case through the three FMUs (catenary `en50318-2002` parameters,
2-mass pantograph `en50318-2002`, no wind), against every range of REFERENCE-DATA.md §3.

The shipped scenarios run the catenary's fast path (``solver = "fast"``, 0.25 m, 0.5 ms; issue
10, docs/journal/2026-12-14-fast-catenary-path.md), exchanging every 1 ms
(docs/journal/2026-12-15-exchange-step.md). 300 km/h is part of the CI suite; 250 km/h is marked slow, and
so is the reference path (``solver = "nonlinear"``, 0.125 m, 0.25 ms: ≈ 80 s quiet for 4.6 s
simulated at 300 km/h), which must hold the same ranges and against which the fast path is
held to issue 10's tolerances. A quantity outside its range is not hidden: it goes into
KNOWN_MISSES with the reason, and its test is a strict xfail (it fails the suite once it passes,
so the entry must then be removed).
"""
import json

import pytest

from ocsim.line.en50318 import EN50318_2002_RANGES
from ocsim.line.postprocess import STATISTICS_KEYS
from ocsim.cosim.results import read_results

#: (speed, quantity) -> why ocsim misses the range (orchestrator/README.md, "EN 50318:2002")
KNOWN_MISSES: dict[tuple[int, str], str] = {}

QUANTITIES = list(EN50318_2002_RANGES[300])


def _params(speed):
    out = []
    for q in QUANTITIES:
        marks = [pytest.mark.slow] if speed == 250 else []
        if (speed, q) in KNOWN_MISSES:
            marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_MISSES[(speed, q)]))
        out.append(pytest.param(speed, q, marks=marks, id=f"{speed}-{q}"))
    return out


@pytest.fixture(scope="module")
def en50318(run):
    cache = {}

    def get(speed):
        if speed not in cache:
            sc, res, out = run(f"en50318_2002_{speed}.toml")
            summary = json.loads((out / "summary.json").read_text())
            cache[speed] = (sc, res, out, summary["pantographs"]["pantograph1"])
        return cache[speed]

    return get


@pytest.mark.parametrize("speed,quantity", _params(300) + _params(250))
def test_quantity_inside_the_en50318_range(en50318, speed, quantity):
    *_, stats = en50318(speed)
    lo, hi = EN50318_2002_RANGES[speed][quantity]
    assert lo <= stats[quantity] <= hi, f"{quantity} = {stats[quantity]:.3f}, range {lo} … {hi}"


@pytest.mark.parametrize("speed", [300, pytest.param(250, marks=pytest.mark.slow)])
def test_run_is_complete_and_consistent(en50318, speed):
    sc, res, out, stats = en50318(speed)
    assert set(stats) == set(STATISTICS_KEYS)
    assert stats["spans_evaluated"] == [5, 6]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["sim_time_s"] == pytest.approx(sc.stop_time)
    # the pantograph passed the whole of span 6 (x = 360 m) before the run ended
    x = read_results(out / "results.h5")["pantograph1.x"]
    assert x[0] == 0.0 and x[-1] > 360.0
    # Fm ± 3σ are those of the mean and σ reported (no separate path)
    assert stats["stat_max"] == pytest.approx(stats["mean"] + 3 * stats["std"], rel=1e-12)
    assert stats["stat_min"] == pytest.approx(stats["mean"] - 3 * stats["std"], rel=1e-12)
    # the static force of the reference pantograph is 120 N: the mean is within 3 % of it
    # (a lasting mean uplift of the wire lowers it slightly; EN range 110-120 N)
    assert stats["mean"] == pytest.approx(120.0, rel=0.03)


#: the reference path of the EN 50318 scenarios (today's before issue 10), as overrides
REFERENCE = {"instances__catenary__parameters__solver": "nonlinear",
             "instances__catenary__parameters__element_length": 0.125,
             "instances__catenary__parameters__time_step": 0.00025,
             "instances__pantograph1__parameters__time_step": 0.00025,
             "simulation__step_size": 0.00025}
#: issue 10: the fast path against the reference, relative (σ, real max, real min, uplift)
FAST_TOLERANCE = {"std": 0.015, "max": 0.02, "min": 0.03, "uplift_max_mm": 0.02}


@pytest.fixture(scope="module")
def en50318_reference(run):
    sc, res, out = run("en50318_2002_300.toml", out_name="en50318_300_reference", **REFERENCE)
    return json.loads((out / "summary.json").read_text())["pantographs"]["pantograph1"]


@pytest.mark.slow
@pytest.mark.parametrize("quantity", QUANTITIES)
def test_reference_path_holds_the_en50318_range(en50318_reference, quantity):
    lo, hi = EN50318_2002_RANGES[300][quantity]
    value = en50318_reference[quantity]
    assert lo <= value <= hi, f"{quantity} = {value:.3f}, range {lo} … {hi}"


@pytest.mark.slow
@pytest.mark.parametrize("quantity", list(FAST_TOLERANCE))
def test_fast_path_keeps_issue_10_tolerances_against_the_reference(en50318, en50318_reference,
                                                                   quantity):
    *_, fast = en50318(300)
    rel = fast[quantity] / en50318_reference[quantity] - 1.0
    # issue 10's tolerance per quantity (measured: σ +0.8 %, max +0.4 %, min +1.7 %, uplift +0.1 %;
    # exchanging every 0.5 ms, as shipped before stop 18: +1.1, +1.4, +2.6, +0.2 %)
    assert abs(rel) <= FAST_TOLERANCE[quantity], f"{quantity}: {rel:+.2%}"


def test_report_page_of_the_300_kmh_run_reads_in_a_browser(en50318, screenshots):
    """`ocsim report` writes report.html beside the plots: the summary table against the
    300 km/h ranges, the three plots, the scenario and the manifest; in headless Chromium every
    plot loads and nothing is wider than the window (screenshot kept, path printed)."""
    import browser
    from ocsim.cli import main

    *_, out, stats = en50318(300)
    assert main(["report", str(out)]) == 0
    page = out / "report.html"
    text = page.read_text()
    assert "EN 50318:2002, 300 km/h" in text and "110 – 120" in text
    assert f"{stats['mean']:.2f}" in text and "8 of 8</span> quantities inside" in text
    found = browser.assert_page_reads(page, screenshots / "en50318_300_report.png")
    assert sorted(i["src"] for i in found["images"]) == [
        "plots/contact_force_pantograph1.png", "plots/contact_force_spectrum_pantograph1.png",
        "plots/support_uplift.png"]
    assert all(not h.startswith(("/", "file:", "http")) for h in found["links"])
