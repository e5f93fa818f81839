"""The catenary model: what the FMU slave drives.

``CatenaryModel(params, build)`` meshes, form-finds, builds the finite element model and
factorises its effective matrix; ``step(h, contact_force, pantograph_x, wind_v)`` advances
exactly ``h`` seconds with the fixed internal step; getters return the outputs as arrays.
The object is deep-copyable and picklable, and a copy continues bit-identically (the banded
Cholesky factor is a plain array that travels with the state).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .elements import shape_weights
from .errors import CatenaryError, ConvergenceError, InputError, ParameterError
from .formfinding import FormFound, build_structure, form_find, wind_points
from .integrator import Dynamics
from . import ranges
from .bounds import WHOLE_MULTIPLE_RTOL, whole_multiple
from .linear_dynamics import LinearDynamics
from .parameters import CatenaryBuild, CatenaryParams


#: the ranges of the wind and contact-force inputs (:data:`.ranges.INPUT_RANGES`; the wind's
#: symmetric, |v| <= high)
_WIND_RANGE = ranges.INPUT_RANGES["wind_v"]
_FORCE_RANGE = ranges.INPUT_RANGES["contact_force"]


class _HeldWind:
    """The type of :data:`HELD_WIND` (one instance; its repr names it)."""

    def __repr__(self) -> str:
        return "HELD_WIND"


#: ``wind_v`` of :meth:`CatenaryModel.step` meaning "the wind of this model's last step": the
#: array that step took (checked then, and its wind at the elements interpolated then) is
#: used again, neither checked nor interpolated a second time: the same numbers, so the same
#: bits. For a master that holds a slower wind between its updates (the FMU passes it when
#: no wind input was set since its last step).
HELD_WIND = _HeldWind()


def substeps(h: float, time_step: float) -> int:
    """The number of internal steps of ``time_step`` [s] in a communication step ``h`` [s];
    InputError naming ``h``, its value and the rule unless ``h`` is a positive integer multiple
    of ``time_step`` (:func:`.bounds.whole_multiple`, the rule the master applies too)."""
    if not (isinstance(h, (int, float, np.floating)) and math.isfinite(h) and h > 0.0):
        raise InputError(f"communication step `h` = {h!r} s must be finite and > 0")
    ratio = h / time_step
    n = whole_multiple(ratio)
    if n is None:
        raise InputError(f"communication step `h` = {h!r} s must be an integer multiple of "
                         f"`time_step` = {time_step!r} s (h/time_step = {ratio!r}, relative "
                         f"tolerance {WHOLE_MULTIPLE_RTOL:g})")
    return n


def cable_mass(structure, params: CatenaryParams) -> np.ndarray:
    """[kg] mass m_e·l_e of every cable element of the catenary structure (interleaved:
    even cables contact wire, odd messenger), shape (n_cable,)."""
    nc = structure.n_cable
    x = structure.x0.reshape(-1, 3)
    length = np.linalg.norm(x[structure.elem_b[:nc]] - x[structure.elem_a[:nc]], axis=1)
    per_length = np.where(np.arange(nc) % 2 == 0, params.contact_mass, params.messenger_mass)
    return per_length * length


class CatenaryModel:
    """Nonlinear 3D finite element catenary (seed §2, §3.2) with moving contact forces and wind.

    Inputs (held constant over a ``step``): ``contact_force`` (K,) [N] upward on the contact
    wire at ``pantograph_x`` (K,) [m]; ``wind_v`` (N, 3) [m/s] total wind velocity at the N = 2W
    wind points (0…W−1 contact wire, W…2W−1 messenger, at X = span_length·k/P), or None.
    """

    def __init__(self, params: CatenaryParams | None = None, build: CatenaryBuild | None = None):
        self.params = params if params is not None else CatenaryParams()
        self.build = build if build is not None else CatenaryBuild()
        p, b = self.params, self.build
        if len(p.dropper_x) != b.droppers_per_span:
            raise ParameterError(
                f"`dropper_x` has {len(p.dropper_x)} entries but the build has "
                f"`droppers_per_span` = {b.droppers_per_span}")
        ranges.check_model_size(p, b)            # refuse before allocating
        self.formfound: FormFound = form_find(p, b)
        self.structure = build_structure(p, b, self.formfound)
        if p.solver == "fast":
            self.dynamics = LinearDynamics(
                self.structure, cable_mass(self.structure, p), p.time_step, p.rayleigh_alpha,
                p.rayleigh_beta, p.hht_alpha, p.newton_tolerance, p.newton_max_iterations,
                kernel=p.kernel, pseudo_force=p.pseudo_force,
                pseudo_force_tolerance=p.pseudo_force_tolerance)
        else:
            self.dynamics = Dynamics(self.structure, p.time_step, p.rayleigh_alpha,
                                     p.rayleigh_beta, p.hht_alpha, p.newton_tolerance,
                                     p.newton_max_iterations, p.full_newton)
        mesh = self.formfound.mesh
        self.x_nodes = mesh.x.copy()
        self._x_list = self.x_nodes.tolist()
        self.n_x = mesh.x.size
        n_x = self.n_x
        self._ic = 2 * np.arange(n_x)
        self._im = self._ic + 1
        self.line_length = b.spans * p.span_length
        self.x_points = wind_points(p, b)[:b.wire_points, 0]      # the wind points' X
        self._pt_i, self._pt_xi = shape_weights(self.x_nodes, self.x_points)
        self._weights: dict = {}                   # _fixed_weights, by (points, wire, comp)
        self._sup_dof = 3 * self._ic[mesh.support_node] + 2
        self._n_cable = self.structure.n_cable
        self.pantograph_x = np.zeros(b.pantographs)
        self.contact_force = np.zeros(b.pantographs)
        self._wind_used = False
        #: (checked wind or None, its wind at the elements or None) of the last step that
        #: ended OK, for :data:`HELD_WIND`; None before one and after :meth:`set_state`
        self._held_wind = None
        self._substeps: dict = {}                  # {h: internal steps} of the last valid h
        self._load = self.structure.f_const.copy()  # step's load buffer (_contact_load)
        self._load_dofs: list = []

    # -- properties ------------------------------------------------------------------------------
    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (including the fixed ones)."""
        return self.structure.n_dof

    @property
    def n_free_dof(self) -> int:
        """Number of unconstrained degrees of freedom."""
        return int(self.structure.free.sum())

    @property
    def time(self) -> float:
        """[s] model time = (number of internal steps) · time_step."""
        return self.dynamics.time

    @property
    def n_steps(self) -> int:
        """Number of internal steps taken."""
        return self.dynamics.n_steps

    # -- inputs ------------------------------------------------------------------------------
    def _check_inputs(self, contact_force, pantograph_x, wind_v):
        held = None
        if contact_force is not None and pantograph_x is not None:
            held = self._valid_contact(contact_force, pantograph_x)
        f, x = held if held is not None else self._checked_contact(contact_force, pantograph_x)
        return f, x, (None if wind_v is None else self._checked_wind(wind_v))

    def _checked_contact(self, contact_force, pantograph_x):
        """(f, x) of the contact inputs, every rule checked in order (shape, finite, range, on
        the line); InputError naming the first entry that breaks one."""
        k = self.build.pantographs
        f = np.zeros(k) if contact_force is None else np.asarray(contact_force, dtype=float).reshape(-1)
        x = self.pantograph_x if pantograph_x is None else np.asarray(pantograph_x, dtype=float).reshape(-1)
        for name, arr in (("contact_force", f), ("pantograph_x", x)):
            if arr.shape != (k,):
                raise InputError(f"`{name}` must have {k} entries (pantographs), got {arr.shape[0]}")
            bad = np.nonzero(~np.isfinite(arr))[0]
            if bad.size:
                raise InputError(f"input `{name}[{bad[0] + 1}]` must be finite, got {arr[bad[0]]}")
        ranges.check_inputs(contact_force=f)
        out = np.nonzero((x < 0.0) | (x > self.line_length))[0]
        if out.size:
            raise InputError(f"`pantograph_x[{out[0] + 1}]` must lie on the line [0, "
                             f"{self.line_length:g}] m, got {x[out[0]]} m")
        return f, x

    def _checked_wind(self, wind_v):
        """The wind (N, 3) as :meth:`step` takes it, or None for a zero (or switched off) wind;
        InputError naming the first entry that is not finite, then the first out of its range.
        The common case is one test: the largest magnitude is finite and inside the range (a
        NaN makes it NaN, which fails the test); only a wind that fails it is searched for the
        entry to name."""
        w = np.asarray(wind_v, dtype=float)
        n = self.build.wind_points
        if w.shape != (n, 3):
            raise InputError(f"`wind_v` must have shape ({n}, 3), got {w.shape}")
        peak = float(np.abs(w).max()) if w.size else 0.0
        if not peak <= _WIND_RANGE.high:
            bad = np.argwhere(~np.isfinite(w))
            if bad.size:
                i, c = bad[0]
                raise InputError(f"input `wind_v{'xyz'[c]}[{i + 1}]` must be finite, got "
                                 f"{w[i, c]}")
            ranges.check_inputs(wind_v=w)
        if not self.params.wind_enabled or not peak > 0.0:
            return None   # zero wind (or wind switched off): no aerodynamic force at all
        return w

    def _valid_contact(self, contact_force, pantograph_x):
        """(f, x) as :meth:`_check_inputs` returns them if both contact inputs pass its checks
        (shape, finite, range, on the line), else None (that method then raises its error):
        the stepping's common case in a few Python comparisons for up to 4 pantographs
        (NaN fails every comparison; the bounds are the same inclusive ones)."""
        f = np.asarray(contact_force, dtype=float).reshape(-1)
        x = np.asarray(pantograph_x, dtype=float).reshape(-1)
        k = self.build.pantographs
        if k > 4 or f.shape != (k,) or x.shape != (k,):
            return None
        lo, hi, end = _FORCE_RANGE.low, _FORCE_RANGE.high, self.line_length
        for fk, xk in zip(f.tolist(), x.tolist()):
            if not (lo <= fk <= hi and 0.0 <= xk <= end):
                return None
        return f, x

    def _contact_load(self, f, x, reuse: bool = False) -> np.ndarray:
        """[N] gravity plus the contact forces ``f`` at ``x`` through the shape functions;
        ``reuse``: into the model's own buffer (:meth:`step`: the integrator reads it within
        the call and keeps no reference), restoring only the entries the last call changed
        (the same values as a fresh vector, without copying n entries)."""
        if reuse and x.size <= 4:
            load, fc = self._load, self.structure.f_const
            for dof in self._load_dofs:
                load[dof] = fc[dof]
        else:
            load = self.structure.f_const.copy()
        if x.size <= 4:
            # Python scalars, the same IEEE operations and order as the arrays below
            # (bit-identical; a few microseconds instead of ~20 for numpy on 1-element arrays)
            xs = self._x_list
            last = len(xs) - 2
            at = []
            for fk, xk in zip(f.tolist(), x.tolist()):
                i = min(max(bisect.bisect_right(xs, xk) - 1, 0), last)
                xi = min(max((xk - xs[i]) / (xs[i + 1] - xs[i]), 0.0), 1.0)
                at.append((6 * i + 2, fk, xi))          # contact node i is node 2i
            for dof, fk, xi in at:
                load[dof] += fk * (1.0 - xi)
            for dof, fk, xi in at:
                load[dof + 6] += fk * xi
            if reuse:
                self._load_dofs = [d for dof, _, _ in at for d in (dof, dof + 6)]
            return load
        i, xi = shape_weights(self.x_nodes, x)
        np.add.at(load, 3 * self._ic[i] + 2, f * (1.0 - xi))
        np.add.at(load, 3 * self._ic[i + 1] + 2, f * xi)
        return load

    def external_load(self, contact_force=None, pantograph_x=None) -> np.ndarray:
        """[N] nodal load vector: gravity plus the contact forces through the shape functions."""
        f, x, _ = self._check_inputs(contact_force, pantograph_x, None)
        return self._contact_load(f, x)

    # -- stepping ----------------------------------------------------------------------------
    def step(self, h: float, contact_force=None, pantograph_x=None, wind_v=None) -> None:
        """Advance exactly ``h`` seconds (an integer multiple of ``time_step``). ``wind_v``
        (N, 3) [m/s], None (no wind) or :data:`HELD_WIND` (the last step's wind again).

        On any error the state is left as it was before the call.
        """
        n_sub = self._substeps.get(h) if type(h) is float else None
        if n_sub is None:
            n_sub = substeps(h, self.params.time_step)
            if type(h) is float:
                self._substeps = {h: n_sub}          # the last valid h (a float: same answer)
        if wind_v is HELD_WIND:
            if self._held_wind is None:
                raise CatenaryError("`wind_v` = HELD_WIND needs a wind from this model's last "
                                    "step, and there is none (no step since the start or the "
                                    "last set_state): pass the wind array")
            f, x, _ = self._check_inputs(contact_force, pantograph_x, None)
            w, w_el = self._held_wind
        else:
            f, x, w = self._check_inputs(contact_force, pantograph_x, wind_v)
            w_el = None if w is None else self.dynamics.element_wind(w)
        load = self._contact_load(f, x, reuse=True)
        d = self.dynamics
        saved = d.get_state(copy=False, counters=False)
        try:
            d.advance(n_sub, load, w_el)
        except Exception as e:
            d.set_state(saved)
            if w is not None and isinstance(e, ConvergenceError) and self.params.solver == "fast":
                raise ranges.fast_wind_failure(e, w, at_start=False) from e
            raise
        self.contact_force = f
        self.pantograph_x = x
        self._wind_used = w is not None
        self._held_wind = (w, w_el)

    def holds_wind(self) -> bool:
        """Whether :data:`HELD_WIND` can be the next step's ``wind_v`` (a step ended OK since
        the start or the last :meth:`set_state`)."""
        return self._held_wind is not None

    def check_inputs(self, contact_force=None, pantograph_x=None, wind_v=None) -> None:
        """Refuse inputs that :meth:`step` would refuse (shape, finite, ranges, on the line),
        naming them as the FMU's variables, without holding or applying them."""
        self._check_inputs(contact_force, pantograph_x, wind_v)

    def hold_inputs(self, contact_force=None, pantograph_x=None) -> None:
        """Validate and hold the contact inputs without advancing time (FMU initialisation:
        the getters then evaluate at these ``pantograph_x``; ``contact_force`` acts from the
        next ``step``). The state (displacements, velocities) is not changed."""
        f, x, _ = self._check_inputs(contact_force, pantograph_x, None)
        self.contact_force = f
        self.pantograph_x = x

    def start_in_wind_equilibrium(self, wind_v) -> bool:
        """Put the line at rest in its static equilibrium under ``wind_v`` (N, 3) [m/s] (and
        the held contact forces), at time 0, so a wind run starts without the start-up swing
        of a suddenly applied wind (the lateral modes have ~0.3 % damping: that swing takes
        minutes to decay). Returns False (and changes nothing) for zero or disabled wind."""
        if self.n_steps != 0:
            raise CatenaryError("the wind equilibrium can only be the initial state (time 0)")
        f, x, w = self._check_inputs(self.contact_force, self.pantograph_x, wind_v)
        if w is None:
            return False
        d = self.dynamics
        try:
            d.u = d.static_solve(self._contact_load(f, x), w)
        except ConvergenceError as e:
            if self.params.solver == "fast":                     # README §6.4
                raise ranges.fast_wind_failure(e, w, at_start=True) from e
            raise
        d.v = np.zeros_like(d.u)
        d.a = np.zeros_like(d.u)
        d.reset_after_state_change(self._contact_load(f, x), w)
        return True

    def static_solution(self, contact_force=None, pantograph_x=None, wind_v=None) -> np.ndarray:
        """[m] displacement (n_dof,) of the static equilibrium under the given loads, at rest."""
        f, x, w = self._check_inputs(contact_force, pantograph_x, wind_v)
        return self.dynamics.static_solve(self._contact_load(f, x), w)

    # -- outputs ------------------------------------------------------------------------------
    def _wire_interp(self, field: np.ndarray, wire: int, comp: int, x) -> np.ndarray:
        """``field`` (n_dof,) of component ``comp`` of wire ``wire`` (0 contact, 1 messenger)
        interpolated linearly to the abscissae ``x`` (K,) [m]; ``x`` None: the W wind points,
        ``"midspan"``: the middles of the spans (both fixed: their weights are cached)."""
        if x is None or isinstance(x, str):
            d0, d1, w0, w1 = self._fixed_weights(x or "points", wire, comp)
            return field[d0] * w0 + field[d1] * w1
        i, xi = shape_weights(self.x_nodes, x)
        nodes = self._ic if wire == 0 else self._im
        vals = field[3 * nodes + comp]
        return vals[i] * (1.0 - xi) + vals[i + 1] * xi

    def _fixed_weights(self, which: str, wire: int, comp: int):
        """(DOFs of the left and right nodes, their weights 1 - xi and xi) of the fixed
        abscissae ``which`` ("points" or "midspan") on wire ``wire``, component ``comp``: the
        values :meth:`_wire_interp` forms from :func:`shape_weights` at every call (the same
        numbers, so the same bits), computed once."""
        cache = self._weights
        key = (which, wire, comp)
        got = cache.get(key)
        if got is None:
            if which == "points":
                i, xi = self._pt_i, self._pt_xi
            else:
                i, xi = shape_weights(self.x_nodes, self.midspan_x())
            nodes = self._ic if wire == 0 else self._im
            got = cache[key] = (3 * nodes[i] + comp, 3 * nodes[i + 1] + comp, 1.0 - xi, xi)
        return got

    def positions(self) -> np.ndarray:
        """[m] current node positions, shape (n_dof,) (node 2i contact, 2i+1 messenger)."""
        return self.structure.x0 + self.dynamics.u

    def contact_z(self, pantograph_x=None) -> np.ndarray:
        """[m] contact wire height at each pantograph (default: the last ``pantograph_x``)."""
        x = self.pantograph_x if pantograph_x is None else np.asarray(pantograph_x, float)
        return self._wire_interp(self.positions(), 0, 2, x)

    def contact_vz(self, pantograph_x=None) -> np.ndarray:
        """[m/s] vertical velocity of the contact wire at each pantograph."""
        x = self.pantograph_x if pantograph_x is None else np.asarray(pantograph_x, float)
        return self._wire_interp(self.dynamics.v, 0, 2, x)

    def contact_y(self, pantograph_x=None) -> np.ndarray:
        """[m] lateral position of the contact wire at each pantograph."""
        x = self.pantograph_x if pantograph_x is None else np.asarray(pantograph_x, float)
        return self._wire_interp(self.positions(), 0, 1, x)

    def contact_outputs(self, pantograph_x=None, out=None):
        """(contact_z, contact_vz, contact_y) at each pantograph, with one element search
        (the same values as the three getters, cheaper: what the FMU slave reads each step).
        ``out``: three arrays (K,) to write them into (returned), instead of new ones."""
        x = self.pantograph_x if pantograph_x is None else np.asarray(pantograph_x, float)
        if x.size <= 4:
            return self._contact_outputs_scalar(x, out)
        i, xi = shape_weights(self.x_nodes, x)
        dof = 3 * self._ic
        w0, w1 = 1.0 - xi, xi
        x0, u, v = self.structure.x0, self.dynamics.u, self.dynamics.v
        zc, yc = dof + 2, dof + 1
        z = (x0[zc[i]] + u[zc[i]]) * w0 + (x0[zc[i + 1]] + u[zc[i + 1]]) * w1
        vz = v[zc[i]] * w0 + v[zc[i + 1]] * w1
        y = (x0[yc[i]] + u[yc[i]]) * w0 + (x0[yc[i + 1]] + u[yc[i + 1]]) * w1
        if out is None:
            return z, vz, y
        for target, value in zip(out, (z, vz, y)):
            target[:] = value
        return out

    def _contact_outputs_scalar(self, x, out=None):
        """``contact_outputs`` for a few pantographs with Python scalars (the same IEEE
        operations as :func:`shape_weights` and the interpolation, bit-identical; a few
        microseconds instead of ~20 for the numpy calls on one-element arrays)."""
        xs = self._x_list
        last = len(xs) - 2
        x0, u, v = self.structure.x0, self.dynamics.u, self.dynamics.v
        if out is None:
            out = (np.empty(x.size), np.empty(x.size), np.empty(x.size))
        z, vz, y = out
        for k, xk in enumerate(x.tolist()):
            i = min(max(bisect.bisect_right(xs, xk) - 1, 0), last)
            xi = min(max((xk - xs[i]) / (xs[i + 1] - xs[i]), 0.0), 1.0)
            w0 = 1.0 - xi
            a, b = 6 * i, 6 * i + 6          # contact node i is node 2i: DOFs 6i, 6i+1, 6i+2
            z[k] = (x0.item(a + 2) + u.item(a + 2)) * w0 + (x0.item(b + 2) + u.item(b + 2)) * xi
            vz[k] = v.item(a + 2) * w0 + v.item(b + 2) * xi
            y[k] = (x0.item(a + 1) + u.item(a + 1)) * w0 + (x0.item(b + 1) + u.item(b + 1)) * xi
        return out

    def cw_dy(self) -> np.ndarray:
        """[m] lateral displacement of the contact wire from static equilibrium at the W points."""
        return self._wire_interp(self.dynamics.u, 0, 1, None)

    def cw_dz(self) -> np.ndarray:
        """[m] vertical displacement of the contact wire at the W points."""
        return self._wire_interp(self.dynamics.u, 0, 2, None)

    def mw_dy(self) -> np.ndarray:
        """[m] lateral displacement of the messenger wire at the W points."""
        return self._wire_interp(self.dynamics.u, 1, 1, None)

    def mw_dz(self) -> np.ndarray:
        """[m] vertical displacement of the messenger wire at the W points."""
        return self._wire_interp(self.dynamics.u, 1, 2, None)

    def midspan_x(self) -> np.ndarray:
        """[m] X of the middle of each of the S spans, shape (S,)."""
        L = self.params.span_length
        return L * (np.arange(self.build.spans) + 0.5)

    def midspan_cw_dy(self) -> np.ndarray:
        """[m] lateral displacement of the contact wire at the middle of each span (the
        point of seed eq. 16 and Figs. 6-8), shape (S,)."""
        return self._wire_interp(self.dynamics.u, 0, 1, "midspan")

    def midspan_cw_dz(self) -> np.ndarray:
        """[m] vertical displacement of the contact wire at the middle of each span, (S,)."""
        return self._wire_interp(self.dynamics.u, 0, 2, "midspan")

    def support_uplift(self) -> np.ndarray:
        """[m] vertical displacement of the contact wire at the S+1 steady arms (0 at anchors),
        a new array (the gather copies)."""
        return self.dynamics.u[self._sup_dof]

    def dropper_force(self) -> np.ndarray:
        """[N] current axial force of every dropper (S·D,), exactly 0 when slack (fast
        solver: the linearised elastic force, 0 for the droppers of its slack set)."""
        if isinstance(self.dynamics, LinearDynamics):
            return self.dynamics.dropper_force(self.dynamics.u)
        _, _, n = self.structure.bar_state(self.positions())
        return n[self._n_cable:].copy()

    def slack_droppers(self, force=None) -> int:
        """Number of slack droppers (force exactly zero); ``force``: :meth:`dropper_force`
        already evaluated in this state. A dropper force is never negative (tension only:
        ``max(·, 0)``, exactly 0 when slack), so the count of forces <= 0 is the count of
        zeros, ``J − count_nonzero`` (one pass, no temporary; a NaN counts in neither).
        (Not the size of the fast solver's slack set: a taut dropper, whose total force with
        its damping is > 0, can have an elastic force <= 0, reported as 0: on the EN 50318
        300 km/h run 18 of 9 200 steps count one more.)"""
        if force is None and isinstance(self.dynamics, LinearDynamics):
            counted = self.dynamics.slack_count()      # the compiled step's count, if any
            if counted is not None:
                return counted
        f = self.dropper_force() if force is None else force
        return int(f.size - np.count_nonzero(f))

    def steady_arm_force(self) -> np.ndarray:
        """[N] axial force of the steady-arm bar at each intermediate support (S−1,), tension
        > 0, exact at the current displacement on both solver paths (``registration =
        "steady_arm"``); empty with the lateral spring."""
        s = self.structure
        if not s.anchor_node.size:
            return np.zeros(0)
        return s.anchor_state(self.positions())[2]

    def steady_arm_compressed(self) -> int:
        """Number of steady-arm bars in compression now (a hinged arm cannot carry it: the
        FMU warns, the summary flags it); 0 with the lateral spring."""
        return int(np.count_nonzero(self.steady_arm_force() < 0.0))

    def dropper_length(self) -> np.ndarray:
        """[m] unstressed dropper lengths from the form-finding (what a line designer cuts)."""
        return self.formfound.dropper_length.copy()

    def dropper_installed_length(self) -> np.ndarray:
        """[m] dropper lengths in the static configuration (unstressed + static stretch)."""
        return self.formfound.dropper_installed_length.copy()

    def outputs(self) -> dict:
        """All FMU outputs as a dict of arrays (names of SPEC §3 and issue 3)."""
        return {
            "contact_z": self.contact_z(), "contact_vz": self.contact_vz(),
            "contact_y": self.contact_y(), "cw_dy": self.cw_dy(), "cw_dz": self.cw_dz(),
            "mw_dy": self.mw_dy(), "mw_dz": self.mw_dz(),
            "support_uplift": self.support_uplift(), "slack_droppers": self.slack_droppers(),
            "dropper_length": self.dropper_length(), "dropper_force": self.dropper_force(),
            "steady_arm_compressed": self.steady_arm_compressed(),
        }

    # -- light-weight state (for FMU get/set state without copying the constant model) --------
    def get_state(self) -> dict:
        """Copy of everything that changes while stepping (the integrator's
        :meth:`Dynamics.get_state` and the held inputs): restoring it with :meth:`set_state`
        continues bit-identically. Much smaller than a deepcopy of the model (the mesh, the
        structure and the damping matrix are constant)."""
        return {"dynamics": self.dynamics.get_state(),
                "pantograph_x": self.pantograph_x.copy(),
                "contact_force": self.contact_force.copy(),
                "_wind_used": self._wind_used}

    def set_state(self, state: dict) -> None:
        """Restore a state taken by :meth:`get_state` of a model with the same parameters."""
        self.dynamics.set_state(state["dynamics"])
        self.pantograph_x = np.array(state["pantograph_x"], copy=True)
        self.contact_force = np.array(state["contact_force"], copy=True)
        self._wind_used = state["_wind_used"]
        self._held_wind = None          # the wind of "the last step" is not part of a state

    # -- diagnostics ------------------------------------------------------------------------------
    def counters(self) -> dict:
        """Effort counters: residual evaluations, factorisations, iterations of the last step."""
        d = self.dynamics
        return {"nfev": d.nfev, "nlu": d.nlu, "last_iterations": d.last_iterations}

    def energy(self):
        """[J] (kinetic, potential) energy relative to the static configuration."""
        return self.dynamics.energy()
