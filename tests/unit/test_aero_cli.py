"""`ocsim aero` without running a CFD case: its help (cost, units), its input errors, what it
says when OpenFOAM or gmsh is missing, the case records it writes then, and that the rest of
ocsim imports without gmsh."""
import json
import os
import subprocess
import sys

import pytest

from ocsim import cli
from ocsim.aero import case as case_mod
from ocsim.aero import foam
from ocsim.aero.command import parse_angles
from ocsim.aero.validation import validation_spec


def test_help_states_the_cost_and_units(capsys):
    with pytest.raises(SystemExit):
        cli.main(["aero", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "Cost (CPU time measured" in out and "core-min per (angle, speed)" in out
    for unit in ("[deg]", "[m/s]", "[D/U]", "[m²/s]", "[D]"):
        assert unit in out


def test_angles_ranges_and_errors():
    assert parse_angles(["-10:10:5", "40", "0"]) == [-10.0, -5.0, 0.0, 5.0, 10.0, 40.0]
    with pytest.raises(ValueError, match=r"`--angles` value 100 deg must be in \[-90, 90\]"):
        parse_angles(["100"])
    with pytest.raises(ValueError, match="START:STOP:STEP"):
        parse_angles(["0:10"])


@pytest.mark.parametrize("argv, message", [
    (["--angles", "95"], "must be in [-90, 90]"),
    (["--bl-thickness", "0.03"], "`bl_thickness` = 0.03 D is too thick for contact_ac120"),
    (["--discard", "90", "--end-time", "80"], "`--discard` = 90 D/U must be below"),
    (["--profile", "contact_ac120_worn", "--wear-fraction", "0.7"], "`wear_fraction` = 0.7"),
])
def test_bad_input_exits_2_naming_the_value(argv, message, capsys):
    assert cli.main(["aero", *argv]) == 2
    assert message in capsys.readouterr().err


def test_missing_openfoam_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setattr(foam.shutil, "which", lambda *a, **k: None)
    assert cli.main(["aero", "--angles", "0"]) == 2
    err = capsys.readouterr().err
    assert "pimpleFoam is not on PATH" in err
    assert "apt-get install openfoam" in err and "pip install gmsh" in err


def test_case_record_says_openfoam_missing(monkeypatch, tmp_path):
    def missing():
        raise foam.FoamMissing("pimpleFoam is not on PATH. " + foam.INSTALL_HINT)

    monkeypatch.setattr(foam, "require_tools", missing)
    spec = validation_spec("cylinder-re100-ci")
    rec = case_mod.run_case(spec, tmp_path / spec.id)
    assert rec["status"] == "OpenFOAM missing" and "apt-get install openfoam" in rec["message"]
    assert json.loads((tmp_path / spec.id / "case.json").read_text())["status"] == "OpenFOAM missing"


def test_a_folder_of_other_inputs_is_refused(tmp_path):
    spec = validation_spec("cylinder-re100-ci")
    d = tmp_path / spec.id
    d.mkdir()
    (d / "case.json").write_text(json.dumps({"digest": "0123", "status": "ok"}))
    with pytest.raises(case_mod.CaseConflict, match="holds a case of other inputs"):
        case_mod.run_case(spec, d)


def test_digest_ignores_the_end_time_so_a_case_can_be_extended():
    import dataclasses

    spec = validation_spec("cylinder-re100-ci")
    longer = dataclasses.replace(spec, flow=dataclasses.replace(spec.flow, end_time=500.0))
    other = dataclasses.replace(spec, alpha_deg=5.0)
    assert longer.digest() == spec.digest() != other.digest()
    assert spec.id == "a+000.0_re100" and other.id == "a+005.0_re100"


def test_ocsim_imports_and_parses_without_gmsh():
    code = ("import sys; sys.modules['gmsh'] = None\n"      # import gmsh now fails
            "import ocsim.cli as c; c.make_parser()\n"
            "import ocsim.aero.table, ocsim.aero.coeffs, ocsim.aero.case\n"
            "from ocsim.aero.foam import require_tools, FoamMissing\n"
            "try:\n    require_tools()\nexcept FoamMissing as e:\n    print('MISSING', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=os.environ, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "MISSING the Python package gmsh is not installed" in out.stdout


def test_serial_run_prints_a_line_per_case_and_records_each(monkeypatch, tmp_path, capsys):
    import dataclasses

    from ocsim.aero.command import run_all

    def missing():
        raise foam.FoamMissing("pimpleFoam is not on PATH. " + foam.INSTALL_HINT)

    monkeypatch.setattr(foam, "require_tools", missing)
    base = validation_spec("signs")
    specs = [dataclasses.replace(base, alpha_deg=a) for a in (-10.0, 0.0, 10.0)]
    _, recs = run_all(specs, tmp_path, workers=1)
    assert [r["id"] for r in recs] == ["a-010.0_re100", "a+000.0_re100", "a+010.0_re100"]
    assert {r["status"] for r in recs} == {"OpenFOAM missing"}
    err = capsys.readouterr().err
    for k in (1, 2, 3):
        assert f"[{k}/3] case " in err
    assert "OpenFOAM missing" in err and "ETA" in err
    assert all((tmp_path / "cases" / r["id"] / "case.json").is_file() for r in recs)


def test_the_solver_runs_without_dasks_trim_threshold(monkeypatch):
    """A case of `ocsim aero --workers N` runs in a Dask worker, which Dask's nanny starts with
    MALLOC_TRIM_THRESHOLD_ = 65536 (pimpleFoam 1.8× slower under it): the solver's environment
    goes without it and keeps everything else."""
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    monkeypatch.setenv("WM_PROJECT_DIR", "/opt/some-openfoam")
    monkeypatch.setenv("OCSIM_TEST_MARK", "kept")
    monkeypatch.setattr(foam.shutil, "which", lambda name, path=None: f"/usr/bin/{name}")
    env = foam.foam_env()
    assert "MALLOC_TRIM_THRESHOLD_" not in env
    assert env["WM_PROJECT_DIR"] == "/opt/some-openfoam" and env["OCSIM_TEST_MARK"] == "kept"
