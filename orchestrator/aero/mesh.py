"""The 2D mesh of a case: gmsh, one cell thick, a boundary layer on the section.

Everything is in units of the profile's reference length D (the case is non-dimensional: D = 1,
U = 1, ν = 1/Re). The section is rotated by −α about its area centroid (the wind then blows
along +x at every angle: drag along x, lift along y) and placed at the origin of a rectangle
``upstream`` D before it, ``downstream`` D behind it and ``half_height`` D to each side (the
feasibility run's 20/30/±20 D: blockage D/(2·20 D) = 2.5 %). The 2D mesh — quadrilateral
boundary-layer cells on the section (first cell ``first_layer``, growth ``growth``, total
``bl_thickness``), triangles elsewhere sized by the distance from the section and a refined
wake box — is extruded by ``span`` in one layer (prisms and hexahedra) and written as
Gmsh MSH 2.2 for ``gmshToFoam``, with the patches ``inlet``, ``outlet``, ``sides``, ``wall``,
``frontAndBack``.

gmsh is imported only by :func:`write_mesh` (the optional extra ``aero``); :func:`check_mesh_spec`
needs nothing but the profile.
"""
from __future__ import annotations

import math
import pickle
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .profiles import Profile

__all__ = ["MeshSpec", "MeshError", "check_mesh_spec", "section_in_case", "write_mesh",
           "MESH_LEVELS"]


class MeshError(ValueError):
    """Mesh parameters that cannot give a valid mesh: names the variable, its value and the rule."""


@dataclass(frozen=True)
class MeshSpec:
    """Mesh parameters, lengths in units of the reference length D [1].

    upstream, downstream, half_height : domain extents from the section's centroid
    wall_size    : cell size along the section
    first_layer  : first boundary-layer cell height (y⁺ ≈ 0.3–1 at 5e-4 for Re ≈ 1e4)
    growth       : boundary-layer growth ratio [1]
    bl_thickness : total boundary-layer thickness (must be thinner than the smallest feature:
                   0.015 worked on the grooved wire, 0.03 failed)
    wake_size, wake_length, wake_half_width : cell size in, length and half-width of the wake box
    far_size     : cell size far from the section
    span         : extrusion thickness (one cell); the force reference area is 1 × span
    """

    upstream: float = 20.0
    downstream: float = 30.0
    half_height: float = 20.0
    wall_size: float = 0.02
    first_layer: float = 5e-4
    growth: float = 1.2
    bl_thickness: float = 0.015
    wake_size: float = 0.08
    wake_length: float = 12.0
    wake_half_width: float = 1.5
    far_size: float = 1.5
    span: float = 1.0

    def as_dict(self) -> dict:
        return asdict(self)

    def scaled(self, factor: float) -> "MeshSpec":
        """A finer (factor < 1) or coarser level: every cell size times ``factor``, the first
        layer and boundary-layer thickness kept (they set y⁺ and the groove fit)."""
        return MeshSpec(**{**self.as_dict(), "wall_size": self.wall_size * factor,
                           "wake_size": self.wake_size * factor,
                           "far_size": self.far_size * factor})


#: the mesh-sensitivity levels of the contact wire (cell sizes relative to ``MeshSpec()``)
MESH_LEVELS = {"coarse": 1.4, "medium": 1.0, "fine": 0.7}


def check_mesh_spec(spec: MeshSpec, profile: Profile) -> MeshSpec:
    """``spec`` if it can mesh ``profile``; else a :class:`MeshError` naming the variable, its
    value and the rule."""
    d = spec.as_dict()
    for var, val in d.items():
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise MeshError(f"mesh `{var}` = {val!r} must be a finite positive number (units of D)")
    if not 1.0 < spec.growth <= 2.0:
        raise MeshError(f"mesh `growth` = {spec.growth:g} must be in (1, 2]")
    if spec.first_layer >= spec.bl_thickness:
        raise MeshError(f"mesh `first_layer` = {spec.first_layer:g} D must be below "
                        f"`bl_thickness` = {spec.bl_thickness:g} D")
    feature = profile.min_feature / profile.reference
    if spec.bl_thickness > 0.5 * feature:
        raise MeshError(f"mesh `bl_thickness` = {spec.bl_thickness:g} D is too thick for "
                        f"{profile.name}: its smallest feature is {feature:.3g} D (rule: "
                        f"bl_thickness ≤ half the smallest feature, ≤ {0.5 * feature:.3g} D)")
    if spec.wall_size > feature:
        raise MeshError(f"mesh `wall_size` = {spec.wall_size:g} D does not resolve "
                        f"{profile.name}'s smallest feature {feature:.3g} D (rule: wall_size ≤ "
                        "the smallest feature)")
    for var in ("wake_size", "far_size"):
        if d[var] < spec.wall_size:
            raise MeshError(f"mesh `{var}` = {d[var]:g} D must be ≥ `wall_size` = "
                            f"{spec.wall_size:g} D")
    w, h = (e / profile.reference for e in profile.extent)
    size = max(w, h)
    for var in ("upstream", "downstream", "half_height"):
        if d[var] < 5.0 * size:
            raise MeshError(f"mesh `{var}` = {d[var]:g} D is too close to the section of size "
                            f"{size:.3g} D (rule: ≥ 5 section sizes)")
    if spec.wake_half_width >= spec.half_height or spec.wake_length >= spec.downstream:
        raise MeshError(f"mesh wake box ({spec.wake_length:g} × ±{spec.wake_half_width:g} D) "
                        f"must lie inside the domain ({spec.downstream:g} × ±{spec.half_height:g} D)")
    return spec


