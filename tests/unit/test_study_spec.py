"""Study files: checks before anything runs, and expansion into cases (fake model
descriptions, no FMU, no cluster)."""

import json
import tomllib

import pytest

import study_fakes as fakes
from ocsim.cli import main
from ocsim.commands import EXIT_BAD_INPUT
from ocsim.line.study.case_folder import SCENARIO_FILE
from ocsim.line.study.execute import execute, plan_study
from ocsim.line.study.spec import StudyError, load_study

AXES = """
    [[axes]]
    name = "U"
    parameter = "instances.model.parameters.mean_speed"
    unit = "m/s"
    values = [10.0, 20.0, 30.0]
    [[axes]]
    name = "gamma"
    parameter = "instances.model.parameters.deflection_angle"
    values = [0.0, 90.0]
    """


def _plan(tmp_path, body, **kw):
    path = fakes.write_study(tmp_path / "s", body)
    study = load_study(path, **{k: kw.pop(k) for k in ("quick", "seeds") if k in kw})
    return study, plan_study(study, tmp_path / "out", describe=fakes.describe)


def test_product_of_axes_times_seeds_in_point_major_order(tmp_path):
    study, plan = _plan(tmp_path, AXES + "[ensemble]\nseeds = 2\nfirst_seed = 5\n")
    cases = [pc.case for pc in plan.cases]
    assert len(cases) == 3 * 2 * 2
    assert [(dict(c.values)["U"], dict(c.values)["gamma"], c.seed) for c in cases[:5]] == [
        (10.0, 0.0, 5), (10.0, 0.0, 6), (10.0, 90.0, 5), (10.0, 90.0, 6), (20.0, 0.0, 5)]
    assert [c.point for c in cases[::2]] == [1, 2, 3, 4, 5, 6]
    assert len({c.id for c in cases}) == len(cases)
    c = cases[3]
    assert c.id == "p002_U=10_gamma=90_seed=6"
    assert c.overrides == {"instances.model.parameters.mean_speed": 10.0,
                           "instances.model.parameters.deflection_angle": 90.0,
                           "simulation.seed": 6}


def test_each_case_is_a_scenario_file_with_its_overrides_and_a_title_stating_them(tmp_path):
    study, plan = _plan(tmp_path, 'title = "Fake study"\n' + AXES)
    pc = plan.cases[3]
    doc = tomllib.loads(pc.text)
    assert doc["instances"]["model"]["parameters"] == {"sleep": 0.0, "mean_speed": 20.0,
                                                       "deflection_angle": 90.0}
    assert doc["simulation"]["seed"] == 1
    assert doc["title"] == "Fake study — U = 20 m/s, gamma = 90, seed 1"
    assert "#   instances.model.parameters.mean_speed = 20" in pc.text
    # the FMU path is absolute: the file runs from anywhere
    assert doc["fmus"]["model"]["path"] == str((tmp_path / "s" / "model.fmu").resolve())


def test_zip_takes_the_ith_values_together_and_scale_multiplies(tmp_path):
    body = """
        combine = "zip"
        [[axes]]
        name = "r_t"
        parameter = "instances.model.parameters.mean_speed"
        scale = 27000.0
        values = [0.8, 1.2]
        [[axes]]
        parameter = "instances.model.parameters.deflection_angle"
        values = [10.0, 20.0]
        """
    study, plan = _plan(tmp_path, body)
    assert [(pc.case.values, pc.case.overrides["instances.model.parameters.mean_speed"])
            for pc in plan.cases] == [
        ((("r_t", 0.8), ("deflection_angle", 10.0)), 0.8 * 27000.0),
        ((("r_t", 1.2), ("deflection_angle", 20.0)), 1.2 * 27000.0)]


ZIP_WITH = """
    [[axes]]
    name = "L"
    parameter = "instances.model.parameters.mean_speed"
    values = [40.0, 50.0, 60.0]
    [[axes]]
    name = "mode"
    parameter = "instances.model.parameters.sleep"
    values = [0.0, 1.0]
    [[axes]]
    name = "dx"
    parameter = "instances.model.parameters.deflection_angle"
    zip_with = "L"
    values = [4.0, 5.0, 6.0]
    """


def test_zip_with_pairs_two_axes_and_combines_the_pair_with_the_others(tmp_path):
    study, plan = _plan(tmp_path, ZIP_WITH)
    got = [tuple(v for _, v in pc.case.values) for pc in plan.cases]
    assert got == [(40.0, 0.0, 4.0), (40.0, 1.0, 4.0), (50.0, 0.0, 5.0), (50.0, 1.0, 5.0),
                   (60.0, 0.0, 6.0), (60.0, 1.0, 6.0)]
    assert study.groups() == [[0, 2], [1]]
    study.plot_x = "L"
    assert study.series_axes() == ["mode"]   # dx goes with the x axis: no curve per dx value


