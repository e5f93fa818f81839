"""Issue 24: what a study worker does once, and the sets an exchange leaves out, change no
result. Whole coupled runs of the seed §6.1 scenario (wind + catenary + DSA380, the wind
decimated 10:1), shortened, compared bit for bit (every recorded signal, the summary).

- the memos (the wind's AR fit, the catenary's static configuration, the model descriptions):
  a run that reuses them (a second seed in the same process) against the same run with
  ``OCSIM_MEMO=0``;
- the held wind not set again on the catenary at the nine exchanges of ten where it did not
  change (``Exchange.push_fresh``): against the exchange that sets it every time, under
  Gauss–Seidel and under the iterative algorithm (its FMU state restores).
"""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from ocsim.cosim.algorithm.connections import Exchange
from ocsim.cosim.observers import Observer
from ocsim.cosim.results import read_results, results_file
from ocsim.line.build import build_fmu
from ocsim.line.run import run_scenario
from ocsim.line.scenario import load_scenario

SCENARIO = "wind_pantograph_300.toml"
STOP = {"simulation.stop_time": 0.04}       # 80 exchanges, 8 wind updates


class _Keep(Observer):
    def simulation_finished(self, execution, error):
        self.exchange = execution.algorithm.exchange
        self.counters = dict(execution.algorithm.counters)


def _run(scenario_dir, out, **overrides):
    sc = load_scenario(scenario_dir / SCENARIO, builder=build_fmu,
                       overrides={**STOP, **overrides})
    keep = _Keep()
    res = run_scenario(sc, out, progress=False, extra_observers=[keep])
    assert res.steps == sc.n_steps
    return keep


def _same_run(a, b) -> None:
    ra, rb = read_results(results_file(a)), read_results(results_file(b))
    assert list(ra.signals) == list(rb.signals) and len(ra.signals) > 20
    assert ra.time.tobytes() == rb.time.tobytes()
    for name in ra.signals:
        assert np.asarray(ra[name]).tobytes() == np.asarray(rb[name]).tobytes(), name
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("wall_time_s", "startup_wall_s", "stepping_wall_s"):    # times, not results
        sa.pop(key, None), sb.pop(key, None)
    assert sa == sb


def test_a_case_reusing_the_memos_is_bit_identical_to_one_without(scenario_dir, tmp_path,
                                                                    monkeypatch):
    monkeypatch.setenv("OCSIM_MEMO", "0")
    _run(scenario_dir, tmp_path / "fresh", **{"simulation.seed": 2})
    monkeypatch.setenv("OCSIM_MEMO", "1")
    fits = sys.modules["ocsim_wind.field"].AR_FITS
    models = sys.modules["ocsim_catenary.reuse"].STATIC_MODELS
    hits = (fits.hits, models.hits)
    _run(scenario_dir, tmp_path / "seed1", **{"simulation.seed": 1})
    _run(scenario_dir, tmp_path / "reused", **{"simulation.seed": 2})
    assert fits.hits >= hits[0] + 3 and models.hits >= hits[1] + 1   # seed 2 reused seed 1's
    _same_run(tmp_path / "fresh", tmp_path / "reused")


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "iterative"])
def test_held_wind_not_set_again_changes_nothing(scenario_dir, tmp_path, monkeypatch, algorithm):
    over = {"simulation.algorithm": algorithm}
    kept = _run(scenario_dir, tmp_path / "held", **over)
    # the catenary's wind: 3 x 102 inputs, set at 8 of the 80 exchanges (and the first)
    assert kept.exchange.skipped_sets >= 70
    if algorithm == "iterative":
        assert kept.counters["rollbacks"] > 0          # states were restored
    monkeypatch.setattr(Exchange, "set_held_sources", lambda self, held: None)
    every = _run(scenario_dir, tmp_path / "every", **over)
    assert every.exchange.skipped_sets == 0
    _same_run(tmp_path / "held", tmp_path / "every")
