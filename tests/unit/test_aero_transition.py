"""`ocsim aero --turbulence kOmegaSSTLM`: k-ω SST with Langtry and Menter's γ-Re_θt transition
model (OpenFOAM v1912). The inflow Re_θt from the published correlation, the two fields and
their schemes in the case, the k-ω SST case unchanged, and (with OpenFOAM) a short run that
the solver accepts."""
import argparse
import shutil
from dataclasses import replace

import pytest

from ocsim.aero import foam
from ocsim.aero.command import _specs, add_parser


def test_transition_onset_re_theta_is_the_correlation_and_joins_at_1_3_percent():
    # Langtry & Menter 2009, eq. 33, λ_θ = 0: 1173.51 − 589.428 Tu + 0.2196/Tu² (Tu ≤ 1.3 %)
    assert foam.transition_onset_re_theta(0.01) == pytest.approx(1173.51 - 589.428 + 0.2196)
    assert foam.transition_onset_re_theta(0.05) == pytest.approx(331.5 * 4.4342 ** -0.671)
    # the two branches of the published fit meet at Tu = 1.3 % to 0.1 %
    below = 1173.51 - 589.428 * 1.3 + 0.2196 / 1.69
    above = 331.5 * (1.3 - 0.5658) ** -0.671
    assert foam.transition_onset_re_theta(0.013) == pytest.approx(below)
    assert above == pytest.approx(below, rel=2e-3)
    # decreasing in the intensity: a more turbulent stream transitions earlier
    values = [foam.transition_onset_re_theta(i / 1000) for i in range(1, 80)]
    assert all(a > b for a, b in zip(values, values[1:]))


def _flow(turbulence):
    return foam.FlowSpec(reynolds=1.8e4, turbulence=turbulence, intensity=0.01)


def test_case_files_carry_the_transition_fields_and_leave_sst_as_it_was():
    sst = foam.case_files(_flow("kOmegaSST"), 0.1)
    lm = foam.case_files(_flow("kOmegaSSTLM"), 0.1)
    assert set(lm) - set(sst) == {"0/ReThetat", "0/gammaInt"}
    assert "RASModel        kOmegaSSTLM;" in lm["constant/turbulenceProperties"]
    assert "uniform 584.302;" in lm["0/ReThetat"] and "uniform 1;" in lm["0/gammaInt"]
    for name in ("ReThetat", "gammaInt"):
        assert f"div(phi,{name}) Gauss limitedLinear 1;" in lm["system/fvSchemes"]
        assert "zeroGradient" in lm[f"0/{name}"].split("wall")[1].split("}")[0]
    assert '"(U|k|omega|ReThetat|gammaInt)"' in lm["system/fvSolution"]
    # the k-ω SST case is the plain one (its recorded cases keep their files)
    assert sst["system/fvSolution"] == foam.fv_solution(1)
    assert "ReThetat" not in sst["system/fvSchemes"] + sst["system/fvSolution"]
    for path in set(sst) - {"constant/turbulenceProperties", "system/fvSchemes",
                            "system/fvSolution"}:
        assert lm[path] == sst[path], path


def test_cli_takes_the_model_into_the_case_identity():
    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    base = ["aero", "--profile", "contact_ac120", "--angles", "0", "--speeds", "20"]
    (sst,) = _specs(p.parse_args(base))[1]
    (lm,) = _specs(p.parse_args(base + ["--turbulence", "kOmegaSSTLM"]))[1]
    assert lm.flow.turbulence == "kOmegaSSTLM" and sst.flow.turbulence == "kOmegaSST"
    assert lm.digest() != sst.digest() and lm.id == sst.id


@pytest.mark.skipif(shutil.which("pimpleFoam") is None, reason="OpenFOAM not installed")
def test_pimplefoam_runs_the_transition_model(tmp_path):
    """A short run of the CI cylinder mesh at Re = 1e4 with kOmegaSSTLM: OpenFOAM reads the
    dictionaries and fields, steps, and writes ReThetat and gammaInt at its write times."""
    pytest.importorskip("gmsh")
    from ocsim.aero.case import run_case
    from ocsim.aero.validation import validation_spec

    ci = validation_spec("cylinder-re100-ci")
    flow = replace(ci.flow, reynolds=1e4, turbulence="kOmegaSSTLM", end_time=0.4,
                   write_interval=0.2, spin=0.0, spin_time=0.0)
    spec = replace(ci, flow=flow, discard=0.1, min_periods=2)
    rec = run_case(spec, tmp_path / "lm")
    log = (tmp_path / "lm" / "log.pimpleFoam").read_text()
    assert "FOAM FATAL" not in log and "kOmegaSSTLM" in log, rec.get("message")
    assert rec["status"] in ("ok", "not settled"), rec["message"]
    assert (tmp_path / "lm" / "0.4" / "ReThetat").is_file()
    assert (tmp_path / "lm" / "0.4" / "gammaInt").is_file()
    assert rec["steps"] > 20 if "steps" in rec else True
