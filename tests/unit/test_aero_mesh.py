"""Mesh parameters of `ocsim aero` (orchestrator/aero/mesh.py): the checks against the profile
(boundary layer thinner than the smallest feature: the grooved wire's 0.03 D failure), the
section placed and rotated in the case, and (gmsh installed) a mesh with its patches."""
import importlib.util
import math

import numpy as np
import pytest

from ocsim.aero.mesh import (MESH_LEVELS, MeshError, MeshSpec, check_mesh_spec,
                                    section_in_case, write_mesh)
from ocsim.aero.profiles import make_profile


def test_default_mesh_fits_the_grooved_wire_and_its_levels():
    p = make_profile("contact_ac120")
    for level in MESH_LEVELS.values():
        check_mesh_spec(MeshSpec().scaled(level), p)


def test_boundary_layer_thicker_than_the_groove_root_is_refused():
    p = make_profile("contact_ac120")     # root radius 0.40 mm / 12.9 mm = 0.031 D
    with pytest.raises(MeshError, match=r"`bl_thickness` = 0.03 D is too thick for contact_ac120: "
                                        r"its smallest feature is 0.031 D \(rule: bl_thickness ≤ "
                                        r"half the smallest feature"):
        check_mesh_spec(MeshSpec(bl_thickness=0.03), p)


@pytest.mark.parametrize("kw, message", [
    ({"first_layer": 0.02, "bl_thickness": 0.015}, "`first_layer` = 0.02 D must be below"),
    ({"growth": 2.5}, r"`growth` = 2.5 must be in \(1, 2\]"),
    ({"wall_size": 0.05}, "`wall_size` = 0.05 D does not resolve"),
    ({"upstream": 3.0}, "`upstream` = 3 D is too close"),
    ({"far_size": -1.0}, "`far_size` = -1.0 must be a finite positive"),
    ({"wake_length": 40.0}, "wake box"),
])
def test_bad_mesh_parameters_name_variable_value_rule(kw, message):
    with pytest.raises(MeshError, match=message):
        check_mesh_spec(MeshSpec(**kw), make_profile("contact_ac120"))


def test_section_is_centred_scaled_and_turned_by_minus_alpha():
    p = make_profile("ellipse")                      # chord 1 along y'
    pieces = section_in_case(p, 10.0)
    tip = pieces[0][0]                               # the +y' tip (downwind), (0.5, 0) before
    # the section turns by −α: the +y' tip goes down by sin 10° × half-chord
    np.testing.assert_allclose(tip, [0.5 * math.cos(math.radians(10.0)),
                                     -0.5 * math.sin(math.radians(10.0))], atol=1e-12)
    cw = section_in_case(make_profile("contact_ac120"), 0.0)
    assert np.ptp(np.concatenate(cw)[:, 0]) == pytest.approx(1.0, abs=1e-9)   # units of D


@pytest.mark.skipif(importlib.util.find_spec("gmsh") is None, reason="gmsh not installed")
def test_gmsh_writes_a_one_cell_mesh_with_the_patches(tmp_path):
    p = make_profile("cylinder")
    spec = MeshSpec(wall_size=0.1, first_layer=0.02, bl_thickness=0.1, wake_size=0.4,
                    far_size=3.0, wake_length=8.0)
    stats = write_mesh(p, spec, 0.0, tmp_path / "m.msh")
    text = (tmp_path / "m.msh").read_text()
    assert stats["cells"] > 500
    for name in ("inlet", "outlet", "sides", "wall", "frontAndBack", "fluid"):
        assert f'"{name}"' in text
    assert text.startswith("$MeshFormat\n2.2")


@pytest.mark.skipif(importlib.util.find_spec("gmsh") is None, reason="gmsh not installed")
def test_the_same_inputs_give_the_same_mesh_however_many_meshes_the_process_made(tmp_path):
    """gmsh keeps state from one initialize/finalize to the next in a process: meshed in the
    process, the contact wire's coarse mesh came out with another cell count at the second call
    (a Dask worker's mesh depended on its earlier cases). Each mesh is made in a fresh
    interpreter, so every call writes the same file."""
    p = make_profile("contact_ac120")
    spec = MeshSpec().scaled(MESH_LEVELS["coarse"])
    texts = []
    for i, alpha in enumerate((-5.0, 2.5, -5.0, -5.0)):
        write_mesh(p, spec, alpha, tmp_path / f"m{i}.msh")
        texts.append((tmp_path / f"m{i}.msh").read_bytes())
    assert texts[0] == texts[2] == texts[3]
    assert texts[1] != texts[0]


def test_a_mesher_that_dies_is_a_mesh_error_naming_the_case(tmp_path, monkeypatch):
    """The child interpreter ending without a result (killed, a crash in gmsh) is a MeshError
    with its exit code and the end of its stderr, not an unpickling traceback."""
    import subprocess
    import ocsim.aero.mesh as mesh_mod

    real = subprocess.run

    def dying(cmd, **kw):
        return real([cmd[0], "-c", "import sys; sys.stderr.write('segfault here'); sys.exit(-11 % 256)"],
                    **kw)

    monkeypatch.setattr(mesh_mod.subprocess, "run", dying)
    with pytest.raises(MeshError, match=r"contact_ac120 at α = 3 deg ended with exit 245.*segfault"):
        write_mesh(make_profile("contact_ac120"), MeshSpec(), 3.0, tmp_path / "m.msh")