def section_in_case(profile: Profile, alpha_deg: float) -> list:
    """The profile's pieces in case units: centred on the centroid, divided by the reference
    length, rotated by −α (the wind at attack angle α is then along +x)."""
    c = profile.centroid
    a = -math.radians(alpha_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return [((np.asarray(p) - c) / profile.reference) @ rot.T for p in profile.pieces]


def write_mesh(profile: Profile, spec: MeshSpec, alpha_deg: float, path) -> dict:
    """Mesh ``profile`` at attack angle ``alpha_deg`` [deg] into ``path`` (MSH 2.2); returns the
    mesh statistics (cells, boundary-layer cells, nodes). Raises :class:`MeshError` when gmsh
    fails (its message and the parameters).

    The mesh is made in a fresh Python interpreter: gmsh 4.15 keeps state from one
    ``initialize``/``finalize`` to the next in a process (neither ``Mesh.RandomSeed`` nor
    ``option.restoreDefaults`` clears it), so the same inputs gave 29 096, 29 102 and 29 056
    cells in three calls in one process, and a Dask worker's mesh depended on the cases it had
    meshed before. The first mesh of a process is the same in every process: that is the
    case's mesh."""
    check_mesh_spec(spec, profile)
    path = Path(path)
    result = path.with_name(path.name + ".result")
    result.unlink(missing_ok=True)
    payload = pickle.dumps((profile, spec, float(alpha_deg), str(path), str(result)))
    proc = subprocess.run([sys.executable, "-c", "from ocsim.aero.mesh import _mesh_main; "
                           "_mesh_main()"], input=payload, capture_output=True)
    try:
        kind, value = pickle.loads(result.read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, ValueError):
        tail = (proc.stderr or b"").decode(errors="replace")[-2000:]
        raise MeshError(f"the mesher of {profile.name} at α = {alpha_deg:g} deg ended with exit "
                        f"{proc.returncode} and no result: {tail}") from None
    finally:
        result.unlink(missing_ok=True)
    if kind == "error":
        raise MeshError(value)
    return value


def _mesh_main() -> None:
    """The child of :func:`write_mesh`: its arguments pickled on stdin, its result (or the
    MeshError's message) pickled into the result file."""
    profile, spec, alpha_deg, path, result = pickle.loads(sys.stdin.buffer.read())
    try:
        out = ("ok", _write_mesh_here(profile, spec, alpha_deg, path))
    except MeshError as exc:
        out = ("error", str(exc))
    Path(result).write_bytes(pickle.dumps(out))


def _write_mesh_here(profile: Profile, spec: MeshSpec, alpha_deg: float, path) -> dict:
    """:func:`write_mesh` in this process (gmsh imported here)."""
    import gmsh

    pieces = section_in_case(profile, alpha_deg)
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(profile.name)
        surface, wall_curves = _geometry(gmsh, pieces, spec)
        _size_fields(gmsh, wall_curves, spec)
        out = gmsh.model.geo.extrude([(2, surface)], 0.0, 0.0, spec.span, numElements=[1],
                                     recombine=True)
        gmsh.model.geo.synchronize()
        _physical_groups(gmsh, surface, out, spec)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
        try:
            gmsh.model.mesh.generate(3)
        except Exception as exc:   # gmsh raises a bare Exception with its last error
            raise MeshError(f"gmsh could not mesh {profile.name} at α = {alpha_deg:g} deg "
                            f"({exc}); mesh parameters {spec.as_dict()}") from None
        types, tags, _ = gmsh.model.mesh.getElements(3)
        cells = int(sum(len(t) for t in tags))
        nodes = len(gmsh.model.mesh.getNodes()[0])
        gmsh.write(str(path))
        if cells == 0:
            raise MeshError(f"gmsh made no cells for {profile.name} at α = {alpha_deg:g} deg")
        return {"cells": cells, "nodes": nodes, "gmsh_version": gmsh.__version__}
    finally:
        gmsh.finalize()


def _geometry(gmsh, pieces, spec):
    geo = gmsh.model.geo
    first = None
    prev_end = None
    curves = []
    for k, piece in enumerate(pieces):
        tags = []
        for i, (x, y) in enumerate(piece):
            if i == 0 and prev_end is not None:
                tags.append(prev_end)
                continue
            if k == len(pieces) - 1 and i == len(piece) - 1:
                tags.append(first)
                continue
            tags.append(geo.addPoint(float(x), float(y), 0.0, spec.wall_size))
        if first is None:
            first = tags[0]
        prev_end = tags[-1]
        curves.append(geo.addSpline(tags) if len(tags) > 2 else geo.addLine(*tags))
    section = geo.addCurveLoop(curves)
    u, d, h = spec.upstream, spec.downstream, spec.half_height
    corners = [geo.addPoint(x, y, 0.0, spec.far_size) for x, y in ((-u, -h), (d, -h), (d, h), (-u, h))]
    box = [geo.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    outer = geo.addCurveLoop(box)
    surface = geo.addPlaneSurface([outer, section])
    geo.synchronize()
    return surface, curves


def _size_fields(gmsh, curves, spec):
    f = gmsh.model.mesh.field
    bl = f.add("BoundaryLayer")
    f.setNumbers(bl, "CurvesList", curves)
    f.setNumber(bl, "Size", spec.first_layer)
    f.setNumber(bl, "Ratio", spec.growth)
    f.setNumber(bl, "Thickness", spec.bl_thickness)
    f.setNumber(bl, "Quads", 1)
    f.setAsBoundaryLayer(bl)
    dist = f.add("Distance")
    f.setNumbers(dist, "CurvesList", curves)
    f.setNumber(dist, "Sampling", 400)
    thr = f.add("Threshold")
    f.setNumber(thr, "InField", dist)
    f.setNumber(thr, "SizeMin", spec.wall_size)
    f.setNumber(thr, "SizeMax", spec.far_size)
    f.setNumber(thr, "DistMin", 2.0 * spec.bl_thickness)
    f.setNumber(thr, "DistMax", 0.5 * spec.half_height)
    wake = f.add("Box")
    f.setNumber(wake, "VIn", spec.wake_size)
    f.setNumber(wake, "VOut", spec.far_size)
    f.setNumber(wake, "XMin", -1.0)
    f.setNumber(wake, "XMax", spec.wake_length)
    f.setNumber(wake, "YMin", -spec.wake_half_width)
    f.setNumber(wake, "YMax", spec.wake_half_width)
    f.setNumber(wake, "Thickness", 2.0 * spec.wake_half_width)
    near = f.add("Threshold")           # a gradual growth from the wall to the wake size
    f.setNumber(near, "InField", dist)
    f.setNumber(near, "SizeMin", spec.wall_size)
    f.setNumber(near, "SizeMax", spec.wake_size)
    f.setNumber(near, "DistMin", 2.0 * spec.bl_thickness)
    f.setNumber(near, "DistMax", 1.0)
    both = f.add("Min")
    f.setNumbers(both, "FieldsList", [thr, wake])
    top = f.add("Max")                  # never finer than the near-wall growth allows
    f.setNumbers(top, "FieldsList", [both, near])
    f.setAsBackgroundMesh(top)


def _physical_groups(gmsh, surface, extruded, spec):
    top = [t for dim, t in extruded if dim == 2][0]
    volume = [t for dim, t in extruded if dim == 3][0]
    lateral = [t for dim, t in extruded if dim == 2][1:]
    groups = {"inlet": [], "outlet": [], "sides": [], "wall": []}
    for s in lateral:
        x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(2, s)
        if x1 - x0 < 1e-9 and abs(x0 + spec.upstream) < 1e-6:
            groups["inlet"].append(s)
        elif x1 - x0 < 1e-9 and abs(x0 - spec.downstream) < 1e-6:
            groups["outlet"].append(s)
        elif y1 - y0 < 1e-9 and abs(abs(y0) - spec.half_height) < 1e-6:
            groups["sides"].append(s)
        else:
            groups["wall"].append(s)
    for name, tags in groups.items():
        if not tags:
            raise MeshError(f"mesh: no boundary found for patch `{name}` (rule: the domain's "
                            "four sides and the section each give one)")
        gmsh.model.addPhysicalGroup(2, tags, name=name)
    gmsh.model.addPhysicalGroup(2, [surface, top], name="frontAndBack")
    gmsh.model.addPhysicalGroup(3, [volume], name="fluid")
