"""Planar multibody model of a DSA-type single-arm pantograph frame plus a two-stage head
suspension (preset ``dsa380-multibody``).

Geometry [C] (no published DSA380 geometry was found, REFERENCE-DATA §2): x forward, z up,
origin O at the lower-arm pivot on the base frame.

- lower arm O→A, length a, angle θ from the horizontal (the generalised coordinate);
- upper arm B→C pivoting at the elbow A, unit vector u(φ) = (cos φ, sin φ) from A to the apex
  C = A + b·u; it extends behind the elbow to B = A − e_B·u;
- lower guide (push) rod D→B of length d from the base point D: the four-bar O-A-B-D fixes
  φ(θ) and makes the apex C travel almost vertically (the dimensions below were fitted so that
  C_x varies by 7.2 mm over the working range 8°–40°);
- head-levelling linkage: a balance rod parallel to the lower arm keeps the elbow bracket at a
  fixed orientation (parallelogram), a second balance rod parallel to the upper arm keeps the
  head bracket at that orientation (second parallelogram), so the head stays level and only
  translates with C;
- head suspension: pan head m2 on spring/damper k2, c2 above the head bracket, collector strips
  m1 on k1, c1 above the pan head; both guided vertically, moving horizontally with C.

Lagrangian, generalised coordinates q = (u1, u2, θ − θ_op) (head displacement first, as in the
lumped chain). Kinetic energy T = ½ M_θ(θ) θ̇² + ½ m2 u̇2² + ½ m1 u̇1², with
M_θ(θ) = s·Σ_bodies M_b(θ) + (m1 + m2)·C_x'(θ)², where a uniform rod p→q of mass m contributes
(m/3)(|p'|² + p'·q' + |q'|²) (exact kinetic energy of a rigid uniform rod from its end
velocities), a point mass at P contributes m|P'|², and ' is d/dθ. Equations:

    m1 ü1 = P1 − F_c
    m2 ü2 = P2 − P1
    M_θ θ̈ + ½ M_θ'(θ) θ̇² = (F_s − P2)·C_z'(θ) − c_θ θ̇ − k_θ (θ − θ_op)

P1 = F_s − k1(u1 − u2) − c1(u̇1 − u̇2), P2 = F_s − k2(u2 − ΔC_z) − c2(u̇2 − C_z' θ̇) are the
compressive suspension forces (preloaded by F_s), ΔC_z = C_z(θ) − C_z(θ_op). The actuator
(air spring and cam) is idealised as a constant vertical force F_s at the apex, i.e. the
generalised force F_s·C_z'(θ); this is what a pantograph cam is designed to give (constant
static force over the working range). As for the lumped models, gravity is taken as balanced
in the static equilibrium (the static force is the net uplift).

Tuning to the 3-mass ``dsa380`` model [C]: the body masses below are scaled by one factor s so
that the frame's equivalent mass at the apex at the design angle, M_θ/C_z'², equals mass[3];
k_θ = k3·C_z'², c_θ = c3·C_z'² at the design angle. The linearisation at the design angle then
has exactly the 3-mass model's matrices; away from it, M_θ(θ)/C_z'(θ)² and the spring/damper
mapping change with the configuration (README, figure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError


@dataclass(frozen=True)
class FrameGeometry:
    """Dimensions [m], angles [rad] and unscaled body masses [kg] of the frame [C]."""

    lower_arm: float = 1.55                  # a, O→A
    upper_arm: float = 1.80                  # b, A→C
    upper_arm_tail: float = 0.155            # e_B, A→B (behind the elbow)
    guide_rod_base: tuple = (0.311, -0.085)  # D (x, z) relative to O
    guide_rod: float = 1.371                 # d, D→B
    design_angle: float = math.radians(16.0)  # θ at the design working height
    working_range: tuple = (math.radians(8.0), math.radians(40.0))
    # unscaled masses of the frame bodies; only their ratios matter (scaled to mass[3])
    body_mass: dict = field(default_factory=lambda: {
        "lower_arm": 12.0, "lower_balance_rod": 2.0, "elbow_bracket": 2.0,
        "upper_arm": 7.0, "guide_rod": 2.5, "upper_balance_rod": 1.5, "head_bracket": 1.5,
    })


DSA_FRAME = FrameGeometry()


def frame_kinematics(theta: float, g: FrameGeometry = DSA_FRAME) -> dict:
    """Positions of the frame points and their first/second derivatives with respect to θ.

    Parameters
    ----------
    theta : float, [rad] lower-arm angle from the horizontal
    g : FrameGeometry

    Returns
    -------
    dict of floats: phi, dphi, ddphi [rad, -, 1/rad]; for P in A, B, C: P (x, z) [m],
    dP = dP/dθ [m/rad], ddP [m/rad²] as 2-tuples.

    Four-bar closure |B − D| = d with B = A − e_B·u(φ); differentiating w·w = d² (w = B − D)
    once and twice gives φ' = w·A' / (e_B w·u⊥) and
    φ'' = (|B'|² + w·(A'' + e_B u φ'²)) / (e_B w·u⊥), u⊥ = du/dφ.
    """
    (phi, dphi, ddphi, ax, az, dax, daz, ddax, ddaz, bx, bz, dbx, dbz, ddbx, ddbz,
     cx, cz, dcx, dcz, ddcx, ddcz) = _frame_points(theta, g.lower_arm, g.upper_arm,
                                                   g.upper_arm_tail, *g.guide_rod_base,
                                                   g.guide_rod)
    return {"phi": phi, "dphi": dphi, "ddphi": ddphi,
            "A": (ax, az), "dA": (dax, daz), "ddA": (ddax, ddaz),
            "B": (bx, bz), "dB": (dbx, dbz), "ddB": (ddbx, ddbz),
            "C": (cx, cz), "dC": (dcx, dcz), "ddC": (ddcx, ddcz)}


def _frame_points(theta, a, b, e, dx, dz, d):
    """:func:`frame_kinematics`'s values as one tuple of floats (phi, dphi, ddphi, then A, A',
    A'', B, B', B'', C, C', C'' as x, z pairs) from the dimensions a, b, e_B, D = (dx, dz), d
    [m]: the one place of these formulas, for the dict and for the pantograph's float step
    (:meth:`MultibodyDynamics.scalar_derivative`)."""
    ct, st = math.cos(theta), math.sin(theta)
    ax, az = a * ct, a * st
    dax, daz = -a * st, a * ct
    ddax, ddaz = -ax, -az
    px, pz = ax - dx, az - dz
    rho = math.hypot(px, pz)
    ratio = (rho * rho + e * e - d ** 2) / (2.0 * e * rho)
    if not -1.0 < ratio < 1.0:
        raise ParameterError(
            f"frame angle θ = {math.degrees(theta):.3f} deg is outside the reach of the "
            "guide-rod linkage (four-bar cannot close)")
    phi = math.atan2(pz, px) + math.acos(ratio)
    ux, uz = math.cos(phi), math.sin(phi)
    nx, nz = -uz, ux                                   # u⊥
    bx, bz = ax - e * ux, az - e * uz
    wx, wz = bx - dx, bz - dz
    wn = e * (wx * nx + wz * nz)
    dphi = (wx * dax + wz * daz) / wn
    dbx, dbz = dax - e * nx * dphi, daz - e * nz * dphi
    ddphi = (dbx * dbx + dbz * dbz
             + wx * (ddax + e * ux * dphi * dphi) + wz * (ddaz + e * uz * dphi * dphi)) / wn
    ddbx = ddax + e * ux * dphi * dphi - e * nx * ddphi
    ddbz = ddaz + e * uz * dphi * dphi - e * nz * ddphi
    cx, cz = ax + b * ux, az + b * uz
    dcx, dcz = dax + b * nx * dphi, daz + b * nz * dphi
    ddcx = ddax - b * ux * dphi * dphi + b * nx * ddphi
    ddcz = ddaz - b * uz * dphi * dphi + b * nz * ddphi
    return (phi, dphi, ddphi, ax, az, dax, daz, ddax, ddaz, bx, bz, dbx, dbz, ddbx, ddbz,
            cx, cz, dcx, dcz, ddcx, ddcz)


def _dot(p, q) -> float:
    return p[0] * q[0] + p[1] * q[1]


def _rod(m, dp, ddp, dq, ddq):
    """(M, dM/dθ) of a uniform rod with end-point velocities p'θ̇, q'θ̇."""
    inertia = m / 3.0 * (_dot(dp, dp) + _dot(dp, dq) + _dot(dq, dq))
    slope = m / 3.0 * (2.0 * _dot(dp, ddp) + _dot(ddp, dq) + _dot(dp, ddq) + 2.0 * _dot(dq, ddq))
    return inertia, slope


def frame_inertia(theta: float, g: FrameGeometry = DSA_FRAME, scale: float = 1.0,
                  kin: dict | None = None) -> tuple[float, float]:
    """Generalised inertia of the frame bodies about θ and its θ-derivative.

    Returns (M_f [kg·m²], dM_f/dθ [kg·m²/rad]) for the body masses of `g` times `scale`.
    """
    k = frame_kinematics(theta, g) if kin is None else kin
    zero = (0.0, 0.0)
    m = g.body_mass
    dA, ddA, dB, ddB, dC, ddC = k["dA"], k["ddA"], k["dB"], k["ddB"], k["dC"], k["ddC"]
    parts = [
        _rod(m["lower_arm"] + m["lower_balance_rod"], zero, zero, dA, ddA),   # O→A and its parallel
        _rod(m["upper_arm"], dB, ddB, dC, ddC),
        _rod(m["guide_rod"], zero, zero, dB, ddB),                           # D fixed
        _rod(m["upper_balance_rod"], dA, ddA, dC, ddC),                      # parallel to A→C
        (m["elbow_bracket"] * _dot(dA, dA), 2.0 * m["elbow_bracket"] * _dot(dA, ddA)),
        (m["head_bracket"] * _dot(dC, dC), 2.0 * m["head_bracket"] * _dot(dC, ddC)),
    ]
    return scale * sum(p[0] for p in parts), scale * sum(p[1] for p in parts)


class MultibodyDynamics:
    """First-order dynamics of the multibody pantograph, y = [u1, u2, θ−θ_op, u̇1, u̇2, θ̇]."""

    n_dof = 3

    def __init__(self, resolved, geometry: FrameGeometry = DSA_FRAME,
                 operating_angle: float | None = None) -> None:
        self.geometry = geometry
        m1, m2, m3 = resolved.mass
        k1, k2, k3 = resolved.stiffness
        c1, c2, c3 = resolved.damping
        self.m1, self.m2, self.k1, self.k2, self.c1, self.c2 = m1, m2, k1, k2, c1, c2
        self.uplift_force = resolved.uplift_force
        design = frame_kinematics(geometry.design_angle, geometry)
        dcx, dcz = design["dC"]
        unscaled, _ = frame_inertia(geometry.design_angle, geometry, 1.0, design)
        head_part = (m1 + m2) * dcx * dcx
        target = m3 * dcz * dcz
        if target <= head_part:
            raise ParameterError(
                f"`mass[3]` = {m3!r} kg is below the horizontal-inertia share of the head "
                f"masses at the design height ({head_part / dcz ** 2:.4g} kg): the frame "
                "bodies would need a negative mass")
        self.mass_scale = (target - head_part) / unscaled
        self.frame_stiffness = k3 * dcz * dcz     # k_θ [N·m/rad]
        self.frame_damping = c3 * dcz * dcz       # c_θ [N·m·s/rad]
        self.operating_angle = (geometry.design_angle if operating_angle is None
                                else float(operating_angle))
        self.apex_z0 = frame_kinematics(self.operating_angle, geometry)["C"][1]

    def body_masses(self) -> dict:
        """[kg] the scaled masses of the frame bodies."""
        return {k: v * self.mass_scale for k, v in self.geometry.body_mass.items()}

    def equivalent_mass(self, theta: float) -> float:
        """[kg] frame's equivalent mass at the apex, M_θ(θ)/C_z'(θ)²."""
        kin = frame_kinematics(theta, self.geometry)
        inertia, _ = frame_inertia(theta, self.geometry, self.mass_scale, kin)
        dcx, dcz = kin["dC"]
        return (inertia + (self.m1 + self.m2) * dcx * dcx) / (dcz * dcz)

    def frame_angle(self, y) -> float:
        """[rad] θ for state y."""
        return self.operating_angle + float(y[2])

    def derivative(self, y, contact: float) -> np.ndarray:
        u1, u2, dth, v1, v2, om = (float(v) for v in y)
        theta = self.operating_angle + dth
        kin = frame_kinematics(theta, self.geometry)
        inertia, slope = frame_inertia(theta, self.geometry, self.mass_scale, kin)
        dcx, dcz = kin["dC"]
        ddcx = kin["ddC"][0]
        mh = self.m1 + self.m2
        inertia += mh * dcx * dcx
        slope += 2.0 * mh * dcx * ddcx
        fs = self.uplift_force
        p1 = fs - self.k1 * (u1 - u2) - self.c1 * (v1 - v2)
        p2 = fs - self.k2 * (u2 - (kin["C"][1] - self.apex_z0)) - self.c2 * (v2 - dcz * om)
        q_theta = ((fs - p2) * dcz - self.frame_damping * om - self.frame_stiffness * dth
                   - 0.5 * slope * om * om)
        return np.array([v1, v2, om, (p1 - contact) / self.m1, (p2 - p1) / self.m2,
                         q_theta / inertia])

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_scalar_f", None)          # a closure: rebuilt on demand, not pickled
        return state

    def scalar_derivative(self):
        """:meth:`derivative` as a function of Python floats, ``f(u1, u2, dth, v1, v2, om,
        contact) -> 6-tuple``, for the pantograph's float step (``Pantograph._advance_
        multibody``): :func:`frame_kinematics`, :func:`frame_inertia` and :meth:`derivative`
        written out with the same operations in the same order (no dict, no tuples, no numpy
        array), so it gives the same bits (``tests/unit/test_pantograph_fast_step.py``). The
        constants are the same expressions of the geometry evaluated once; the function is
        built once per object (not pickled or deep-copied: rebuilt after)."""
        f = self.__dict__.get("_scalar_f")
        if f is None:
            f = self._scalar_f = self._build_scalar_derivative()
        return f

    def _build_scalar_derivative(self):
        g = self.geometry
        a, b, e = g.lower_arm, g.upper_arm, g.upper_arm_tail
        dx, dz = g.guide_rod_base
        d = g.guide_rod
        m = g.body_mass
        m_low = m["lower_arm"] + m["lower_balance_rod"]
        m_up, m_guide, m_bal = m["upper_arm"], m["guide_rod"], m["upper_balance_rod"]
        m_eb, m_hb = m["elbow_bracket"], m["head_bracket"]
        m_eb2, m_hb2 = 2.0 * m_eb, 2.0 * m_hb
        scale = self.mass_scale
        mh = self.m1 + self.m2
        mh2 = 2.0 * mh
        m1, m2, k1, k2, c1, c2 = self.m1, self.m2, self.k1, self.k2, self.c1, self.c2
        fs, z0, op = self.uplift_force, self.apex_z0, self.operating_angle
        f_damp, f_stiff = self.frame_damping, self.frame_stiffness
        points = _frame_points

        def f(u1, u2, dth, v1, v2, om, contact):
            theta = op + dth
            (_, _, _, _, _, dax, daz, ddax, ddaz, _, _, dbx, dbz, ddbx, ddbz,
             _, cz, dcx, dcz, ddcx, ddcz) = points(theta, a, b, e, dx, dz, d)
            # frame_inertia: _rod(m, p', p'', q', q'') = ((m/3)(p'·p' + p'·q' + q'·q'),
            # (m/3)(2 p'·p'' + p''·q' + p'·q'' + 2 q'·q'')) of each rod with its products
            # (zero for the fixed ends O and D: 0·x kept, it can be −0), the two point masses,
            # summed in its order as sum() does (from 0)
            aa, cc, bb = dax * dax + daz * daz, dcx * dcx + dcz * dcz, dbx * dbx + dbz * dbz
            aad, ccd, bbd = dax * ddax + daz * ddaz, dcx * ddcx + dcz * ddcz, dbx * ddbx + dbz * ddbz
            z_a = 0.0 * dax + 0.0 * daz                  # _dot(zero, A'), ±0
            z_ad = 0.0 * ddax + 0.0 * ddaz
            z_b = 0.0 * dbx + 0.0 * dbz
            z_bd = 0.0 * ddbx + 0.0 * ddbz
            inertia = scale * (
                0.0 + m_low / 3.0 * ((0.0 + z_a) + aa)
                + m_up / 3.0 * ((bb + (dbx * dcx + dbz * dcz)) + cc)
                + m_guide / 3.0 * ((0.0 + z_b) + bb)
                + m_bal / 3.0 * ((aa + (dax * dcx + daz * dcz)) + cc)
                + m_eb * aa + m_hb * cc)
            slope = scale * (
                0.0 + m_low / 3.0 * (((2.0 * 0.0 + z_a) + z_ad) + 2.0 * aad)
                + m_up / 3.0 * (((2.0 * bbd + (ddbx * dcx + ddbz * dcz))
                                 + (dbx * ddcx + dbz * ddcz)) + 2.0 * ccd)
                + m_guide / 3.0 * (((2.0 * 0.0 + z_b) + z_bd) + 2.0 * bbd)
                + m_bal / 3.0 * (((2.0 * aad + (ddax * dcx + ddaz * dcz))
                                  + (dax * ddcx + daz * ddcz)) + 2.0 * ccd)
                + m_eb2 * aad + m_hb2 * ccd)
            # derivative
            inertia += mh * dcx * dcx
            slope += mh2 * dcx * ddcx
            p1 = fs - k1 * (u1 - u2) - c1 * (v1 - v2)
            p2 = fs - k2 * (u2 - (cz - z0)) - c2 * (v2 - dcz * om)
            q_theta = ((fs - p2) * dcz - f_damp * om - f_stiff * dth - 0.5 * slope * om * om)
            return v1, v2, om, (p1 - contact) / m1, (p2 - p1) / m2, q_theta / inertia

        return f

    def linear_system(self, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of the linearisation at the equilibrium, by central differences of
        :meth:`derivative` (the code actually integrated); b is the input of an upward head
        force. Truncation error O(eps²) relative."""
        n = 2 * self.n_dof
        y0 = np.zeros(n)
        fs = self.uplift_force
        matrix = np.empty((n, n))
        for j in range(n):
            dy = np.zeros(n)
            dy[j] = eps
            matrix[:, j] = (self.derivative(y0 + dy, fs) - self.derivative(y0 - dy, fs)) / (2 * eps)
        df = eps * max(1.0, fs)
        b = -(self.derivative(y0, fs + df) - self.derivative(y0, fs - df)) / (2 * df)
        return matrix, b
