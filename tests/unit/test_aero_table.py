"""Tables of `ocsim aero` (orchestrator/aero/table.py): only settled cases, the provenance and
Den Hartog lines in the header, and the CSV read back by the catenary's own table reader."""
import math

import numpy as np
import pytest

from ocsim_catenary import ParameterError, aero_tables, aerodynamics
from ocsim.aero.table import (den_hartog, galloping_angles, read_table, table_rows,
                                     write_cd_speed, write_table)


def _rec(alpha, cd, cl, status="ok", msg=""):
    av = {"cd": cd, "cl": cl, "cm": -0.01 * alpha, "se_cd": 0.001, "se_cl": 0.002,
          "se_cm": 0.0005, "strouhal": 0.2, "periods": 14}
    return {"id": f"a{alpha:+06.1f}_u20", "inputs": {"alpha_deg": alpha}, "status": status,
            "message": msg, "average": av if status == "ok" else None}


RECORDS = [_rec(10.0, 1.2, 0.3), _rec(-10.0, 1.1, -0.2), _rec(0.0, 1.15, 0.05),
           _rec(20.0, 0, 0, "not settled", "8 whole lift periods, 10 needed"),
           _rec(30.0, 0, 0, "diverged", "pimpleFoam exit 1")]


def test_rows_only_from_settled_cases_in_alpha_order():
    rows, skipped = table_rows(RECORDS)
    assert [r[0] for r in rows] == [-10.0, 0.0, 10.0]
    assert [s[1] for s in skipped] == ["not settled", "diverged"]


def test_table_round_trip_through_the_catenary_reader(tmp_path):
    ends = [_rec(-90.0, 1.0, 0.0), _rec(90.0, 1.0, 0.0)]       # the catenary needs ±90°
    rows, skipped = table_rows(RECORDS + ends)
    path = tmp_path / "contact_test_u20.csv"
    write_table(path, rows, ["Profile: test", "Command: ocsim aero --angles -10:10:10",
                             "Flow: 20 m/s, Re = U D / nu = 17200"], skipped)
    text = path.read_text()
    assert "# NOT IN THE TABLE: case a+020.0_u20 not settled (8 whole lift periods" in text
    assert "# NOT IN THE TABLE: case a+030.0_u20 diverged" in text
    # the catenary's own reader: its columns, and the speed its header states
    t = aero_tables.read_table_file(path)
    assert (t.reference_speed, t.reference_from) == (20.0, "header")
    table = aerodynamics.AeroTable("contact_test", t.alpha_deg, t.cd, t.cl)
    cd, cl = table.coefficients(np.array([-10.0, 0.0, 5.0, 10.0]), np.full(4, 20.0))
    np.testing.assert_allclose(cd, [1.1, 1.15, 1.175, 1.2])
    np.testing.assert_allclose(cl, [-0.2, 0.05, 0.175, 0.3])
    back = read_table(path)
    np.testing.assert_allclose(back["cm"], [0.9, 0.1, 0.0, -0.1, -0.9])
    assert any(h.startswith("Den Hartog H") for h in back["header"])
    # a table of -10…10° only is refused by the catenary, naming the rule
    short = tmp_path / "short_u20.csv"
    write_table(short, table_rows(RECORDS)[0], ["Profile: test"])
    with pytest.raises(ParameterError, match=r"short_u20.csv: line \d+, column `alpha_deg`: the "
                                             r"first row is at -10 deg \(rule: the table spans "
                                             r"\[-90, 90\] deg exactly"):
        aero_tables.read_table_file(short)


def test_cd_speed_file_reads_as_the_shipped_one(tmp_path):
    write_cd_speed(tmp_path / "x_cd_speed.csv", [20, 5, 10], [1.13, 1.67, 1.27], ["test"])
    speed, cd, _ = aero_tables.read_speed_file(tmp_path / "x_cd_speed.csv")
    np.testing.assert_allclose(np.c_[speed, cd], [[5, 1.67], [10, 1.27], [20, 1.13]])


def test_den_hartog_factor_and_galloping_angles():
    a = np.arange(-30.0, 31.0, 5.0)
    r = np.radians(a)
    cd = np.full(a.size, 1.0)
    cl = -2.0 * np.sin(r) * (np.abs(a) <= 10) + 0.0   # steep negative lift slope near 0
    h = den_hartog(a, cd, cl)
    # analytic at 0: C_D + dC_L/dα = 1 − 2 cos 0 = −1 (central difference over ±5°)
    assert h[a == 0][0] == pytest.approx(1.0 - 2.0 * math.sin(math.radians(5)) / math.radians(5), rel=1e-9)
    neg = galloping_angles(a, h)
    assert 0.0 in neg and -30.0 not in neg and 30.0 not in neg
    # a round wire (C_L ≡ 0) has H = C_D > 0 everywhere
    assert galloping_angles(a, den_hartog(a, cd, 0 * a)) == []


