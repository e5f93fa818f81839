"""`ocsim run`, `report`, `export-csv`, `validate`: exit codes, messages, and a tiny coupled run.

The tiny run is the shipped EN 50318 300 km/h scenario on a 2-span build for 0.3 s (overrides
with --set), its FMUs built into a temporary folder."""
import csv
import json
import shutil
import tomllib
from pathlib import Path

import pytest

from ocsim.cli import EXIT_BAD_INPUT, EXIT_FAILED, main

REPO = Path(__file__).resolve().parents[2]
EN300 = REPO / "scenarios" / "en50318_2002_300.toml"


@pytest.fixture(scope="module")
def fmu_root(tmp_path_factory):
    return tmp_path_factory.mktemp("cli_fmus")


def tiny(fmu_root, **extra):
    """--set options: 2 spans, 1 m elements, 0.3 s, FMUs in `fmu_root`."""
    values = {"fmus.catenary.path": json.dumps(str(fmu_root / "Catenary.fmu")),
              "fmus.pantograph.path": json.dumps(str(fmu_root / "Pantograph.fmu")),
              "fmus.catenary.counts.spans": "2", "simulation.stop_time": "0.3",
              "instances.catenary.parameters.element_length": "1.0", "postprocess.spans": "[1]",
              **extra}
    return [a for k, v in values.items() for a in ("--set", f"{k}={v}")]


def test_every_new_command_has_help(capsys):
    for cmd in (["run"], ["report"], ["export-csv"], ["validate"]):
        with pytest.raises(SystemExit) as exc:
            main(cmd + ["--help"])
        assert exc.value.code == 0
        assert "usage: ocsim " + cmd[0] in capsys.readouterr().out


@pytest.mark.parametrize("text,message", [
    ('title = "x"\n[simulation]\nstop_time = 1.0\nstep_sise = 0.001\n',
     "unknown key `step_sise` in [simulation]; did you mean `step_size`"),
    ("[simulation\n", "is not valid TOML"),
])
def test_bad_scenario_exits_2_with_the_message(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("ocsim run: error: ") and message in err


def test_misspelt_parameter_exits_2_with_did_you_mean(fmu_root, tmp_path, capsys):
    argv = ["run", str(EN300), "--out", str(tmp_path), "--quiet",
            *tiny(fmu_root, **{"instances.catenary.parameters.contact_tensoin": "20000.0"})]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "contact_tensoin" in err and "did you mean `contact_tension`" in err


def test_missing_scenario_and_bad_set_exit_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "none.toml")]) == EXIT_BAD_INPUT
    assert "cannot read scenario" in capsys.readouterr().err
    assert main(["run", str(EN300), "--set", "simulation.step_size"]) == EXIT_BAD_INPUT
    assert "must be KEY=VALUE" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "no manifest.json" in capsys.readouterr().err


def test_failed_simulation_exits_1_naming_the_variable(fmu_root, tmp_path, capsys):
    """The catenary's nonlinear solve may take one iteration to reach 1e-14 m: its first step
    cannot converge; the run stops with the FMU's message, and the manifest says failed. (A
    pantograph that leaves the line, the failure used before, is now refused at load.)"""
    argv = ["run", str(EN300), "--out", str(tmp_path), "--quiet",
            *tiny(fmu_root, **{"instances.catenary.parameters.solver": '"nonlinear"',
                               "instances.catenary.parameters.newton_max_iterations": "1",
                               "instances.catenary.parameters.newton_tolerance": "1e-14"})]
    assert main(argv) == EXIT_FAILED
    err = capsys.readouterr().err
    # (the first lines may be the FMU builds of the session fixture)
    line = next(ln for ln in err.splitlines() if ln.startswith("ocsim run:"))
    assert line.startswith("ocsim run: Simulation failed: instance `catenary`")
    # the catenary's own message reaches the catenary's error (not another instance's log)
    assert "ConvergenceError" in line and "fmi2DoStep failed" in line
    assert json.loads((tmp_path / "manifest.json").read_text())["status"] == "failed"


def test_only_the_typed_refusal_exits_2_not_a_message_that_reads_like_one(
        fmu_root, tmp_path, capsys, monkeypatch):
    """A failure whose message merely contains "ParameterError: " exits 1; a ParameterRefused
    exits 2 in initialisation and 1 during the run (results were simulated). A real FMU's
    refusal: test_run_reliability.py, test_a_parameter_the_fmu_refuses_is_one_message_and_exit_2
    (exit 2 through ParameterRefused)."""
    import ocsim.line.run as line_run
    from ocsim.cosim.errors import ParameterRefused, SimulationError

    line = ("[ERROR] logStatusError: initialisation (exit_initialization_mode) failed at t = 0 "
            "s: ModelError: not a ParameterError: only its text says so")
    cases = [(SimulationError, None, EXIT_FAILED), (ParameterRefused, None, EXIT_BAD_INPUT),
             (ParameterRefused, 0.1, EXIT_FAILED)]
    for k, (error, time, code) in enumerate(cases):
        def fail(*args, error=error, time=time, **kwargs):
            raise error("catenary", "fmi2ExitInitializationMode", 3, time, [line], logged=True)

        monkeypatch.setattr(line_run, "run_scenario", fail)
        argv = ["run", str(EN300), "--out", str(tmp_path / str(k)), "--quiet", *tiny(fmu_root)]
        assert main(argv) == code, (error, time)
        assert "ParameterError: only its text says so" in capsys.readouterr().err


