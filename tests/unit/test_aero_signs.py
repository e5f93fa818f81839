"""The sign conventions from the CFD into the catenary (orchestrator/aero/table.py docstring).

The CFD turns the section by −α and blows along +x: C_D along x, C_L along y (x turned +90°).
Turned back by +α into the catenary's section frame (y' lateral, z up; wind toward +y' at
attack angle α, positive upward), that is drag along (cos α, sin α) and lift along
(−sin α, cos α): the catenary's eq. 15 (``forces_from_coefficients``) with the CFD's C_D, C_L
as they are — no mirror. With OpenFOAM installed, a 3:1 ellipse at α = +10° (a wind blowing
upward at it) gives the lift and moment signs this convention predicts: C_L > 0 (met nose-up),
C_M < 0 about the wire axis t = y' × z (nose-up moment, centre of pressure ahead of mid-chord).
"""
import math
import shutil

import numpy as np
import pytest

from ocsim_catenary.aerodynamics import forces_from_coefficients
from ocsim.aero.mesh import section_in_case
from ocsim.aero.profiles import make_profile


@pytest.mark.parametrize("alpha", [-40.0, -10.0, 0.0, 10.0, 35.0])
def test_cfd_wind_frame_force_is_the_catenary_eq15_force(alpha):
    cd, cl = 1.2, 0.4
    a = math.radians(alpha)
    # CFD force per ½ρU²D, wind frame (x along the wind, y = x turned +90°), back into (y', z)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    fy, fz = rot @ np.array([cd, cl])
    wy, wz = np.array([math.cos(a)]), np.array([math.sin(a)])   # unit relative wind toward +y'
    f = forces_from_coefficients(wy, wz, np.ones(1), np.array([[0.0, 1.0, 0.0]]), np.ones(1),
                                 np.array([cd]), np.array([cl]))
    np.testing.assert_allclose(f[0], [0.0, fy, fz], atol=1e-14)


def test_case_turns_the_section_so_that_positive_alpha_meets_it_nose_up():
    # in the wind frame the upwind (leading, −y') tip of the ellipse is raised at α = +10°
    lead = section_in_case(make_profile("ellipse"), 10.0)[2][0]   # (−0.5, 0) before turning
    assert lead[0] < 0 and lead[1] > 0


@pytest.mark.skipif(shutil.which("pimpleFoam") is None, reason="OpenFOAM not installed")
def test_ellipse_at_plus_10_deg_lift_and_moment_signs(tmp_path):
    pytest.importorskip("gmsh")
    from ocsim.aero.validation import run_validation

    rec = run_validation("signs", tmp_path)
    av = rec["average"]
    assert rec["status"] == "ok", rec["message"]
    assert av["cd"] > 0
    # measured 0.311 and −0.111 (a steady flow at Re = 100): far from 0 against the drift
    # between the halves of the averaging window
    assert av["cl"] > 0.1 and av["cl"] > 100 * abs(av["drift_cl"])
    assert av["cm"] < -0.03
    assert (tmp_path / "signs.png").is_file()


@pytest.mark.skipif(shutil.which("pimpleFoam") is None, reason="OpenFOAM not installed")
def test_minus_10_deg_mirrors_plus_10_on_dask_and_the_table_reads_in_the_catenary(
        tmp_path, monkeypatch, capsys):
    """The ellipse is top/bottom symmetric: at −10° lift and moment change sign, drag stays
    (to the mesh's asymmetry). Run as ``ocsim aero`` runs cases (+10° from the test above's
    preset, −10° on a Dask LocalCluster worker), tabled, and read by the catenary."""
    pytest.importorskip("gmsh")
    import dataclasses

    from ocsim_catenary import aero_tables
    from ocsim.aero import foam
    from ocsim.aero.command import run_all
    from ocsim.aero.report import write_tables
    from ocsim.aero.validation import validation_spec

    plus = validation_spec("signs")
    minus = dataclasses.replace(plus, alpha_deg=-10.0)
    _, recs = run_all([minus, plus], tmp_path, workers=2)
    assert [r["status"] for r in recs] == ["ok", "ok"], [r["message"] for r in recs]
    assert "[2/2] case" in capsys.readouterr().err
    m, p = recs[0]["average"], recs[1]["average"]
    assert m["cl"] == pytest.approx(-p["cl"], rel=0.02)
    assert m["cm"] == pytest.approx(-p["cm"], rel=0.02)
    assert m["cd"] == pytest.approx(p["cd"], rel=0.02)
    paths = write_tables(tmp_path, plus.profile, [minus, plus], recs, "ocsim aero (test)",
                         foam.foam_env())
    csv = [x for x in paths if x.suffix == ".csv"][0]
    assert "Re = U D / nu = 100" in csv.read_text() and "OpenFOAM v1912" in csv.read_text()
    # the catenary's reader refuses a table short of ±90° (aero_tables docstring); with rows at
    # ±90° added by hand it reads the CFD's rows as they are: no mirror on the way in
    with pytest.raises(aero_tables.ParameterError, match=r"the first row is at -10 deg"):
        aero_tables.read_table_file(csv)
    lines = csv.read_text().splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("alpha_deg,"))
    lines[at + 1:at + 1] = ["-90,1,0"]
    lines.append("90,1,0")
    csv.write_text("\n".join(lines) + "\n")
    t = aero_tables.read_table_file(csv)
    np.testing.assert_allclose(np.c_[t.alpha_deg, t.cd, t.cl][1:3],
                               [[-10.0, m["cd"], m["cl"]], [10.0, p["cd"], p["cl"]]], rtol=1e-5)
