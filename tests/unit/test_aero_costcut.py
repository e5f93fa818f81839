"""The cost cuts of `ocsim aero` without running OpenFOAM: the PIMPLE templates of
`--outer-correctors`, the cuts in the case digest and the table's header, the plain case's
digest unchanged (a case recorded before the cuts existed resumes), `--start-from`'s choice of
source and its boundary rewrite, and the solver CPU summed over killed runs."""
import argparse
import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from ocsim.aero import case as case_mod
from ocsim.aero import foam, start
from ocsim.aero.command import _specs, add_parser
from ocsim.aero.report import provenance


def _args(*argv):
    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    return p.parse_args(["aero", *argv])


def _spec(*argv):
    return _specs(_args("--angles", "0", "--speeds", "20", *argv))[1][0]


# The plain system/fvSolution before the cost cuts existed (the text every recorded case holds):
PLAIN_PIMPLE = """PIMPLE
{
    momentumPredictor yes;
    nOuterCorrectors 1;
    nCorrectors     2;
    nNonOrthogonalCorrectors 1;
}
"""


def test_plain_fv_solution_is_the_recorded_one():
    text = foam.fv_solution(1)
    assert text.endswith(PLAIN_PIMPLE)
    assert "relaxationFactors" not in text and "turbOnFinalIterOnly" not in text
    assert 'pFinal { $p; relTol 0; }' in text


def test_outer_correctors_template():
    text = foam.fv_solution(3)
    pimple = re.search(r"PIMPLE\n\{(.*?)\n\}", text, re.S).group(1)
    assert re.search(r"nOuterCorrectors 3;", pimple)
    assert re.search(r"nCorrectors\s+2;", pimple)
    assert "turbOnFinalIterOnly true;" in pimple
    relax = re.search(r"relaxationFactors\n\{(.*)\}", text, re.S).group(1)
    # the momentum relaxed before the last iteration, never in it
    assert re.search(r"\n\s*U\s+0\.9;", relax) and re.search(r'"\.\*Final"\s+1;', relax)
    assert "fields" not in relax                    # the pressure is not relaxed
    assert text.count("{") == text.count("}")
    with pytest.raises(ValueError, match="`outer_correctors` = 0 must be an integer ≥ 1"):
        foam.fv_solution(0)


def test_case_files_carry_the_outer_correctors():
    flow = foam.FlowSpec(reynolds=1.77e4, max_courant=3.0, outer_correctors=3)
    files = foam.case_files(flow, 1.0)
    assert "nOuterCorrectors 3;" in files["system/fvSolution"]
    assert re.search(r"maxCo\s+3;", files["system/controlDict"])


def test_plain_digest_unchanged_so_recorded_cases_resume():
    # the digests of the AC-120 cases recorded by the groundwork session, before the cuts
    assert _spec("--mesh-level", "medium").digest() == "f1ad6f9c6009f07b"
    assert _spec("--mesh-level", "coarse").digest() == "871cb5535483c9cb"
    assert "outer_correctors" not in _spec().inputs()["flow"]
    assert "start_from" not in _spec().inputs()


def test_cuts_enter_the_digest_and_record():
    plain = _spec("--mesh-level", "coarse")
    cut = _spec("--mesh-level", "coarse", "--max-courant", "3", "--outer-correctors", "3")
    cut4 = _spec("--mesh-level", "coarse", "--max-courant", "3", "--outer-correctors", "4")
    assert len({plain.digest(), cut.digest(), cut4.digest()}) == 3
    assert cut.inputs()["flow"]["outer_correctors"] == 3
    assert cut.inputs()["flow"]["max_courant"] == 3.0
    src = start.StartFrom("somewhere", "a+000.0_u10", "0123456789abcdef", 0.0, 10.0, 60.0, True)
    started = replace(cut, start_from=src)
    assert started.digest() != cut.digest()
    assert started.inputs()["start_from"] == {"case": "a+000.0_u10", "digest": "0123456789abcdef",
                                              "time": 60.0, "same_mesh": True}
    # moving the source folder does not change the case
    assert replace(cut, start_from=replace(src, case="elsewhere")).digest() == started.digest()


def test_bad_outer_correctors_exits_2(capsys):
    from ocsim import cli

    assert cli.main(["aero", "--outer-correctors", "0"]) == 2
    assert "`--outer-correctors` = 0 must be ≥ 1" in capsys.readouterr().err


