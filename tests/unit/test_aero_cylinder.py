"""The CFD validated before it is believed: the circular cylinder at Re = 100, laminar
(orchestrator/aero/validation.py; the figure and the measured numbers in
docs/journal/2026-12-24-aero-cfd-groundwork.md). Literature: time-mean C_D 1.33–1.35, St
0.164–0.166. The CI preset (``cylinder-re100-ci``, ≈ 4.4 k cells) is allowed 3 % from the band's
middle in C_D and 4 % in St (it measured 1.325 and 0.161: its coarse wake; the 8.8 k-cell preset
``cylinder-re100`` measured 1.336 and 0.165, inside both bands: the journal);
the test also pins the resume (a second run is skipped) and the case record."""
import shutil

import pytest

pytestmark = pytest.mark.skipif(shutil.which("pimpleFoam") is None,
                                reason="OpenFOAM not installed")


def test_cylinder_re100_drag_and_strouhal(tmp_path):
    pytest.importorskip("gmsh")
    from ocsim.aero.case import read_record, run_case
    from ocsim.aero.validation import run_validation, validation_spec

    rec = run_validation("cylinder-re100-ci", tmp_path)
    assert rec["status"] == "ok", rec["message"]
    av = rec["average"]
    assert av["cd"] == pytest.approx(1.34, rel=0.03)
    assert av["strouhal"] == pytest.approx(0.165, rel=0.04)
    assert abs(av["cl"]) < 0.02 and av["periods"] >= 10
    assert 0.2 < av["cl_rms"] < 0.3            # lift amplitude ≈ 0.33 (rms ≈ 0.23)
    assert (tmp_path / "cylinder-re100-ci.png").is_file()
    spec = validation_spec("cylinder-re100-ci")
    case_dir = tmp_path / "cases" / spec.id
    assert read_record(case_dir)["status"] == "ok"
    again = run_case(spec, case_dir)            # resumable: a settled case is not re-run
    assert again["skipped"] and again["average"] == rec["average"]
