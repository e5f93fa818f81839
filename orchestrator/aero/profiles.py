"""Wire cross-sections for the CFD: parametric closed profiles with their sources, and their checks.

A :class:`Profile` is a closed boundary in the section plane (y', z) [m] — y' lateral, z up,
the catenary's section axes (``ocsim_catenary.aerodynamics``) — given as smooth *pieces*
(point arrays; consecutive pieces share an end point, where the boundary may have a corner),
counter-clockwise. The CFD meshes each piece as one spline.

Shapes and how sure they are:

- :func:`contact_wire_ac120` — the grooved contact wire AC-120 of EN 50149 (the CTMH-120 /
  CT120 type of the seed's line, Song et al. 2018, §3.3). No manufacturer's A…R table was
  reachable; the numbers are those of a Chinese material table of the CT120 type: width A =
  height B = 12.90 mm, groove numbers 7.24, 6.80, 4.35 mm, root radius R 0.40 mm, flank angles
  27° and 51°, its letter mapping unseen. ocsim's mapping (a choice, **low to medium
  confidence**): a circle of diameter A; two V grooves, roots 6.80 mm apart, upper flank rising
  at 27° and lower flank falling at 51° outward from the root, the root rounded with R 0.40
  mm; the roots at the height where the lower flank meets the circle at its equator (3.77 mm
  above the centre, 2.68 mm below the crown), so that the section's width is A as EN 50149's A
  is (roots 4.35 mm below the crown would cut the width to 12.57 mm); 7.24 and 4.35 mm are not
  used. The check: its area is 121.0 mm² against 120 mm² nominal (+0.8 %); DIN 43141 gives
  13.2 mm for 120 mm² (a 2 % wider wire).
  The corners where the flanks meet the circle are sharp (their radii are not known).
- :func:`circle` — a round wire (the messenger, seed §3.3: "considered perfectly circular").
- :func:`worn` — a wire with the flat wear of the pantograph's strip: the bottom cut
  horizontally at a given fraction of the height (the wear the seed names as future work; the
  flat-bottom shape of worn contact wire, as EN 50119 and EN 50149 measure wear by the
  remaining height).
- :func:`iced` — a crescent-shaped glaze-ice accretion on the windward side (the thin crescent
  described as the typical glaze shape on conductors in CIGRE TB 322, "State of the art of
  conductor galloping", 2007): the wire united with a circle of the wire's width shifted by
  the ice thickness toward the accretion side (the parametrisation is ocsim's choice).

:func:`check_profile` refuses a profile that does not close, intersects itself, or is
degenerate, naming the variable, its value and the rule (:class:`ProfileError`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Profile", "ProfileError", "circle", "ellipse", "contact_wire_ac120", "worn", "iced",
           "check_profile", "PROFILES", "make_profile"]

#: [m] points closer than this are one point (closure, shared piece ends)
CLOSE_TOL = 1e-9


class ProfileError(ValueError):
    """A profile that cannot be meshed: the message names the variable, its value and the rule."""


@dataclass(frozen=True)
class Profile:
    """A closed cross-section.

    name        : identifier (case folders, table names)
    pieces      : [m] smooth boundary pieces, each (n_i, 2) in (y', z), counter-clockwise,
                  piece k ending where piece k+1 starts and the last where the first starts
    reference   : [m] the reference length D of the coefficients (the catenary's
                  ``*_diameter``: F = ½ ρ U² D C per unit length)
    source      : where its shape and dimensions come from
    confidence  : how sure the dimensions are
    min_feature : [m] the smallest feature the mesh must resolve (a root radius, a flat)
    params      : the parameters it was made with (recorded in the table header)
    round_section : a circle: its coefficients do not depend on the angle (a table computed at
                  0° alone is written over −90…+90°, :func:`.report.write_tables`)
    """

    name: str
    pieces: tuple
    reference: float
    source: str
    confidence: str
    min_feature: float
    params: dict = field(default_factory=dict)
    round_section: bool = False

    def polygon(self) -> np.ndarray:
        """[m] the boundary as one closed polygon (N, 2), without the repeated first point."""
        pts = [self.pieces[0]] + [p[1:] for p in self.pieces[1:]]
        return np.concatenate(pts)[:-1]

    @property
    def area(self) -> float:
        """[m²] the enclosed area (shoelace formula)."""
        return polygon_area(self.polygon())

    @property
    def extent(self) -> tuple:
        """[m] (width along y', height along z) of the section."""
        p = self.polygon()
        return float(np.ptp(p[:, 0])), float(np.ptp(p[:, 1]))

    @property
    def centroid(self) -> np.ndarray:
        """[m] the area centroid (the moment reference point of the CFD)."""
        p = self.polygon()
        x, y = p[:, 0], p[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        a = 0.5 * cross.sum()
        return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * a)


def polygon_area(p: np.ndarray) -> float:
    """[m²] signed area of the closed polygon ``p`` (N, 2): positive counter-clockwise."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _arc(centre, radius, a0, a1, step):
    """Points on a circle from angle a0 to a1 [rad] (a1 > a0: counter-clockwise), ≤ step [rad]."""
    n = max(2, int(math.ceil(abs(a1 - a0) / step)) + 1)
    t = np.linspace(a0, a1, n)
    return np.column_stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)])


def _ray_circle(p, d, r):
    """The point p + t d (t > 0, d unit) on the circle |x| = r around the origin (p inside)."""
    b = 2.0 * float(p @ d)
    c = float(p @ p) - r * r
    return p + d * (-b + math.sqrt(b * b - 4.0 * c)) / 2.0


def _fillet(p_in, v, p_out, r, step):
    """Round the corner ``v`` of the polyline p_in → v → p_out with radius r: the points of the
    tangent arc (from the in-flank to the out-flank)."""
    d1 = (v - p_in) / np.linalg.norm(v - p_in)
    d2 = (p_out - v) / np.linalg.norm(p_out - v)
    phi = math.acos(float(np.clip(-d1 @ d2, -1.0, 1.0)))       # angle between the flanks at v
    t = r / math.tan(phi / 2.0)
    bis = (-d1 + d2) / np.linalg.norm(-d1 + d2)
    c = v + bis * r / math.sin(phi / 2.0)
    t1, t2 = v - d1 * t, v + d2 * t
    a0 = math.atan2(t1[1] - c[1], t1[0] - c[0])
    a1 = math.atan2(t2[1] - c[1], t2[0] - c[0])
    turn = math.atan2(d1[0] * d2[1] - d1[1] * d2[0], float(d1 @ d2))   # + left turn (convex)
    if turn > 0 and a1 < a0:
        a1 += 2 * math.pi
    if turn < 0 and a1 > a0:
        a1 -= 2 * math.pi
    n = max(3, int(math.ceil(abs(a1 - a0) / step)) + 1)
    a = np.linspace(a0, a1, n)
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])


def circle(diameter: float = 0.014, name: str = "messenger_round", n: int = 4) -> Profile:
    """A round wire of ``diameter`` [m] (default 14 mm, the catenary's messenger, JTMH-120),
    as ``n`` arcs (corners-free; several pieces so each spline is well conditioned)."""
    _positive("diameter", diameter)
    r = diameter / 2.0
    step = math.radians(3.0)
    pieces = tuple(_arc((0.0, 0.0), r, 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n, step)
                   for k in range(n))
    return Profile(name, _snap(pieces), diameter,
                   "circular cylinder (seed Song et al. 2018, §3.3: the messenger's section "
                   "'considered perfectly circular')", "exact (an ideal circle)", r,
                   {"diameter_m": diameter}, round_section=True)


def ellipse(chord: float = 1.0, thickness: float = 0.2, name: str = "ellipse") -> Profile:
    """An ellipse of ``chord`` [m] along y' and ``thickness`` [m] along z (the sign-convention
    case: lift and moment signs known from thin-aerofoil and Munk theory), in 4 quarter arcs."""
    _positive("chord", chord)
    _positive("thickness", thickness)
    if thickness > chord:
        raise ProfileError(f"ellipse: `thickness` = {thickness:g} m must not exceed `chord` = "
                           f"{chord:g} m (rule: the chord is the major axis)")
    a, b = chord / 2.0, thickness / 2.0
    pieces = []
    for k in range(4):
        t = np.linspace(k * math.pi / 2, (k + 1) * math.pi / 2, 61)
        pieces.append(np.column_stack([a * np.cos(t), b * np.sin(t)]))
    return Profile(name, _snap(tuple(pieces)), chord, "ellipse (validation shape)",
                   "exact", b * b / a, {"chord_m": chord, "thickness_m": thickness})


def contact_wire_ac120(width: float = 12.90e-3, height: float = 12.90e-3,
                       root_spacing: float = 6.80e-3, upper_flank_deg: float = 27.0,
                       lower_flank_deg: float = 51.0, root_radius: float = 0.40e-3,
                       root_height: float | None = None, name: str = "contact_ac120") -> Profile:
    """The grooved contact wire AC-120 (EN 50149), dimensions [m] and angles [deg] as the module
    docstring says (defaults: the CT120 table; ``height`` must equal ``width``: the body is a
    circle). ``root_height`` [m], the roots' height above the centre, defaults to the height at
    which the lower flank meets the body at the equator (the width is then A)."""
    for var, val in (("width", width), ("height", height), ("root_spacing", root_spacing),
                     ("root_radius", root_radius)):
        _positive(var, val)
    if abs(height - width) > 1e-6:
        raise ProfileError(f"contact_wire_ac120: `height` = {height * 1e3:g} mm must equal "
                           f"`width` = {width * 1e3:g} mm (rule: the body is a circle of "
                           "diameter A = B)")
    r = width / 2.0
    for var, val in (("upper_flank_deg", upper_flank_deg), ("lower_flank_deg", lower_flank_deg)):
        if not 0.0 < val < 90.0:
            raise ProfileError(f"contact_wire_ac120: `{var}` = {val:g} deg must be in (0, 90)")
    au, al = math.radians(upper_flank_deg), math.radians(lower_flank_deg)
    if root_height is None:
        root_height = (r - root_spacing / 2.0) * math.tan(al)
    v = np.array([root_spacing / 2.0, root_height])
    if not (0.0 < v[0] < r and v @ v < r * r):
        raise ProfileError(f"contact_wire_ac120: the groove root ({v[0] * 1e3:g}, "
                           f"{v[1] * 1e3:g}) mm from `root_spacing` and `root_height` is not "
                           f"inside the body circle of radius {r * 1e3:g} mm (rule: 0 < "
                           "root_spacing/2 and |root| < width/2)")
    up = _ray_circle(v, np.array([math.cos(au), math.sin(au)]), r)      # upper flank meets body
    lo = _ray_circle(v, np.array([math.cos(al), -math.sin(al)]), r)     # lower flank meets body
    th_u, th_l = math.atan2(up[1], up[0]), math.atan2(lo[1], lo[0])
    step = math.radians(3.0)
    fillet = _fillet(lo, v, up, root_radius, math.radians(10.0))
    if np.linalg.norm(fillet[0] - lo) < 2 * root_radius or np.linalg.norm(fillet[-1] - up) < 2 * root_radius:
        raise ProfileError(f"contact_wire_ac120: `root_radius` = {root_radius * 1e3:g} mm leaves "
                           "no straight flank (rule: the rounding must end at least two radii "
                           "before the flank meets the body)")
    mirror = np.array([-1.0, 1.0])
    body = _arc((0.0, 0.0), r, math.pi - th_l, 2 * math.pi + th_l, step)       # left L → right L
    crown = _arc((0.0, 0.0), r, th_u, math.pi - th_u, step)
    rf = fillet                                  # right root, from the lower to the upper flank
    lf = (fillet * mirror)[::-1]                 # left root, from the upper to the lower flank
    # body arc | lower flank | root fillet | upper flank | crown | upper flank | fillet | lower
    # flank: corners where the flanks meet the circle; the fillets meet the flanks tangentially
    pieces = (body, np.vstack([lo, rf[0]]), rf, np.vstack([rf[-1], up]), crown,
              np.vstack([up * mirror, lf[0]]), lf, np.vstack([lf[-1], lo * mirror]))
    return Profile(name, _snap(pieces), width,
                   "EN 50149 AC-120 grooved contact wire (CTMH-120 type, Song et al. 2018 §3.3); "
                   "dimensions of a CT120 material table: A = B = 12.90 mm, groove roots 6.80 mm "
                   "apart, flanks 27 and 51 deg, root radius 0.40 mm; letter mapping and root "
                   "height (lower flank meets the body at the equator) chosen by ocsim",
                   "low to medium: the letter mapping of the table was not seen; area "
                   "121 mm2 against 120 mm2 nominal",
                   root_radius,
                   {"width_m": width, "height_m": height, "root_spacing_m": root_spacing,
                    "root_height_m": root_height, "upper_flank_deg": upper_flank_deg,
                    "lower_flank_deg": lower_flank_deg, "root_radius_m": root_radius})


def worn(base: Profile, wear_fraction: float) -> Profile:
    """``base`` with its bottom cut flat at ``wear_fraction`` [1] of its height (the flat a
    pantograph strip wears), the cut only through its lowest piece (a round bottom)."""
    if not 0.0 < wear_fraction < 0.5:
        raise ProfileError(f"worn: `wear_fraction` = {wear_fraction!r} must be in (0, 0.5) of "
                           "the height (rule: a flat through the round bottom)")
    p = base.polygon()
    z_cut = p[:, 1].min() + wear_fraction * np.ptp(p[:, 1])
    pieces_in = list(base.pieces)
    low = min(range(len(pieces_in)), key=lambda k: pieces_in[k][:, 1].min())
    if pieces_in[low][-1, 1] <= z_cut:        # the bottom is a piece's end: join it to the next
        nxt = (low + 1) % len(pieces_in)
        pieces_in[low] = np.vstack([pieces_in[low], pieces_in[nxt][1:]])
        del pieces_in[nxt]
        low = min(range(len(pieces_in)), key=lambda k: pieces_in[k][:, 1].min())
    if pieces_in[low][0, 1] <= z_cut and len(pieces_in) > 1:   # … or a piece's start
        prv = (low - 1) % len(pieces_in)
        pieces_in[prv] = np.vstack([pieces_in[prv], pieces_in[low][1:]])
        del pieces_in[low]
        low = min(range(len(pieces_in)), key=lambda k: pieces_in[k][:, 1].min())
    base_pieces = tuple(pieces_in)
    piece = base_pieces[low]
    if piece[0, 1] <= z_cut or piece[-1, 1] <= z_cut:
        raise ProfileError(f"worn: `wear_fraction` = {wear_fraction:g} cuts above the ends of "
                           f"the bottom piece of {base.name} (rule: the flat must lie within "
                           "its round bottom)")
    below = np.nonzero(piece[:, 1] <= z_cut)[0]
    i0, i1 = below[0], below[-1]
    a = _cross_z(piece[i0 - 1], piece[i0], z_cut)
    b = _cross_z(piece[i1], piece[i1 + 1], z_cut)
    first = np.vstack([piece[:i0], a])
    flat = np.vstack([a, b])
    last = np.vstack([b, piece[i1 + 1:]])
    pieces = base_pieces[:low] + (first, flat, last) + base_pieces[low + 1:]
    flat_len = float(b[0] - a[0])
    return Profile(f"{base.name}_worn{round(wear_fraction * 100):02d}", _snap(pieces),
                   base.reference, base.source + f"; bottom worn flat at {wear_fraction:g} of "
                   "the height (ocsim's parametrisation of strip wear)", base.confidence,
                   min(base.min_feature, flat_len / 4.0),
                   {**base.params, "wear_fraction": wear_fraction})


def _cross_z(p, q, z):
    t = (z - p[1]) / (q[1] - p[1])
    return np.array([p[0] + t * (q[0] - p[0]), z])


def iced(base: Profile, thickness: float, direction_deg: float = 180.0) -> Profile:
    """``base`` with a crescent of glaze ice of ``thickness`` [m] at its thickest, on the side at
    ``direction_deg`` [deg] from +y' counter-clockwise (180: the windward side of a wind blowing
    toward +y', the table's sense): the union of ``base`` and a circle of diameter
    ``base.extent[0]`` shifted by ``thickness`` that way (module docstring)."""
    _positive("thickness", thickness)
    w = base.extent[0]
    if thickness >= w:
        raise ProfileError(f"iced: `thickness` = {thickness * 1e3:g} mm must be below the "
                           f"wire's width {w * 1e3:g} mm (rule: a crescent, not a new body)")
    phi = math.radians(direction_deg)
    centre = np.array([math.cos(phi), math.sin(phi)]) * thickness
    r = w / 2.0
    poly = base.polygon()
    hits = _polygon_circle_hits(poly, centre, r)
    if len(hits) != 2:
        raise ProfileError(f"iced: the ice circle ({thickness * 1e3:g} mm toward "
                           f"{direction_deg:g} deg) crosses {base.name} {len(hits)} times "
                           "(rule: exactly twice, one crescent)")
    (i_out, x_out), (i_in, x_in) = _order_hits(hits, poly, centre, r)
    n = poly.shape[0]
    idx = [(i_out + 1 + k) % n for k in range((i_in - i_out) % n)]
    wire = np.vstack([x_out, poly[idx], x_in]) if idx else np.vstack([x_out, x_in])
    a0 = math.atan2(x_in[1] - centre[1], x_in[0] - centre[0])
    a1 = math.atan2(x_out[1] - centre[1], x_out[0] - centre[0])
    if a1 <= a0:
        a1 += 2 * math.pi
    ice = _arc(centre, r, a0, a1, math.radians(3.0))
    ice[0], ice[-1] = x_in, x_out
    return Profile(f"{base.name}_iced{round(thickness * 1e4):03d}", _snap((wire, ice)),
                   base.reference, base.source + f"; crescent glaze ice {thickness * 1e3:g} mm "
                   f"thick toward {direction_deg:g} deg (CIGRE TB 322, 2007: the thin "
                   "windward crescent of glaze ice; ocsim's offset-circle parametrisation)",
                   base.confidence + "; ice shape idealised", base.min_feature,
                   {**base.params, "ice_thickness_m": thickness, "ice_direction_deg": direction_deg})


def _polygon_circle_hits(poly, c, r):
    """(edge index, point) where the closed polygon's edges cross the circle (c, r)."""
    hits = []
    n = poly.shape[0]
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        d = q - p
        f = p - c
        a, b, cc = d @ d, 2 * f @ d, f @ f - r * r
        disc = b * b - 4 * a * cc
        if disc < 0:
            continue
        for t in sorted({(-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)}):
            if 0.0 <= t < 1.0:
                hits.append((i, p + t * d))
    return hits


def _order_hits(hits, poly, c, r):
    """The two crossings as (leaving the circle, entering it) along the polygon's direction."""
    (i0, x0), (i1, x1) = hits
    n = poly.shape[0]
    mid = poly[(i0 + 1) % n] if (i1 - i0) % n > 0 else 0.5 * (x0 + x1)
    if np.linalg.norm(mid - c) > r:      # the wire runs outside the ice from x0 to x1
        return (i0, x0), (i1, x1)
    return (i1, x1), (i0, x0)


def _positive(var, val):
    if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
        raise ProfileError(f"`{var}` = {val!r} must be a finite positive length in metres")


def _snap(pieces) -> tuple:
    """Make consecutive pieces share their end points exactly."""
    out = [np.array(p, dtype=float) for p in pieces]
    for k in range(len(out)):
        nxt = out[(k + 1) % len(out)]
        if np.linalg.norm(out[k][-1] - nxt[0]) < 1e-9:
            out[k][-1] = nxt[0]
    return tuple(out)


def check_profile(p: Profile) -> Profile:
    """``p`` if it is a closed, simple, counter-clockwise boundary of positive size; else a
    :class:`ProfileError` naming the variable, its value and the rule."""
    if not p.pieces:
        raise ProfileError(f"profile {p.name}: `pieces` is empty (rule: at least one piece)")
    for k, piece in enumerate(p.pieces):
        a = np.asarray(piece, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2 or not np.all(np.isfinite(a)):
            raise ProfileError(f"profile {p.name}: `pieces[{k}]` has shape {a.shape} (rule: "
                               "at least 2 finite (y', z) points in metres)")
        nxt = np.asarray(p.pieces[(k + 1) % len(p.pieces)], dtype=float)
        gap = float(np.linalg.norm(a[-1] - nxt[0]))
        if gap > CLOSE_TOL:
            what = "the last piece's end and the first piece's start" if k == len(p.pieces) - 1 \
                else f"the end of pieces[{k}] and the start of pieces[{k + 1}]"
            raise ProfileError(f"profile {p.name} does not close: {what} are {gap:.3g} m apart "
                               f"(rule: ≤ {CLOSE_TOL:g} m)")
    for var, val in (("reference", p.reference), ("min_feature", p.min_feature)):
        if not (math.isfinite(val) and val > 0):
            raise ProfileError(f"profile {p.name}: `{var}` = {val!r} m must be positive")
    poly = p.polygon()
    seg = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    if seg.min() < 1e-12:
        raise ProfileError(f"profile {p.name}: two consecutive points coincide at "
                           f"{poly[int(seg.argmin())].tolist()} m (rule: distinct points)")
    crossing = _self_intersection(poly)
    if crossing is not None:
        i, j = crossing
        raise ProfileError(f"profile {p.name} intersects itself: edge {i} near "
                           f"{poly[i].round(6).tolist()} m crosses edge {j} near "
                           f"{poly[j].round(6).tolist()} m (rule: a simple closed curve)")
    area = polygon_area(poly)
    if area <= 0:
        raise ProfileError(f"profile {p.name}: signed area {area:.3g} m² (rule: positive, the "
                           "boundary counter-clockwise)")
    return p


def _self_intersection(poly: np.ndarray):
    """(i, j) of the first pair of non-adjacent edges that cross, or None."""
    n = poly.shape[0]
    a, b = poly, np.roll(poly, -1, axis=0)
    for i in range(n):
        j = np.arange(i + 2, n)
        if i == 0:
            j = j[j != n - 1]
        if j.size == 0:
            continue
        p, r = a[i], b[i] - a[i]
        q, s = a[j], b[j] - a[j]
        den = r[0] * s[:, 1] - r[1] * s[:, 0]
        qp = q - p
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / den
            u = (qp[:, 0] * r[1] - qp[:, 1] * r[0]) / den
        hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        if hit.any():
            return i, int(j[np.argmax(hit)])
    return None


#: the named profiles `ocsim aero --profile` knows
PROFILES = ("contact_ac120", "messenger_round", "cylinder", "contact_ac120_worn", "contact_ac120_iced",
            "ellipse", "ellipse3")


def make_profile(name: str, wear_fraction: float = 0.2, ice_thickness: float = 3e-3,
                 diameter: float | None = None) -> Profile:
    """The named profile (:data:`PROFILES`): ``cylinder`` is a circle of ``diameter`` [m]
    (default 1 m, for validation), ``messenger_round`` one of ``diameter`` (default 14 mm),
    ``ellipse`` and ``ellipse3`` the 5:1 and 3:1 ellipses of chord 1 m (sign convention);
    the worn and iced wires use ``wear_fraction`` [1] and ``ice_thickness`` [m]."""
    if name == "contact_ac120":
        p = contact_wire_ac120()
    elif name == "messenger_round":
        p = circle(diameter or 0.014)
    elif name == "cylinder":
        p = circle(diameter or 1.0, name="cylinder")
    elif name == "contact_ac120_worn":
        p = worn(contact_wire_ac120(), wear_fraction)
    elif name == "contact_ac120_iced":
        p = iced(contact_wire_ac120(), ice_thickness)
    elif name == "ellipse":
        p = ellipse()
    elif name == "ellipse3":
        p = ellipse(1.0, 1.0 / 3.0, name="ellipse3")
    else:
        raise ProfileError(f"`--profile` = {name!r} must be one of {', '.join(PROFILES)}")
    return check_profile(p)