def test_zip_with_a_value_may_repeat_in_distinct_pairs_but_a_pair_may_not(tmp_path):
    three = ZIP_WITH.replace("[40.0, 50.0, 60.0]", "[40.0, 50.0, 40.0]")
    study, plan = _plan(tmp_path, three)
    assert [(dict(pc.case.values)["L"], dict(pc.case.values)["dx"]) for pc in plan.cases[::2]] \
        == [(40.0, 4.0), (50.0, 5.0), (40.0, 6.0)]
    twice = three.replace("[4.0, 5.0, 6.0]", "[4.0, 5.0, 4.0]")
    path = fakes.write_study(tmp_path / "twice", twice)
    with pytest.raises(StudyError, match=r"`axes\[0\].values` \(zipped axes `L`, `dx`\) repeats "
                                         r"a value: \[\[40.0, 4.0\], \[50.0, 5.0\], \[40.0, 4.0\]\]"):
        load_study(path)


def test_zip_with_quick_values_keep_the_pairs(tmp_path):
    body = ZIP_WITH + "[quick]\nvalues = { L = [40.0, 60.0] }\n"
    study, _ = _plan(tmp_path, body, quick=True)
    assert [a.values for a in study.axes] == [(40.0, 60.0), (0.0, 1.0), (4.0, 6.0)]
    bad = ZIP_WITH + "[quick]\nvalues = { L = [40.0, 60.0], dx = [5.0, 6.0] }\n"
    path = fakes.write_study(tmp_path / "bad", bad)
    with pytest.raises(StudyError, match=r"`quick.values.dx` = \[5.0, 6.0\] does not pair with "
                                         r"`quick.values.L` = \[40.0, 60.0\]"):
        load_study(path, quick=True)


@pytest.mark.parametrize("body, message", [
    ("[[axes]]\nparameter = \"instances.model.parameters.mean_speed\"\nvalues = []\n",
     r"`axes\[0\].values` \(axis `instances.model.parameters.mean_speed`\) must be a non-empty "
     r"array, got \[\] \(rule: an axis has at least one value\)"),
    ("combine = \"zip\"\n[[axes]]\nparameter = \"instances.model.parameters.mean_speed\"\n"
     "values = [1.0, 2.0]\n[[axes]]\nparameter = \"instances.model.parameters.sleep\"\n"
     "values = [0.0]\n",
     r"zipped axes must have equal numbers of values, got \{'mean_speed': 2, 'sleep': 1\}"),
    (AXES + "[ensemble]\nseeds = 0\n", r"`ensemble.seeds` = 0 must be an integer ≥ 1"),
    (ZIP_WITH.replace('zip_with = "L"', 'zip_with = "mod"'),
     r"`axes\[2\].zip_with` = 'mod' must name an earlier axis; did you mean `mode`\?"),
    (ZIP_WITH.replace("[4.0, 5.0, 6.0]", "[4.0, 5.0]"),
     r"`axes\[2\]` \(dx, 2 values\) is zipped with `L` \(3 values\)"),
    (AXES + "[ensmble]\nseeds = 2\n", r"unknown key `ensmble` in `the study`; did you mean "
                                      r"`ensemble`\?"),
    ("[[axes]]\nparameter = \"instances.model.parameters.mean_speed\"\nvalues = [1.0, 1.0]\n",
     r"repeats a value"),
    (AXES + "[quick]\nvalues = { U = [15.0] }\n", None),
    (AXES + "[plots]\nx = \"gama\"\n", r"`plots.x` = 'gama' is not an axis name; did you mean "
                                         r"`gamma`\?"),
])
def test_bad_study_files_are_errors_naming_the_key_value_and_rule(tmp_path, body, message):
    path = fakes.write_study(tmp_path / "s", body)
    if message is None:   # the quick variant must be a subset of the study
        with pytest.raises(StudyError, match=r"`quick.values.U`: 15.0 is not a value of axis "
                                             r"`U` \[10.0, 20.0, 30.0\]"):
            load_study(path, quick=True)
        return
    with pytest.raises(StudyError, match=message):
        load_study(path)


def test_seeds_option_below_one_is_an_error(tmp_path):
    path = fakes.write_study(tmp_path / "s", AXES)
    with pytest.raises(StudyError, match=r"`--seeds` = 0 must be an integer ≥ 1"):
        load_study(path, seeds=0)
    assert load_study(path, seeds=3).seeds == [1, 2, 3]