def test_header_states_the_cut():
    cut = _spec("--mesh-level", "coarse", "--max-courant", "6", "--outer-correctors", "4")
    rec = {"status": "ok", "inputs": cut.inputs(), "mesh_stats": {"cells": 12321},
           "average": {"periods": 10, "window": [30.0, 75.0], "strouhal": 0.22}}
    lines = provenance(cut.profile, cut, [rec], "ocsim aero ...", {"openfoam": "v1912"})
    text = "\n".join(lines)
    assert "Courant <= 6" in text
    assert "PIMPLE 4 outer iterations per step (a cost cut)" in text
    assert "momentum relaxed 0.9 but in the last iteration" in text
    assert "Initial fields: uniform inflow" in text
    plain = _spec("--mesh-level", "coarse")
    text = "\n".join(provenance(plain.profile, plain, [{**rec, "inputs": plain.inputs()}],
                                "c", {}))
    assert "PIMPLE 1 outer iteration, 2 pressure correctors per step (the plain run)" in text


def _fake_case(root, spec, t_latest, status="ok"):
    d = root / "cases" / spec.id
    (d / f"{t_latest:g}").mkdir(parents=True)
    (d / "case.json").write_text(json.dumps({"id": spec.id, "digest": spec.digest(),
                                             "inputs": spec.inputs(), "status": status}))
    return d


def test_start_from_prefers_the_same_angle(tmp_path):
    at20 = _spec("--mesh-level", "coarse")
    other = _specs(_args("--angles", "2.5", "--speeds", "20", "--mesh-level", "coarse"))[1][0]
    d20 = _fake_case(tmp_path, at20, 80.0)
    _fake_case(tmp_path, other, 80.0)
    at10 = _specs(_args("--angles", "0", "--speeds", "10", "--mesh-level", "coarse"))[1][0]
    src = start.find_start(tmp_path, at10.profile, at10.mesh, 0.0, 10.0, at10.digest())
    assert src.case == str(d20) and src.same_mesh and src.time == 80.0
    assert src.digest == at20.digest()
    # at 5 deg: no case at that angle, the nearest angle (interpolated, another mesh)
    src5 = start.find_start(tmp_path, at10.profile, at10.mesh, 5.0, 20.0, "x")
    assert src5.alpha_deg == 2.5 and not src5.same_mesh
    # the target itself is never its own source
    with pytest.raises(ValueError, match="`--start-from`.*no case of profile contact_ac120"):
        start.find_start(tmp_path / "cases" / at20.id, at20.profile, at20.mesh, 0.0, 20.0,
                         at20.digest())
    # another mesh level: the same angle's case, interpolated (not the same mesh)
    medium = _spec("--mesh-level", "medium")
    srcm = start.find_start(tmp_path, medium.profile, medium.mesh, 0.0, 20.0, medium.digest())
    assert srcm.case == str(d20) and not srcm.same_mesh
    # the same mesh spec wins over a nearer angle on another mesh
    d_med = _fake_case(tmp_path, _specs(_args("--angles", "2.5", "--speeds", "20"))[1][0], 40.0)
    assert start.find_start(tmp_path, medium.profile, medium.mesh, 0.0, 20.0, "x").case \
        == str(d_med)
    # another profile is never a source
    worn = _specs(_args("--angles", "0", "--profile", "contact_ac120_worn"))[1][0]
    with pytest.raises(ValueError, match="no case of profile contact_ac120_worn"):
        start.find_start(tmp_path, worn.profile, worn.mesh, 0.0, 20.0, "x")


def test_cli_start_from_puts_the_source_in_the_spec(tmp_path):
    _fake_case(tmp_path, _spec("--mesh-level", "coarse"), 80.0)
    s = _specs(_args("--angles", "0", "--speeds", "10", "--mesh-level", "coarse", "--discard",
                     "10", "--start-from", str(tmp_path)))[1][0]
    assert s.start_from.same_mesh and s.inputs()["start_from"]["time"] == 80.0
    assert s.discard == 10.0


MAPPED = """FoamFile
{
    version     2.0;
    format      ascii;
    class       volScalarField;
    object      omega;
}

dimensions      [0 0 -1 0 0 0 0];

internalField   nonuniform List<scalar> 3
(
1.5
2.5
3.5
)
;

boundaryField
{
    inlet
    {
        type            fixedValue;
        value           uniform 99;
    }
}

// ************************************************************************* //
"""


def test_boundary_rewrite_keeps_the_interior_and_takes_the_targets_inflow():
    flow = foam.FlowSpec(reynolds=8.8e3)
    template = foam.case_files(flow, 1.0)["0/omega"]
    out = start.replace_boundary_field(MAPPED, template)
    assert "nonuniform List<scalar> 3\n(\n1.5\n2.5\n3.5\n)" in out
    assert "uniform 99" not in out
    k = 1.5 * 0.01 ** 2
    assert f"uniform {k / (10.0 / 8.8e3):.6g};" in out.split("boundaryField", 1)[1]
    with pytest.raises(ValueError, match="boundaryField"):
        start.replace_boundary_field("internalField uniform 0;", template)


