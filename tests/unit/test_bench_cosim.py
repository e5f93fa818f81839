"""bench/cosim.py's options and override sets (no run): the default rows unchanged,
``--converged-reference`` selecting the reference at its converged mesh and step where
docs/journal/2026-12-15-seed61-fast-path.md defines one (seed61) and today's run elsewhere."""
import tomllib

import pytest

from bench import cosim


def test_default_options_leave_the_speed_rows_as_they_were():
    a = cosim.parse_args([])
    assert a.cases_list == ["en300", "seed61", "wind"]
    assert not a.converged_reference and a.repeat == 1 and not a.no_pure
    for case in cosim.CASES:
        over, label = cosim.reference_for(case, a.converged_reference)
        assert over is None and label == cosim.TODAY_LABEL[case]
    # today's seed61 row is still the unconverged 0.25 m / 0.5 ms reference, and says so
    assert cosim.TODAY["seed61"]["instances.catenary.parameters.element_length"] == 0.25
    assert "NOT converged" in cosim.TODAY_LABEL["seed61"]


def test_unknown_case_is_refused():
    with pytest.raises(SystemExit):
        cosim.parse_args(["--cases", "seed61,nope"])


def test_converged_reference_for_seed61_is_m61s_override_set():
    a = cosim.parse_args(["--cases", "seed61,en300", "--converged-reference"])
    assert a.converged_reference and a.cases_list == ["seed61", "en300"]
    over, label = cosim.reference_for("seed61", True)
    assert "0.125 m / 0.25 ms" in label and "converged" in label
    p = "instances.catenary.parameters."
    assert over[p + "solver"] == "nonlinear" and over[p + "element_length"] == 0.125
    dt = over[p + "time_step"]
    assert dt == 0.00025
    # every step of the run follows the catenary's: pantograph, communication, recording
    assert over["instances.pantograph1.parameters.time_step"] == dt
    assert over["simulation.step_size"] == dt and over["simulation.output_interval"] == dt
    # the wind FMU keeps the scenario's wind step (10 x 0.5 ms = 20 x 0.25 ms = 5 ms)
    doc = tomllib.loads(cosim.scenario_path(cosim.CASES["seed61"][0]).read_text())
    wind_step = doc["instances"]["wind"]["step_multiple"] * doc["simulation"]["step_size"]
    assert over["instances.wind.step_multiple"] * dt == pytest.approx(wind_step, rel=1e-12)
    # the overrides apply to the scenario (every key lands where the scenario has its section)
    applied = cosim._scenario_doc("seed61", over)
    assert applied["instances"]["catenary"]["parameters"]["element_length"] == 0.125
    assert applied["instances"]["pantograph1"]["parameters"]["time_step"] == dt


@pytest.mark.parametrize("case", ["en300", "en250", "wind"])
def test_converged_reference_falls_back_to_today_where_none_is_defined(case):
    over, label = cosim.reference_for(case, True)
    assert over is None and label == cosim.TODAY_LABEL[case]
    assert "no converged one" in label


def test_accuracy_lines_name_their_reference(capsys):
    stats = {"mean": 156.0, "std": 32.9, "max": 227.2, "min": 41.8, "uplift_max_mm": 73.4,
             "stat_max": 254.7, "stat_min": 57.3}
    ref = {"summary": {"pantographs": {"pantograph1": stats}}}
    fast = {"summary": {"pantographs": {"pantograph1": {**stats, "min": 41.8 * 1.05}}}}
    over, label = cosim.reference_for("seed61", True)
    cosim.report_contact("seed61", ref, fast, label, names=("reference", "fast"))
    out = capsys.readouterr().out
    assert f"accuracy of fast against {label}:" in out
    assert "real min (N)" in out and "+5.00%" in out and "3.0% MISSED" in out
    assert "sigma (N)" in out and "1.5% held" in out


def test_fast_rows_are_the_guarded_predictor_and_fast_iterate_the_iterated_path():
    for case in cosim.CASES:
        assert cosim.FAST[case]["instances.catenary.parameters.pseudo_force"] == "predictor"
        it = cosim.FAST_ITERATE[case]
        assert it["instances.catenary.parameters.pseudo_force"] == "iterate"
        assert {k: v for k, v in it.items() if not k.endswith("pseudo_force")} == \
            {k: v for k, v in cosim.FAST[case].items() if not k.endswith("pseudo_force")}


@pytest.mark.parametrize("case", ["en300", "en250"])
def test_en_fast_rows_are_the_shipped_exchange_and_the_one_before(case):
    """"fast" runs the scenario's 1 ms exchange with 0.5 ms internal steps
    (docs/journal/2026-12-15-exchange-step.md);
    "fast 0.5 ms exchange" is the same but for the exchange, as shipped before stop 18."""
    doc = tomllib.loads(cosim.scenario_path(cosim.CASES[case][0]).read_text())
    fast = cosim.FAST[case]
    assert fast["simulation.step_size"] == doc["simulation"]["step_size"] == 0.001
    for key in ("instances.catenary.parameters.time_step", "instances.pantograph1.parameters.time_step"):
        assert fast[key] == 0.0005
    before = cosim.FAST_EXCHANGE_05[case]
    assert before["simulation.step_size"] == 0.0005
    assert {k: v for k, v in before.items() if k != "simulation.step_size"} == \
        {k: v for k, v in fast.items() if k != "simulation.step_size"}


def test_overrides_are_written_as_toml_values():
    # a Python bool must reach `ocsim run --set` as TOML's true/false, not the string 'True'
    assert [cosim._toml(v) for v in (True, False, 0.001, 2, "fast")] == \
        ["true", "false", "0.001", "2", '"fast"']