def test_unknown_parameter_paths_say_did_you_mean_and_which_axis_set_them(tmp_path):
    body = AXES.replace("parameters.mean_speed", "parameters.mean_sped")
    with pytest.raises(StudyError, match=r"case `p001_U=10_gamma=0_seed=1` \(set by "
                                         r"`axes\[0\].parameter = 'instances.model.parameters."
                                         r"mean_sped'`\): .*mean_sped.*did you mean `mean_speed`"):
        _plan(tmp_path, body)
    body = AXES.replace("instances.model.parameters.mean_speed", "instances.modl.parameters.mean_speed")
    with pytest.raises(StudyError, match=r"has no instance `modl`; did you mean `model`\?"):
        _plan(tmp_path, body)
    body = AXES.replace("instances.model.parameters.mean_speed", "simulaton.stop_time")
    with pytest.raises(StudyError, match=r"`simulaton` is not a table of a scenario; did you "
                                         r"mean `simulation`\?"):
        _plan(tmp_path, body)


def test_a_value_of_the_wrong_type_is_an_error_before_any_case_runs(tmp_path):
    body = AXES.replace("values = [0.0, 90.0]", 'values = [0.0, "ninety"]')
    with pytest.raises(StudyError, match=r"case `p002_U=10_gamma=ninety_seed=1` \(set by "
                                         r"`axes\[1\].*deflection_angle.*got a str"):
        _plan(tmp_path, body)
    assert not (tmp_path / "out").exists()


def test_cli_exit_2_for_a_bad_study_before_anything_is_built(tmp_path, capsys):
    path = fakes.write_study(tmp_path / "s", "[[axes]]\nparameter = \"line.span_length\"\n")
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "ocsim study: error: `axes[0].values` (axis `line.span_length`) must be a non-empty" in err
    assert not (tmp_path / "out").exists()
    assert main(["study", str(path), "--workers", "0"]) == EXIT_BAD_INPUT


def test_a_scheduler_that_does_not_answer_is_an_error_before_any_case_is_written(tmp_path):
    study, plan = _plan(tmp_path, AXES)
    with pytest.raises(StudyError, match=r"`--scheduler` 'tcp://127.0.0.1:9' does not answer "
                                         r"within 5 s"):
        execute(plan, scheduler="tcp://127.0.0.1:9", runner=fakes.RUNNER)
    assert not (tmp_path / "out" / "cases").exists()


def test_baseline_runs_once_with_the_simulation_overrides_only(tmp_path):
    body = AXES + ('[baseline]\nscenario = "base.toml"\nlabel = "no wind"\n'
                   '[set]\n"simulation.stop_time" = 2.0\n"instances.model.parameters.sleep" = 0.1\n'
                   '"postprocess.spans" = [1]\n')
    study, plan = _plan(tmp_path, body)
    base = plan.cases[-1].case
    assert base.id == "baseline" and base.point is None and base.seed is None
    assert base.overrides == {"simulation.stop_time": 2.0, "postprocess.spans": [1]}
    assert study.baseline_label == "no wind"
    assert json.loads(json.dumps(base.overrides)) == base.overrides
    assert sum(pc.case.id == "baseline" for pc in plan.cases) == 1
    assert tomllib.loads(plan.cases[0].text)["simulation"]["stop_time"] == 2.0
    assert SCENARIO_FILE == "scenario.toml"


def test_set_from_the_command_line_reaches_every_case_and_its_digest(tmp_path):
    """`ocsim study --set KEY=VALUE`: added to the study's [set] (winning over it and over
    [quick] set), in every case's scenario and digest; an axis's parameter is refused."""
    body = AXES + '[set]\n"instances.model.parameters.sleep" = 0.5\n'
    path = fakes.write_study(tmp_path / "s", body)
    plain = plan_study(load_study(path), tmp_path / "out", describe=fakes.describe)
    study = load_study(path, overrides={"instances.model.parameters.sleep": 0.25})
    assert study.set["instances.model.parameters.sleep"] == 0.25
    plan = plan_study(study, tmp_path / "out2", describe=fakes.describe)
    for pc, pc0 in zip(plan.cases, plain.cases):
        assert tomllib.loads(pc.text)["instances"]["model"]["parameters"]["sleep"] == 0.25
        assert pc.digest != pc0.digest
    with pytest.raises(StudyError, match=r"`--set instances.model.parameters.mean_speed=…`: "
                                         r"instances.model.parameters.mean_speed is the "
                                         r"parameter of axis `U`"):
        load_study(path, overrides={"instances.model.parameters.mean_speed": 5.0})


def test_cli_study_set_is_parsed_as_run_set_is(tmp_path, monkeypatch):
    from ocsim import api

    seen = {}

    def fake_study(path, out, **kw):
        seen.update(kw)
        raise SystemExit(0)

    monkeypatch.setattr(api, "study", fake_study)
    with pytest.raises(SystemExit):
        main(["study", "x.toml", "--set", "instances.catenary.parameters.contact_aero_table="
              "contact_wire_seed2018", "--set", "simulation.stop_time=2.5"])
    assert seen["set"] == {"instances.catenary.parameters.contact_aero_table":
                           "contact_wire_seed2018", "simulation.stop_time": 2.5}