def test_ascii_switch_matches_the_control_dict():
    ctl = foam.case_files(foam.FlowSpec(reynolds=100.0), 1.0)["system/controlDict"]
    assert "writeFormat     binary" in ctl     # start.map_start_fields turns it to ascii


def test_solver_cpu_sums_killed_runs(tmp_path):
    log = tmp_path / "log.pimpleFoam"
    log.write_text("Exec   : pimpleFoam -case x\nExecutionTime = 1.5 s  ClockTime = 2 s\n"
                   "ExecutionTime = 100.25 s  ClockTime = 180 s\nTime = 3\n"       # killed here
                   "Exec   : pimpleFoam -case x\nExecutionTime = 0.5 s  ClockTime = 1 s\n"
                   "ExecutionTime = 20 s  ClockTime = 30 s\nEnd\n")
    assert foam.solver_cpu_from_log(tmp_path) == pytest.approx(120.25)
    assert foam.solver_cpu_from_log(tmp_path / "none") == 0.0
    assert case_mod.CASE_FILE == "case.json"


def test_map_start_fields_without_openfoam(tmp_path, monkeypatch):
    """The mapping's orchestration: mapFields called on the source's recorded time with the
    target's controlDict in ASCII, the boundaries rewritten, the extras dropped, the binary
    controlDict restored."""
    src_dir = tmp_path / "src"
    (src_dir / "80").mkdir(parents=True)
    spec = replace(_spec("--mesh-level", "coarse", "--speeds", "10"),
                   start_from=start.StartFrom(str(src_dir), "a+000.0_u20", "f" * 16, 0.0, 20.0,
                                              80.0, True))
    case = tmp_path / "case"
    foam.write_case(case, spec.flow, 1.0)
    calls = []

    for name in ("U", "p", "k", "omega", "nut", "U_0", "k_0", "wallShearStress"):
        (src_dir / "80" / name).write_text(MAPPED)
    (src_dir / "constant").mkdir()
    (src_dir / "system").mkdir()
    shown = []

    def fake_run(cmd, log, env, nice=0, timeout=None):
        ctl = (case / "system" / "controlDict").read_text()
        calls.append((cmd, "writeFormat     ascii;" in ctl))
        view = Path(cmd[1])                        # mapFields sees the target's fields only
        shown.append(sorted(p.name for p in (view / "80").iterdir()))
        assert (view / "constant").resolve() == (src_dir / "constant").resolve()
        assert (view / "80" / "U").resolve() == (src_dir / "80" / "U").resolve()
        for name in ("U", "p", "k", "omega", "nut", "U_0", "wallShearStress"):
            (case / "0" / name).write_text(MAPPED)
        return 0

    monkeypatch.setattr(foam, "_run", fake_run)
    start.map_start_fields(spec, case, {})
    cmd, ascii_then = calls[0]
    assert cmd[0] == "mapFields" and "-consistent" in cmd and ascii_then
    assert shown[0] == ["U", "k", "nut", "omega", "p"]
    assert not Path(cmd[1]).exists()               # the view is gone afterwards
    assert sorted(p.name for p in (src_dir / "80").iterdir())[0] == "U"   # the source untouched
    assert cmd[cmd.index("-sourceTime") + 1] == "80"
    assert cmd[cmd.index("-mapMethod") + 1] == "mapNearest"     # the same mesh: a copy
    assert sorted(p.name for p in (case / "0").iterdir()) == ["U", "k", "nut", "omega", "p"]
    omega = (case / "0" / "omega").read_text()
    assert "nonuniform List<scalar> 3" in omega and "uniform 99" not in omega
    assert "writeFormat     binary;" in (case / "system" / "controlDict").read_text()
    other = replace(spec, start_from=replace(spec.start_from, same_mesh=False))
    start.map_start_fields(other, case, {})
    assert "-mapMethod" not in calls[-1][0]                      # another mesh: interpolated
    # a source run on since: its recorded time is gone, named
    shutil.rmtree(src_dir / "80")
    with pytest.raises(RuntimeError, match="no time folder 80"):
        start.map_start_fields(spec, case, {})


