"""The ocsim command line: exit codes and messages for bad input, and a real build."""
import json
import zipfile

import pytest

from ocsim.cli import EXIT_BAD_INPUT, main


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == EXIT_BAD_INPUT
    assert "build" in capsys.readouterr().out


@pytest.mark.parametrize("argv,text", [
    (["build", "--spans", "0"], "`--spans` must be an integer >= 1 (an FMU has at least one "
                                "of each), got 0"),
    (["wind-check", "--segments", "1"], "`--segments` must be >= 2, got 1"),
])
def test_bad_input_exits_2_with_a_message(capsys, argv, text):
    assert main(argv) == EXIT_BAD_INPUT
    assert text in capsys.readouterr().err


@pytest.mark.parametrize("option,value,text", [
    ("--spans", "201", "`--spans` = 201 is outside the allowed range [1, 200]: choice: 200 "
                       "spans (10-12 km)"),
    ("--wind-points-per-span", "51", "`--wind-points-per-span` = 51 is outside the allowed "
                                     "range [1, 50]: choice: the seed uses 5"),
    ("--droppers-per-span", "31", "`--droppers-per-span` = 31 is outside the allowed range "
                                  "[1, 30]: choice: seed 5"),
    ("--pantographs", "9", "`--pantographs` = 9 is outside the allowed range [0, 8]: choice: "
                           "trains run with 1-2 raised pantographs"),
    ("--pantographs", "-1", "`--pantographs` must be an integer >= 1 (an FMU has at least one "
                            "of each), got -1"),
])
def test_build_counts_outside_their_range_exit_2_before_any_build_work(
        capsys, monkeypatch, tmp_path, option, value, text):
    """The option, the value and the rule, exit 2, and nothing built (the build is not
    called, the output folder not made)."""
    from ocsim.line import build

    def no_build(*args, **kwargs):
        raise AssertionError("build_fmu was called")

    monkeypatch.setattr(build, "build_fmu", no_build)
    out = tmp_path / "out"
    assert main(["build", "--out", str(out), option, value]) == EXIT_BAD_INPUT
    assert text in capsys.readouterr().err
    assert not out.exists()


def test_the_largest_counts_in_range_pass_the_check():
    """The bounds themselves are allowed (closed ranges), so the check is not stricter than
    the table the models use."""
    from ocsim.line.build import check_counts

    counts = {"spans": 200, "wind_points_per_span": 50, "droppers_per_span": 30,
              "pantographs": 8}
    assert check_counts(counts) == counts


def test_unknown_choice_is_rejected_by_argparse(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["build", "--only", "catenery"])
    assert exc.value.code == 2
    assert "invalid choice: 'catenery'" in capsys.readouterr().err


def test_build_wind_with_counts_records_them(tmp_path, capsys):
    assert main(["build", "--only", "wind", "--out", str(tmp_path), "--spans", "3",
                 "--wind-points-per-span", "2"]) == 0
    assert "validates with zero problems" in capsys.readouterr().out
    with zipfile.ZipFile(tmp_path / "WindField.fmu") as z:
        options = json.loads(z.read("resources/wind_build.json"))
        xml = z.read("modelDescription.xml").decode()
    assert options["counts"] == {"spans": 3, "wind_points_per_span": 2}
    assert 'name="wind_vx[14]"' in xml and 'name="wind_vx[15]"' not in xml   # N = 2(3*2+1)


def test_statics_prints_dropper_lengths_and_the_height_error(capsys):
    assert main(["statics", "seed-2018"]) == 0
    out = capsys.readouterr().out
    assert "within" in out and "of the design (rule: 1 mm)" in out
    # the central span of the seed catenary has its 5 droppers at 255..295 m
    assert out.count("\n    ") >= 5 and "275.000" in out


def test_statics_unknown_set_exits_2_with_did_you_mean(capsys):
    assert main(["statics", "seed-2019"]) == EXIT_BAD_INPUT
    assert "did you mean `seed-2018`" in capsys.readouterr().err


def test_model_side_commands_do_not_import_a_model_package_into_the_master():
    """`ocsim statics` runs the catenary model in a subprocess: the process that may host FMUs
    (which ship packages of the same names, FMI-NOTES 1) never imports the source tree's."""
    import subprocess
    import sys

    code = ("import sys; from ocsim.cli import main; rc = main(['statics', 'seed-2018']); "
            "print('MODELS', sorted(m for m in ('ocsim_catenary', 'ocsim_wind', "
            "'ocsim_pantograph') if m in sys.modules)); sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "static contact-wire height at every dropper" in proc.stdout
    assert proc.stdout.strip().splitlines()[-1] == "MODELS []"


def test_model_call_reports_the_models_parameter_error_and_refuses_other_modules():
    from ocsim.cosim.errors import OrchestratorError
    from ocsim.line.model_call import ModelInputError, call_model

    with pytest.raises(ModelInputError, match=r"`param_set` must be one of .*did you mean"):
        call_model("ocsim_catenary.reports:statics_reports", names=["seed-2019"])
    with pytest.raises(OrchestratorError, match=r"must be `package.module:function` in one of"):
        call_model("os:getcwd")
    assert call_model("ocsim_wind.parameters:WindParams", seed=4)["seed"] == 4


def test_modes_prints_the_bands_the_picked_modes_and_the_crossing(monkeypatch, capsys):
    """`ocsim modes [--modes]` formats what `modes_table` returns (a model call): here two
    synthetic rows, one of them with crossing lateral families."""
    import numpy as np
    from ocsim_catenary.modal import Modes, family_summary

    def row(case, freq, cw_share, part, seed):
        n = len(freq)
        shares = np.tile([0.0, 1.0, 0.0], (n, 1))
        ws = np.zeros((n, 2, 3))
        ws[:, 0, 1] = cw_share
        ws[:, 1, 1] = 1.0 - np.asarray(cw_share)
        p = np.zeros((n, 3))
        p[:, 1] = part
        rep = family_summary(Modes(np.asarray(freq, float), shares, ws, p))
        rep["midspan_x"] = 225.0
        lat = rep["lateral"]["frequency"]
        return {"table": "4", "case": case, "lateral": lat, "vertical": float("nan"),
                "seed_lateral": seed, "seed_vertical": 1.3, "lateral_diff": lat / seed - 1,
                "vertical_diff": float("nan"), "report": rep}

    rows = [row("r_t=1", [1.43, 1.64], [0.1, 0.9], [0.1, 0.7], 1.67),
            row("r_t=0.8", [1.50, 1.52], [0.45, 0.55], [0.4, 0.39], 1.39)]
    import ocsim.line.model_call as model_call
    monkeypatch.setattr(model_call, "call_model", lambda target, **kw: rows)
    assert main(["modes", "--modes"]) == 0
    out = capsys.readouterr().out
    assert "1.640  1.67   -1.8%" in out and "1.640-1.640/1" in out
    assert "1.500  1.39   +7.9% messenger" in out and "CROSSING, table 4 r_t=0.8" in out
    assert "lateral_messenger (family participation lateral 0.400" in out
    assert "p_lat  0.700" in out