def test_a_pantograph_off_the_line_is_refused_before_the_run(fmu_root, tmp_path, capsys):
    """The pantograph starts beyond the end of the 2-span line (120 m): exit 2 at load, no run."""
    argv = ["run", str(EN300), "--out", str(tmp_path / "run"), "--quiet",
            *tiny(fmu_root, **{"instances.pantograph1.parameters.x0": "500.0"})]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "`pantograph1` is off the line of `catenary` at the start" in err
    assert "the line is [0, 120] m (2 spans of 60 m)" in err
    assert not (tmp_path / "run" / "manifest.json").exists()


def test_tiny_run_report_and_csv(fmu_root, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(EN300), "--out", str(out), "--quiet", *tiny(fmu_root)]) == 0
    text = capsys.readouterr().out
    # the summary table, with the EN 50318 300 km/h ranges beside the values
    assert "standard deviation σ" in text and "32 – 40" in text and "quantities inside" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["pantographs"]["pantograph1"]["spans_evaluated"] == [1]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["sim_time_s"] == pytest.approx(0.3)
    # the manifest keeps the scenario text with the --set overrides appended
    assert "# overrides applied by the caller" in manifest["scenario"]
    assert "#   simulation.stop_time = 0.3" in manifest["scenario"]

    assert main(["report", str(out)]) == 0
    assert "plots written" in capsys.readouterr().out
    assert (out / "plots" / "contact_force_pantograph1.png").stat().st_size > 10_000

    assert main(["export-csv", str(out), "--signals", "pantograph1.contact_force"]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    n_samples = round(0.3 / manifest["output_interval"]) + 1          # t = 0 … 0.3 s
    assert rows[0] == ["time", "pantograph1.contact_force"] and len(rows) == 1 + n_samples
    assert float(rows[1][1]) == pytest.approx(120.0)     # static contact at t0
    assert main(["export-csv", str(out), "--signals", "pantograph1.contact_forse"]) == EXIT_BAD_INPUT


def test_en50318_scenarios_carry_the_reference_parameter_set():
    """The scenarios choose `param_set = "en50318-2002"` and set only what differs from it:
    the solver path (and its guarded predictor), the discretisation and the wind switch; the
    [line] geometry they share with other FMUs repeats the set's values."""
    from ocsim_catenary import get_parameter_set

    ref = get_parameter_set("en50318-2002")
    for speed in (250, 300):
        doc = tomllib.loads((REPO / "scenarios" / f"en50318_2002_{speed}.toml").read_text())
        params = doc["instances"]["catenary"]["parameters"]
        assert params == {"param_set": "en50318-2002", "solver": "fast", "element_length": 0.25,
                          "time_step": 0.0005, "pseudo_force": "predictor",
                          "wind_enabled": False}
        for name, value in doc["line"].items():
            assert value == getattr(ref, name), name
        pan = doc["instances"]["pantograph1"]["parameters"]
        assert pan["model"] == "en50318-2002" and pan["speed"] * 3.6 == pytest.approx(speed)
        # exchange every 1 ms, two internal 0.5 ms steps of each FMU (measured:
        # docs/journal/2026-12-15-exchange-step.md); the stop time is a whole number of exchanges
        assert doc["simulation"]["step_size"] == 0.001 and pan["time_step"] == 0.0005
        steps = doc["simulation"]["stop_time"] / doc["simulation"]["step_size"]
        assert steps == pytest.approx(round(steps), abs=1e-9)
        assert doc["postprocess"] == {"spans": [5, 6], "en50318_speed": speed}
        assert doc["fmus"]["catenary"]["counts"] == {"spans": 10, "droppers_per_span": 9,
                                                     "wind_points_per_span": 5, "pantographs": 1}


def test_validate_prints_ranges_values_and_in_out(monkeypatch, tmp_path, capsys):
    """The table of `ocsim validate en50318` from the runs' statistics (the runs themselves are
    tests/system/test_en50318.py); --strict turns a miss into exit 1."""
    from types import SimpleNamespace

    import ocsim.commands as commands

    stats = {"mean": 117.4, "std": 33.6, "stat_max": 218.2, "stat_min": 16.6, "max": 206.8,
             "min": 56.0, "uplift_max_mm": 61.8, "contact_loss_percent": 0.0,
             "spans_evaluated": [5, 6]}
    calls = []

    def fake_run(path, out, quiet, overrides=None, overwrite=False):
        calls.append(path.name)
        return {"summary": {"pantographs": {"pantograph1": stats}},
                "result": SimpleNamespace(sim_time_s=4.6, wall_time_s=80.0)}

    monkeypatch.setattr(commands, "_run", fake_run)
    assert main(["validate", "en50318", "--speeds", "300", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert calls == ["en50318_2002_300.toml"]
    line = next(x for x in out.splitlines() if x.startswith("real min"))
    assert "30 – 55" in line and "56.00" in line and line.rstrip().endswith("OUT")
    assert "300 km/h: 7 of 8 inside" in out
    assert main(["validate", "en50318", "--speeds", "300", "--out", str(tmp_path),
                 "--strict"]) == EXIT_FAILED