@pytest.mark.skipif(shutil.which("mapFields") is None, reason="OpenFOAM not installed")
def test_map_start_fields_to_a_turned_section_with_old_time_fields_in_the_source(tmp_path):
    """A start mapped by the real mapFields onto another angle of a non-round section, from a
    source whose time folder holds an old-time field as every pimpleFoam write does. v1912's
    mapFields creates a field the target lacks (``U_0``) by a path of its own, and once, from
    −2.5° to −5° on the contact wire's 29 k-cell mesh, stopped with a floating-point exception
    writing it (exit −8; the same source onto the next mesh gmsh made for −5° mapped). That
    path is not reproducible on a small mesh, so this pins what avoids it: mapFields sees,
    through the view, the target's own fields only, never interpolates ``U_0``, and leaves
    finite values and no extras."""
    pytest.importorskip("gmsh")
    from ocsim.aero.mesh import write_mesh
    from ocsim.aero.validation import validation_spec

    env = foam.require_tools()
    signs = validation_spec("signs")                       # a 3:1 ellipse, a small mesh
    src_dir, case = tmp_path / "src", tmp_path / "case"
    for d, alpha in ((src_dir, 0.0), (case, 30.0)):
        foam.write_case(d, signs.flow, signs.mesh.span)
        write_mesh(signs.profile, signs.mesh, alpha, d / "mesh.msh")
        foam.convert_mesh(d, d / "mesh.msh", env)
    # the source at "time 1": its uniform fields as a solution, and the old-time U_0 beside
    (src_dir / "1").mkdir()
    for name in ("U", "p"):
        (src_dir / "1" / name).write_text((src_dir / "0" / name).read_text())
    (src_dir / "1" / "U_0").write_text(
        (src_dir / "0" / "U").read_text().replace("object      U;", "object      U_0;"))
    spec = replace(signs, alpha_deg=30.0,
                   start_from=start.StartFrom(str(src_dir), "a+000.0_re100", "f" * 16, 0.0,
                                              None, 1.0, False))
    start.map_start_fields(spec, case, env)
    log = (case / "log.mapFields").read_text()
    assert "interpolating U\n" in log and "interpolating p\n" in log
    assert "U_0" not in log
    assert sorted(p.name for p in (case / "0").iterdir()) == ["U", "p"]
    text = (case / "0" / "U").read_text()
    assert "internalField" in text and "nan" not in text.lower()
    assert not (case / ".start-source").exists()


def test_run_case_maps_only_a_fresh_case(tmp_path, monkeypatch):
    """run_case maps the start fields into a case with no time folder after 0, never into a
    resumed one, and records where they came from."""
    src = start.StartFrom(str(tmp_path / "src"), "a+000.0_u20", "e" * 16, 0.0, 20.0, 80.0, True)
    spec = replace(_spec("--mesh-level", "coarse", "--speeds", "10"), start_from=src)
    maps, runs = [], []
    monkeypatch.setattr(foam, "require_tools", lambda: {})
    monkeypatch.setattr(case_mod, "_prepare", lambda *a: {"mesh_stats": {"cells": 1}})
    monkeypatch.setattr(start, "map_start_fields", lambda s, d, env: maps.append(d))

    def solver(case, env, nice=0):
        runs.append(case)
        (case / "5").mkdir(exist_ok=True)          # a write: the next run resumes from it
        return 0

    monkeypatch.setattr(foam, "run_solver", solver)
    case = tmp_path / spec.id
    rec = case_mod.run_case(spec, case)
    assert len(maps) == 1 and len(runs) == 1
    assert not Path(rec["start_from_dir"]).is_absolute()
    assert (case / rec["start_from_dir"]).resolve() == Path(src.case).resolve()
    assert rec["inputs"]["start_from"]["case"] == src.case_id
    assert rec["status"] == "not settled"          # no force history in this fake
    case_mod.run_case(spec, case)                  # resumed: not mapped again
    assert len(maps) == 1 and len(runs) == 2


def test_a_killed_case_resumed_keeps_its_mesh_under_its_fields(tmp_path, monkeypatch):
    """A run killed before its record held the mesh statistics, resumed: its fields after 0
    are on the mesh in its folder, so it is not meshed again (the count read from the
    owner's header), and the record is written with the statistics as soon as they are known."""
    import ocsim.aero.mesh as mesh_mod

    def no_mesh(*a, **k):
        raise AssertionError("meshed again under existing fields")

    monkeypatch.setattr(mesh_mod, "write_mesh", no_mesh)
    case = tmp_path / "case"
    (case / "constant" / "polyMesh").mkdir(parents=True)
    (case / "constant" / "polyMesh" / "owner").write_bytes(
        b'FoamFile\n{\n    note        "nPoints:10 nCells:29092 nFaces:3 nInternalFaces:1";\n}\n')
    (case / "5").mkdir()
    spec = _spec("--mesh-level", "coarse")
    out = case_mod._prepare(spec, case, {}, {"status": "running", "openfoam": "v1912"})
    assert out == {"mesh_stats": {"cells": 29092}, "openfoam": "v1912"}
    # no field yet: meshed (here: the fake says so)
    shutil.rmtree(case / "5")
    with pytest.raises(AssertionError, match="meshed again"):
        case_mod._prepare(spec, case, {}, {"status": "running"})