def test_write_table_names_the_negative_angles_in_the_header(tmp_path):
    rows = [[a, 1.0, -3.0 * math.radians(a), 0, 0, 0, 0, 0.2, 10] for a in (-5.0, 0.0, 5.0)]
    info = write_table(tmp_path / "t.csv", rows, ["test"])
    assert info["galloping"] == [-5.0, 0.0, 5.0]
    assert "# H < 0 (galloping across the wind possible) at: -5 deg, 0 deg, 5 deg" in \
        (tmp_path / "t.csv").read_text()
    with pytest.raises(ValueError, match="no settled case"):
        write_table(tmp_path / "e.csv", [], ["test"])


def test_provenance_lists_the_issue_items_and_warns_for_a_one_sided_section():
    from ocsim.aero.profiles import make_profile
    from ocsim.aero.report import provenance
    from ocsim.aero.validation import validation_spec

    spec = validation_spec("signs")
    versions = {"openfoam": "v1912", "gmsh": "4.15.2"}
    lines = provenance(make_profile("contact_ac120"), spec, [], "ocsim aero --angles 0", versions)
    text = "\n".join(lines)
    for item in ("Profile: EN 50149 AC-120", "Command: ocsim aero --angles 0", "OpenFOAM v1912",
                 "gmsh 4.15.2", "first-cell y+", "blockage", "Courant", "periods",
                 "Re = U D / nu", "Convergence check"):
        assert item in text
    assert "WARNING" not in text
    iced = provenance(make_profile("contact_ac120_iced"), spec, [], "x", versions)
    assert iced[-1].startswith("WARNING: this section is not symmetric about its vertical plane")


def test_plot_of_one_angle_says_why_there_is_no_den_hartog_curve(tmp_path, monkeypatch):
    """A one-angle table (a mesh-study case) is drawn with a note instead of an empty H axis;
    several angles draw H. Checked on the figure's texts before it is written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.figure
    import numpy as np

    from ocsim.aero.table import plot_table

    texts = []
    orig = matplotlib.figure.Figure.savefig

    def spy(fig, path, **kw):
        texts.append([t.get_text() for ax in fig.axes for t in ax.texts])
        return orig(fig, path, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    one = {k: np.array([v]) for k, v in (("alpha_deg", 0.0), ("cd", 1.39), ("cl", -0.02),
                                         ("cm", -0.006), ("se_cd", 1e-4), ("se_cl", 2e-4),
                                         ("se_cm", 1e-6))}
    plot_table(tmp_path / "one.png", one, "one angle")
    many = {k: np.array([v, v, v]) for k, v in ((k, one[k][0]) for k in one)}
    many["alpha_deg"] = np.array([-5.0, 0.0, 5.0])
    plot_table(tmp_path / "many.png", many, "three angles")
    assert texts == [["H = $C_D$ + d$C_L$/dα needs two angles or more"], []]
    assert (tmp_path / "one.png").stat().st_size > 0 and (tmp_path / "many.png").stat().st_size > 0


def test_a_round_section_computed_at_zero_is_written_over_the_whole_range():
    """A circle's coefficients do not depend on the angle: its 0° case becomes the table the
    catenary needs (−90…+90°), C_L and C_M zero by symmetry, the computed ones named; a round
    section computed at several angles, and any other section, are written as computed."""
    from ocsim.aero.profiles import make_profile
    from ocsim.aero.report import _round_rows

    round_ = make_profile("messenger_round")
    rows, _ = table_rows([_rec(0.0, 1.45, -0.007)])
    out, note = _round_rows(round_, rows)
    assert [r[:4] for r in out] == [[a, 1.45, 0.0, 0.0] for a in (-90.0, 0.0, 90.0)]
    assert note and "C_L -0.007 +- 0.002" in note[0]
    several, _ = table_rows([_rec(0.0, 1.45, 0.0), _rec(10.0, 1.44, 0.01)])
    assert _round_rows(round_, several) == (several, [])
    assert _round_rows(make_profile("contact_ac120"), rows) == (rows, [])
