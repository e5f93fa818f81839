"""The user-facing pantograph model: initialization in static contact, fixed-step RK4 with
sub-stepping, penalty contact, integer time counting.

Integrator: classical 4th-order Runge–Kutta on the first-order state y = [q, q̇] (q[0] is the
head displacement). Within one communication step of length h = n·Δt the wire height and
velocity are interpolated linearly between the previous input and the new one, and every RK4
stage sees the wire at its own time. So the coupled ODE is smooth inside each internal step
(kinks of the input fall on step boundaries) and the global error is O(Δt⁴) while the contact
state does not change; a contact transition inside an internal step lowers the local order
there (the force has a kink) but produces no spike: the wire never jumps.
"""

from __future__ import annotations

import math

import numpy as np

from . import ranges
from .bounds import WHOLE_MULTIPLE_RTOL, whole_multiple
from .contact import contact_force
from .errors import PantographError
from .lumped import SCALAR_SIZES, LumpedDynamics, matvec
from .multibody import MultibodyDynamics
from .parameters import PantographParams, ResolvedPantograph, resolve


class Pantograph:
    """One pantograph, built from :class:`PantographParams`.

    Life cycle: ``Pantograph(params)`` → :meth:`initialize` (static contact) → :meth:`step`
    repeatedly. The object holds only numbers and numpy arrays: it is deep-copyable and
    picklable, and a copy continues bit-identically (FMU state save/restore).
    """

    def __init__(self, params: PantographParams) -> None:
        if not isinstance(params, PantographParams):
            raise PantographError(
                f"`params` must be a PantographParams; got {type(params).__name__}")
        self.params = params
        self.resolved: ResolvedPantograph = resolve(params)
        if self.resolved.kind == "multibody":
            self.dynamics = MultibodyDynamics(self.resolved)
        else:
            self.dynamics = LumpedDynamics(self.resolved)
        n = self.dynamics.n_dof
        self.n_dof = n
        #: the lumped chains step in Python floats (:meth:`_advance_scalar`: the same bits as
        #: the numpy step, a fraction of its cost for a 4- or 6-long state), and so does the
        #: multibody frame (:meth:`_advance_multibody`); :meth:`_advance_numpy` is the
        #: reference they reproduce (``_scalar = False`` selects it)
        self._multibody = isinstance(self.dynamics, MultibodyDynamics)
        self._scalar = self._multibody or (isinstance(self.dynamics, LumpedDynamics)
                                           and 2 * n in SCALAR_SIZES)
        if self._scalar and not self._multibody:
            self._rows = self.dynamics.scalar_rows()
            self._force_vector = self.dynamics.force_vector.tolist()
        self.state = np.zeros(2 * n)
        self.n_steps = 0
        self.initialized = False
        self.head_equilibrium_z = math.nan
        self._wire_z = math.nan
        self._wire_vz = math.nan
        self._contact_force = 0.0
        self.nfev = 0           # effort counter: right-hand-side evaluations

    # ------------------------------------------------------------------ life cycle
    def initialize(self, wire_z: float, wire_vz: float = 0.0) -> None:
        """Put the pantograph in static equilibrium in contact with the wire at `wire_z` [m].

        The head sits at wire_z + F_s/k_c (F_s = static + aerodynamic force), every mass at
        rest, the contact force equals F_s, and time is reset to 0. `wire_vz` [m/s] is stored
        as the previous input for the interpolation of the first step.
        """
        _check_input("wire_z", wire_z, "m")
        _check_input("wire_vz", wire_vz, "m/s")
        r = self.resolved
        self.head_equilibrium_z = float(wire_z) + r.uplift_force / r.contact_stiffness
        self.state = np.zeros(2 * self.n_dof)
        self.n_steps = 0
        self._wire_z = float(wire_z)
        self._wire_vz = float(wire_vz)
        self._contact_force = self._force(self.state, self._wire_z, self._wire_vz)
        self.initialized = True

    def step(self, h: float, wire_z: float, wire_vz: float) -> None:
        """Advance exactly `h` [s] (an integer number of internal steps), the wire moving
        linearly from the previous input to (`wire_z`, `wire_vz`) over the step.

        On error the model is left unchanged (the step is computed on a copy).
        """
        if not self.initialized:
            raise PantographError("`step` called before `initialize`")
        _check_input("wire_z", wire_z, "m")
        _check_input("wire_vz", wire_vz, "m/s")
        n_sub = self.substeps(h)
        y = self._advance(self.state, n_sub, self._wire_z, float(wire_z),
                          self._wire_vz, float(wire_vz))
        if not all(map(math.isfinite, y.tolist())):
            raise PantographError(
                f"state became non-finite at t = {self.time + n_sub * self.resolved.time_step}"
                f" s (`time_step` = {self.resolved.time_step} s too large?)")
        self.state = y
        self.n_steps += n_sub
        self._wire_z = float(wire_z)
        self._wire_vz = float(wire_vz)
        self._contact_force = self._force(y, self._wire_z, self._wire_vz)

    def set_state(self, state) -> None:
        """Replace the state y = [q, q̇] (shape (2·n_dof,), displacements from the static
        equilibrium, head first; for the multibody q[2] = θ − θ_op [rad]). For tests that
        start on a known orbit; FMU state save/restore uses a deep copy of the whole object."""
        y = np.array(state, dtype=float)
        if y.shape != (2 * self.n_dof,):
            raise PantographError(
                f"`state` must have shape ({2 * self.n_dof},); got {y.shape}")
        if not np.all(np.isfinite(y)):
            raise PantographError("all components of `state` must be finite")
        if not self.initialized:
            raise PantographError("`set_state` called before `initialize`")
        self.state = y
        self._contact_force = self._force(y, self._wire_z, self._wire_vz)

    def substeps(self, h: float) -> int:
        """Number of internal steps in a communication step `h` [s]; PantographError if `h`
        is not a positive integer multiple of `time_step` (:func:`.bounds.whole_multiple`, the
        rule the master applies too)."""
        dt = self.resolved.time_step
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
            raise PantographError(f"communication step `h` = {h!r} s must be finite and > 0")
        ratio = h / dt
        n_sub = whole_multiple(ratio)
        if n_sub is None:
            raise PantographError(
                f"communication step `h` = {h!r} s must be an integer multiple of "
                f"`time_step` = {dt!r} s (h/time_step = {ratio!r}, relative tolerance "
                f"{WHOLE_MULTIPLE_RTOL:g})")
        return n_sub

    # ------------------------------------------------------------------ outputs
    @property
    def time(self) -> float:
        """[s] n_steps·time_step (integer count, never accumulated)."""
        return self.n_steps * self.resolved.time_step

    @property
    def contact_force(self) -> float:
        """[N] upward force of the head on the wire at the end of the last step, ≥ 0."""
        return self._contact_force

    @property
    def in_contact(self) -> bool:
        """True when the contact force is > 0."""
        return self._contact_force > 0.0

    @property
    def x(self) -> float:
        """[m] position along the track, x0 + speed·t."""
        return self.resolved.x0 + self.resolved.speed * self.time

    @property
    def head_z(self) -> float:
        """[m] height of the head (collector strip)."""
        return self.head_equilibrium_z + float(self.state[0])

    @property
    def head_vz(self) -> float:
        """[m/s] vertical velocity of the head."""
        return float(self.state[self.n_dof])

    def force_against(self, wire_z: float, wire_vz: float) -> float:
        """[N] contact force of the current state against a wire at `wire_z` [m] moving at
        `wire_vz` [m/s] (the state is not changed): the direct feedthrough of the FMU."""
        if not self.initialized:
            raise PantographError("`force_against` called before `initialize`")
        _check_input("wire_z", wire_z, "m")
        _check_input("wire_vz", wire_vz, "m/s")
        return self._force(self.state, float(wire_z), float(wire_vz))

    def outputs(self) -> dict:
        """The FMU outputs by FMI name."""
        return {"contact_force": self.contact_force, "x": self.x, "head_z": self.head_z,
                "head_vz": self.head_vz, "in_contact": self.in_contact}

    # ------------------------------------------------------------------ numerics
    def _force(self, y, wire_z: float, wire_vz: float) -> float:
        r = self.resolved
        penetration = (self.head_equilibrium_z - wire_z) + y[0]
        return contact_force(penetration, y[self.n_dof] - wire_vz, r.contact_stiffness,
                             r.contact_damping)

    def _rhs(self, y, wire_z, wire_vz):
        self.nfev += 1
        return self.dynamics.derivative(y, self._force(y, wire_z, wire_vz))

    def _advance(self, y, n_sub, z0, z1, v0, v1):
        if self._scalar:
            if self._multibody:
                return self._advance_multibody(y, n_sub, z0, z1, v0, v1)
            if self.n_dof == 2:
                return self._advance_two_masses(y, n_sub, z0, z1, v0, v1)
            return self._advance_scalar(y, n_sub, z0, z1, v0, v1)
        return self._advance_numpy(y, n_sub, z0, z1, v0, v1)

    def _advance_two_masses(self, y, n_sub, z0, z1, v0, v1):
        """:meth:`_advance_scalar` written out for the 2-mass chain (state of 4): the same
        operations in the same order, a third of its cost."""
        dt = self.resolved.time_step
        half = 0.5 * dt
        sixth = dt / 6.0
        r = self.resolved
        (a00, a01, a02, a03), (a10, a11, a12, a13), (a20, a21, a22, a23), \
            (a30, a31, a32, a33) = self._rows
        f0, f1, f2, f3 = self._force_vector
        head_eq, k_c, c_c = self.head_equilibrium_z, r.contact_stiffness, r.contact_damping
        uplift = self.dynamics.uplift_force

        def rhs(u0, u1, u2, u3, wire_z, wire_vz):
            s = contact_force((head_eq - wire_z) + u0, u2 - wire_vz, k_c, c_c) - uplift
            return (((a00 * u0 + a02 * u2) + (a01 * u1 + a03 * u3)) + f0 * s,
                    ((a10 * u0 + a12 * u2) + (a11 * u1 + a13 * u3)) + f1 * s,
                    ((a20 * u0 + a22 * u2) + (a21 * u1 + a23 * u3)) + f2 * s,
                    ((a30 * u0 + a32 * u2) + (a31 * u1 + a33 * u3)) + f3 * s)

        y0, y1, y2, y3 = y.tolist()
        for j in range(n_sub):
            za, zm, zb, va, vm, vb = _stage_wire(j, n_sub, z0, z1, v0, v1)
            p0, p1, p2, p3 = rhs(y0, y1, y2, y3, za, va)
            q0, q1, q2, q3 = rhs(y0 + half * p0, y1 + half * p1, y2 + half * p2,
                                 y3 + half * p3, zm, vm)
            r0, r1, r2, r3 = rhs(y0 + half * q0, y1 + half * q1, y2 + half * q2,
                                 y3 + half * q3, zm, vm)
            s0, s1, s2, s3 = rhs(y0 + dt * r0, y1 + dt * r1, y2 + dt * r2, y3 + dt * r3, zb, vb)
            y0 = y0 + sixth * (((p0 + 2.0 * q0) + 2.0 * r0) + s0)
            y1 = y1 + sixth * (((p1 + 2.0 * q1) + 2.0 * r1) + s1)
            y2 = y2 + sixth * (((p2 + 2.0 * q2) + 2.0 * r2) + s2)
            y3 = y3 + sixth * (((p3 + 2.0 * q3) + 2.0 * r3) + s3)
        self.nfev += 4 * n_sub
        return np.array((y0, y1, y2, y3))

    def _advance_multibody(self, y, n_sub, z0, z1, v0, v1):
        """:meth:`_advance_numpy` for the multibody frame in Python floats: the same RK4
        operations element by element, :meth:`MultibodyDynamics.scalar_derivative` for
        :meth:`MultibodyDynamics.derivative`: the same bits, ≈ 1/8 of the cost."""
        dt = self.resolved.time_step
        half = 0.5 * dt
        sixth = dt / 6.0
        r = self.resolved
        head_eq, k_c, c_c = self.head_equilibrium_z, r.contact_stiffness, r.contact_damping
        deriv = self.dynamics.scalar_derivative()

        def rhs(u0, u1, u2, u3, u4, u5, wire_z, wire_vz):
            # MultibodyDynamics.derivative(y, _force(y, wire_z, wire_vz))
            return deriv(u0, u1, u2, u3, u4, u5,
                         contact_force((head_eq - wire_z) + u0, u3 - wire_vz, k_c, c_c))

        y0, y1, y2, y3, y4, y5 = y.tolist()
        for j in range(n_sub):
            za, zm, zb, va, vm, vb = _stage_wire(j, n_sub, z0, z1, v0, v1)
            p0, p1, p2, p3, p4, p5 = rhs(y0, y1, y2, y3, y4, y5, za, va)
            q0, q1, q2, q3, q4, q5 = rhs(y0 + half * p0, y1 + half * p1, y2 + half * p2,
                                         y3 + half * p3, y4 + half * p4, y5 + half * p5, zm, vm)
            r0, r1, r2, r3, r4, r5 = rhs(y0 + half * q0, y1 + half * q1, y2 + half * q2,
                                         y3 + half * q3, y4 + half * q4, y5 + half * q5, zm, vm)
            s0, s1, s2, s3, s4, s5 = rhs(y0 + dt * r0, y1 + dt * r1, y2 + dt * r2,
                                         y3 + dt * r3, y4 + dt * r4, y5 + dt * r5, zb, vb)
            y0 = y0 + sixth * (((p0 + 2.0 * q0) + 2.0 * r0) + s0)
            y1 = y1 + sixth * (((p1 + 2.0 * q1) + 2.0 * r1) + s1)
            y2 = y2 + sixth * (((p2 + 2.0 * q2) + 2.0 * r2) + s2)
            y3 = y3 + sixth * (((p3 + 2.0 * q3) + 2.0 * r3) + s3)
            y4 = y4 + sixth * (((p4 + 2.0 * q4) + 2.0 * r4) + s4)
            y5 = y5 + sixth * (((p5 + 2.0 * q5) + 2.0 * r5) + s5)
            self.nfev += 4
        return np.array((y0, y1, y2, y3, y4, y5))

    def _advance_scalar(self, y, n_sub, z0, z1, v0, v1):
        """:meth:`_advance_numpy` in Python floats, operation for operation (element-wise
        products and sums in the same order, :func:`~.lumped.matvec` for ``matrix @ y``):
        the same bits (``tests/unit/test_pantograph_fast_step.py``)."""
        dt = self.resolved.time_step
        half = 0.5 * dt
        sixth = dt / 6.0
        r = self.resolved
        rows, fv, n = self._rows, self._force_vector, self.n_dof
        head_eq, k_c, c_c = self.head_equilibrium_z, r.contact_stiffness, r.contact_damping
        uplift = self.dynamics.uplift_force

        def rhs(y, wire_z, wire_vz):
            # LumpedDynamics.derivative(y, _force(y, wire_z, wire_vz))
            s = contact_force((head_eq - wire_z) + y[0], y[n] - wire_vz, k_c, c_c) - uplift
            return [a + f * s for a, f in zip(matvec(rows, y), fv)]

        y = y.tolist()
        for j in range(n_sub):
            za, zm, zb, va, vm, vb = _stage_wire(j, n_sub, z0, z1, v0, v1)
            k1 = rhs(y, za, va)
            k2 = rhs([a + half * b for a, b in zip(y, k1)], zm, vm)
            k3 = rhs([a + half * b for a, b in zip(y, k2)], zm, vm)
            k4 = rhs([a + dt * b for a, b in zip(y, k3)], zb, vb)
            y = [a + sixth * (((b1 + 2.0 * b2) + 2.0 * b3) + b4)
                 for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
        self.nfev += 4 * n_sub
        return np.array(y)

    def _advance_numpy(self, y, n_sub, z0, z1, v0, v1):
        dt = self.resolved.time_step
        half = 0.5 * dt
        sixth = dt / 6.0
        rhs = self._rhs
        for j in range(n_sub):
            za, zm, zb, va, vm, vb = _stage_wire(j, n_sub, z0, z1, v0, v1)
            k1 = rhs(y, za, va)
            k2 = rhs(y + half * k1, zm, vm)
            k3 = rhs(y + half * k2, zm, vm)
            k4 = rhs(y + dt * k3, zb, vb)
            y = y + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return y


def _stage_wire(j: int, n_sub: int, z0: float, z1: float, v0: float, v1: float) -> tuple:
    """[m, m, m, m/s, m/s, m/s] the wire's height and velocity at the start, middle and end of
    internal step ``j`` of ``n_sub``, interpolated linearly over the communication step from
    (``z0``, ``v0``) to (``z1``, ``v1``): (1−s)·a + s·b, exact at s = 0 and s = 1."""
    sa, sm, sb = j / n_sub, (j + 0.5) / n_sub, (j + 1) / n_sub
    return ((1 - sa) * z0 + sa * z1, (1 - sm) * z0 + sm * z1, (1 - sb) * z0 + sb * z1,
            (1 - sa) * v0 + sa * v1, (1 - sm) * v0 + sm * v1, (1 - sb) * v0 + sb * v1)


def _check_input(name: str, value, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise PantographError(f"input `{name}` = {value!r} must be a real number [{unit}]")
    if not math.isfinite(value):
        raise PantographError(f"input `{name}` must be finite, got {float(value)!r} {unit}")
    ranges.check_input(name, value, unit)
