"""Nonlinear statics, Newmark/HHT-α dynamics and modal analysis of a :class:`Structure`.

Equation of motion (displacement u from the reference configuration x0, x = x0 + u):

    M ü + C u̇ + f_int(x) = f_ext(t) + f_aero(x, u̇, U),      C = α_R M + β_R K0,

M lumped (diagonal), K0 the tangent at the reference (static) configuration. Stiffness-
proportional damping of a dropper acts only while it is taut, so a slack dropper transmits
exactly zero force. Its share is weighted by w = clip((l − l0)/ε, 0, 1) with
ε = ``DROPPER_DAMPING_RAMP`` = 0.1 mm of elongation: switching the damping on and off with the
slack state would make the residual jump by β k l̇ (several newtons) when a dropper slackens,
and a residual that jumps has no root there, so the nonlinear iteration would chatter between
the two states without converging (observed at 300 km/h on the EN 50318 catenary). With the
ramp the residual is continuous; the dropper force is still exactly zero when slack.

HHT-α (Hilber, Hughes, Taylor 1977), α_H ∈ [−1/3, 0]; α_H = 0 is Newmark average acceleration
(β = 1/4, γ = 1/2, as in the seed):

    M a_{n+1} + (1+α_H) g(u_{n+1}, v_{n+1}) − α_H g(u_n, v_n) = 0,   g = C v + f_int − f_ext − f_aero,
    β = (1 − α_H)²/4,  γ = 1/2 − α_H,
    u_{n+1} = u_n + h v_n + h²[(½ − β) a_n + β a_{n+1}],  v_{n+1} = v_n + h[(1 − γ) a_n + γ a_{n+1}].

The residual is solved for u_{n+1} by a modified Newton method: the effective matrix
A = M/(βh²) + (1+α_H)[γ/(βh) C + K_t] is factorised (banded Cholesky, LAPACK dpbtrf) at the
static configuration and reused; it is refactorised at the current iterate only when the
contraction rate of the increments exceeds ``REFACTOR_RATE``. The iteration stops when the
estimated error of the iterate, |Δu|·ρ/(1 − ρ) (ρ: observed contraction rate), is below the
tolerance. ``full_newton=True`` refactorises at every iteration (reference for accuracy tests).

A step whose iteration does not converge (or diverges) is retried as two half steps, each of
which may again be halved, down to h/2^``MAX_STEP_SPLITS``; then the failure is reported with
the step it started from. The internal step stays the parameter: only the failing step is
split, its sub-steps use their own factorisation and the step after it returns to h (so a run
whose steps all converge at h is bit-identical to one without this rule).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dpbtrf, dpbtrs

from .elements import bar_tangent_blocks, damping_share
from .errors import CatenaryError, ConvergenceError
from .structure import Structure

#: contraction rate of the modified Newton increments above which the tangent is refactorised
REFACTOR_RATE = 0.3
#: [m] elongation over which a dropper's stiffness-proportional damping ramps in (choice: 0.1 mm,
#: 1 % of a dropper's typical static elongation of ~1 cm under ~100 N at k = 1e5 N/m)
DROPPER_DAMPING_RAMP = 1e-4
#: how often a non-converging step is halved before the failure is reported (choice: 3, down to
#: h/8; seen: the seed catenary in a U = 30 m/s wind at h = 5 ms, which converges at 2.5 ms)
MAX_STEP_SPLITS = 3


def estimated_error(norm: float, prev: float | None):
    """(estimated error, contraction rate) of an iterate whose increment is ``norm`` after an
    increment ``prev`` (None for the first): |Δu|·ρ/(1 − ρ), ρ = norm/prev (∞ if ρ ≥ 1); the
    first increment is its own estimate."""
    if prev is None:
        return norm, None
    rate = norm / prev if prev > 0.0 else 0.0
    return (norm * rate / (1.0 - rate) if rate < 1.0 else np.inf), rate


class SteppingState:
    """What both integrators share: HHT-α coefficients, the state (u, v, a, integer step
    count), effort counters and the light state of :meth:`get_state`/:meth:`set_state`.
    Subclasses set :data:`STATE_FIELDS`."""

    STATE_FIELDS: tuple = ()
    #: effort counters (travel with an FMU state, not with the rollback of a failed step)
    COUNTER_FIELDS = ("nfev", "nlu", "last_iterations")

    def _init_state(self, structure, time_step, rayleigh_alpha, rayleigh_beta, hht_alpha,
                    tolerance, max_iterations):
        self.s = structure
        n = structure.n_dof
        self.h = float(time_step)
        self.alpha_r = float(rayleigh_alpha)
        self.beta_r = float(rayleigh_beta)
        self.hht = float(hht_alpha)
        self.beta = (1.0 - self.hht) ** 2 / 4.0
        self.gamma = 0.5 - self.hht
        self.tol = float(tolerance)
        self.max_iter = int(max_iterations)
        self.u = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.n_steps = 0
        # effort counters (as scipy's solvers: nfev residual evaluations, nlu factorisations)
        self.nfev = 0
        self.nlu = 0
        self.last_iterations = 0

    # -- state ------------------------------------------------------------------------------
    def get_state(self, copy: bool = True, counters: bool = True) -> dict:
        """The integrator's state (:data:`STATE_FIELDS`, plus :data:`COUNTER_FIELDS` with
        ``counters``); :meth:`set_state` continues bit-identically from it.

        ``copy=False`` returns references, which is enough for a snapshot taken and restored
        inside one call: this class never changes its state arrays in place, it replaces
        them (``_step``, ``_factor``, :meth:`reset_after_state_change`)."""
        fields = self.STATE_FIELDS + (self.COUNTER_FIELDS if counters else ())
        state = {k: getattr(self, k) for k in fields}
        if copy:
            state = {k: np.array(v, copy=True) if isinstance(v, np.ndarray) else v
                     for k, v in state.items()}
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state taken by :meth:`get_state` of an integrator of the same structure
        (the fields present in ``state``; arrays copied)."""
        unknown = set(state) - set(self.STATE_FIELDS + self.COUNTER_FIELDS)
        if unknown:
            raise CatenaryError(f"`state` has unknown fields {sorted(unknown)}")
        for k, v in state.items():
            setattr(self, k, np.array(v, copy=True) if isinstance(v, np.ndarray) else v)

    @property
    def time(self) -> float:
        """[s] time = n_steps · h (integer count, never accumulated)."""
        return self.n_steps * self.h


#: Newton iterations the static solve may take. A chosen value: the wind-static start of the
#: reference at 0.0625 m needs 71 on seed 1 of scenarios/wind_two_pantographs_300.toml (slack
#: droppers switching under the wind's uplift make the step halving crawl), where 60 failed
#: ("did not converge in 60 iterations"); a solve that converges within fewer stops there, so
#: every answer of the old cap is unchanged, and a solve that cannot converge fails after
#: ~200 tangent factorisations instead of 60 (docs/journal/2026-12-15-two-pantographs-wind-fast-path.md)
STATIC_MAX_ITERATIONS = 200
#: increments of the static solve's continuation, tried in turn after a direct solve fails
STATIC_CONTINUATION = (4, 16)


class Dynamics(SteppingState):
    """Time integrator with fixed internal step; state (u, v, a) and integer step count."""

    #: what a step changes (restoring these continues bit-identically)
    STATE_FIELDS = ("u", "v", "a", "n_steps", "_g_prev", "_cb")

    def __init__(self, structure: Structure, time_step: float, rayleigh_alpha: float,
                 rayleigh_beta: float, hht_alpha: float = 0.0, tolerance: float = 1e-9,
                 max_iterations: int = 25, full_newton: bool = False):
        self._init_state(structure, time_step, rayleigh_alpha, rayleigh_beta, hht_alpha,
                         tolerance, max_iterations)
        self.full_newton = bool(full_newton)
        self._k0 = structure.tangent(structure.x0)
        self._mask_free = structure.free.astype(float)
        nc = structure.n_cable
        d, l, nn = structure.bar_state(structure.x0)
        kt = structure.elem_k[nc:]
        self._drop_blocks0 = bar_tangent_blocks(d[nc:], l[nc:], nn[nc:], kt)   # (Ed,3,3)
        self._g_prev = self._g_static(structure.f_const)
        self._cb = None
        self._factor(self.u)

    # -- linear algebra --------------------------------------------------------------------------
    def _constrain(self, a: sp.spmatrix) -> sp.csr_matrix:
        d = sp.diags(self._mask_free)
        return (d @ a @ d + sp.diags(1.0 - self._mask_free)).tocsr()

    def _banded(self, a: sp.spmatrix) -> np.ndarray:
        coo = a.tocoo()
        keep = coo.row >= coo.col
        kd = self.s.bandwidth
        ab = np.zeros((kd + 1, a.shape[0]))
        ab[coo.row[keep] - coo.col[keep], coo.col[keep]] = coo.data[keep]
        return ab

    def effective_matrix(self, u: np.ndarray, h: float | None = None) -> sp.csr_matrix:
        """A = M/(βh²) + (1+α_H)[γ/(βh) C + K_t(u)] with identity rows on fixed DOFs
        (h: the internal step unless given)."""
        h = self.h if h is None else h
        a0 = 1.0 / (self.beta * h ** 2)
        cc = (1.0 + self.hht) * self.gamma / (self.beta * h)
        kt = self.s.tangent(self.s.x0 + u)
        a = sp.diags((a0 + cc * self.alpha_r) * self.s.mass) + (1.0 + self.hht) * kt \
            + (cc * self.beta_r) * self._k0
        return self._constrain(a)

    def _factor(self, u: np.ndarray, h: float | None = None):
        ab = self._banded(self.effective_matrix(u, h))
        cb, info = dpbtrf(ab, lower=1)
        if info != 0:
            raise ConvergenceError(
                f"effective matrix is not positive definite at t = {self.time:.6f} s "
                f"(LAPACK dpbtrf info {info})", self.time, 0, float("nan"))
        self._cb = cb
        self.nlu += 1

    def _solve(self, r: np.ndarray) -> np.ndarray:
        x, info = dpbtrs(self._cb, r, lower=1)
        if info != 0:  # pragma: no cover - only on malformed input
            raise CatenaryError(f"LAPACK dpbtrs failed with info {info}")
        return x

    # -- residual ----------------------------------------------------------------------------
    def damping_force(self, v: np.ndarray, n_axial: np.ndarray) -> np.ndarray:
        """[N] C v, with the stiffness part of each dropper weighted by its ramp w (0 when
        slack, 1 once stretched by more than ``DROPPER_DAMPING_RAMP``)."""
        s = self.s
        f = self.alpha_r * s.mass * v + self.beta_r * (self._k0 @ v)
        nc = s.n_cable
        # elongation l - l0 = N / k of a taut dropper (N = 0 when slack)
        w = damping_share(n_axial[nc:], s.elem_k[nc:], DROPPER_DAMPING_RAMP)
        partial = w < 1.0
        if partial.any():
            idx = np.nonzero(partial)[0]
            V = v.reshape(-1, 3)
            a = s.elem_a[nc + idx]
            b = s.elem_b[nc + idx]
            fb = np.einsum("eij,ej->ei", self._drop_blocks0[idx], V[b] - V[a]) * \
                (self.beta_r * (1.0 - w[idx]))[:, None]
            f3 = f.reshape(-1, 3)
            np.add.at(f3, b, -fb)
            np.add.at(f3, a, fb)
        return f

    def _g(self, u, v, f_ext, wind):
        x = self.s.x0 + u
        f_int, _, _, n_axial = self.s.internal_force(x)
        g = self.damping_force(v, n_axial) + f_int - f_ext
        if wind is not None:
            g -= self.s.aero_force(x, v, wind)
        self.nfev += 1
        return g

    def _g_static(self, f_ext):
        return self._g(self.u, self.v, f_ext, None)

    def reset_after_state_change(self, f_ext: np.ndarray, wind: np.ndarray | None) -> None:
        """After u, v, a were set from outside (a new initial state): refactorise at u and
        recompute the HHT history term g(u_n, v_n)."""
        w = self.s.wind_at_elements(wind) if wind is not None else None
        self._factor(self.u)
        self._g_prev = self._g(self.u, self.v, f_ext, w)

    # -- time stepping ----------------------------------------------------------------------
    def advance(self, n_sub: int, f_ext: np.ndarray, wind_el: np.ndarray | None):
        """Advance ``n_sub`` internal steps with the external load and the wind at the elements
        ``wind_el`` (:meth:`element_wind`, interpolated once per call; None: no wind) held
        constant."""
        for _ in range(n_sub):
            self._step(f_ext, wind_el)

    def element_wind(self, wind: np.ndarray) -> np.ndarray:
        """[m/s] the wind at the aerodynamic elements' midpoints from the wind (N, 3) at the
        wind points."""
        return self.s.wind_at_elements(wind)

    def _step(self, f_ext, wind):
        """One internal step of h; split into halves where it does not converge."""
        t_new = (self.n_steps + 1) * self.h
        try:
            self._substep(self.h, f_ext, wind, t_new)
        except ConvergenceError as failure:
            if self.full_newton:
                raise
            self._split_step(failure, f_ext, wind, t_new)
        self.n_steps += 1

    def _split_step(self, failure: ConvergenceError, f_ext, wind, t_new: float) -> None:
        """Redo the step from its start as 2, 4, … 2^MAX_STEP_SPLITS sub-steps; restore the
        start and re-raise ``failure`` (with what was tried) if none converges."""
        start = self.get_state(copy=False, counters=False)
        for k in range(1, MAX_STEP_SPLITS + 1):
            n, h = 2 ** k, self.h / 2 ** k
            try:
                self._factor(self.u, h)
                for i in range(n):
                    self._substep(h, f_ext, wind, t_new - (n - 1 - i) * h)
                break
            except ConvergenceError:
                self.set_state(start)
        else:
            raise ConvergenceError(
                f"{failure} (also with the step split into {2 ** MAX_STEP_SPLITS} sub-steps "
                f"of {self.h / 2 ** MAX_STEP_SPLITS:.3e} s)", failure.t, failure.iterations,
                failure.residual) from None
        self._factor(self.u)                 # back to the internal step h

    def _substep(self, h: float, f_ext, wind, t_new: float) -> None:
        """Advance u, v, a by h (the step's modified Newton iteration, with the current
        factorisation); the caller counts the step."""
        beta, gamma, hht = self.beta, self.gamma, self.hht
        a0 = 1.0 / (beta * h * h)
        free = self.s.free
        mass = self.s.mass
        base_u = self.u + h * self.v + (0.5 - beta) * h * h * self.a
        base_v = self.v + (1.0 - gamma) * h * self.a
        u = base_u + beta * h * h * self.a          # predictor: a_{n+1} = a_n
        prev = None
        refactored_here = False
        for k in range(self.max_iter):
            a = (u - base_u) * a0
            v = base_v + gamma * h * a
            if self.full_newton:
                self._factor(u, h)
            r = mass * a + (1.0 + hht) * self._g(u, v, f_ext, wind) - hht * self._g_prev
            r[~free] = 0.0
            du = self._solve(r)
            u = u - du
            norm = float(np.max(np.abs(du)))
            if not np.isfinite(norm):
                raise ConvergenceError(
                    f"nonlinear solve diverged (non-finite increment) in the step ending at "
                    f"t = {t_new:.6f} s", t_new, k + 1, norm)
            err, rate = estimated_error(norm, prev)
            if prev is not None and err > self.tol and rate > REFACTOR_RATE \
                    and not self.full_newton and not refactored_here:
                self._factor(u, h)
                refactored_here = True
                prev = None
                continue
            if err <= self.tol:
                break
            prev = norm
        else:
            raise ConvergenceError(
                f"nonlinear solve did not converge in {self.max_iter} iterations in the step "
                f"ending at t = {t_new:.6f} s (last increment {norm:.3e} m, tolerance "
                f"{self.tol:.1e} m)", t_new, self.max_iter, norm)
        self.last_iterations = k + 1
        a = (u - base_u) * a0
        v = base_v + gamma * h * a
        self.u, self.v, self.a = u, v, a
        if hht != 0.0:
            self._g_prev = self._g(u, v, f_ext, wind)

    # -- statics and modes ------------------------------------------------------------------
    def static_solve(self, f_ext: np.ndarray, wind: np.ndarray | None = None,
                     tolerance: float = 1e-10, max_iterations: int = STATIC_MAX_ITERATIONS
                     ) -> np.ndarray:
        """[m] displacement of the static equilibrium under ``f_ext`` (+ wind, at rest).

        Full Newton with step halving; does not change the dynamic state. At most
        ``max_iterations`` iterations (:data:`STATIC_MAX_ITERATIONS`); if that fails, the
        load in :data:`STATIC_CONTINUATION` increments.
        """
        s = self.s
        zero_v = np.zeros(s.n_dof)
        f_tot = f_ext + (s.aero_force(s.x0, zero_v, s.wind_at_elements(wind))
                         if wind is not None else 0.0)
        try:
            return self._newton_static(f_tot, zero_v, tolerance, max_iterations)
        except ConvergenceError as first:
            error = first
        # continuation (only where the direct solve failed: a solve that converges is the
        # same bits as before): the load beyond gravity applied in ``steps`` increments, each
        # from the last one's solution. Measured need: a steady-arm bar at 1 m stagger under
        # 20 m/s (alpha0 = 20 deg) wind, whose arms turn about their hinges, where the full
        # step's Newton crawls on its line search (residual 2.8 N after 200 iterations)
        for steps in STATIC_CONTINUATION:
            u = zero_v
            try:
                for k in range(1, steps + 1):
                    load = s.f_const + (k / steps) * (f_tot - s.f_const)
                    u = self._newton_static(load, u, tolerance, max_iterations)
                return u
            except ConvergenceError as e:
                error = e
        raise ConvergenceError(
            f"{error.args[0]}; also with the load in {', '.join(map(str, STATIC_CONTINUATION))} "
            f"increments", error.t, error.iterations, error.residual)

    def _newton_static(self, f_tot, u0, tolerance, max_iterations):
        """Full Newton with step halving on f_int(x0 + u) = ``f_tot`` from ``u0``."""
        s = self.s
        free = s.free

        def resid(u):
            r = s.internal_force(s.x0 + u)[0] - f_tot
            r[~free] = 0.0
            return r

        u = u0.copy()
        r = resid(u)
        scale = max(1.0, float(np.max(np.abs(f_tot[free])))) if free.any() else 1.0
        for it in range(max_iterations):
            a = self._constrain(s.tangent(s.x0 + u))
            du = _solve_spd_or_lu(self._banded(a), a, r)
            lam = 1.0
            rn = np.max(np.abs(r))
            for _ in range(8):
                trial = u - lam * du
                rt = resid(trial)
                if np.max(np.abs(rt)) <= rn or lam < 0.01:
                    break
                lam *= 0.5
            u, r = trial, rt
            if np.max(np.abs(lam * du)) <= tolerance and \
                    np.max(np.abs(r)) <= max(1e-7 * scale, residual_floor(a, s.x0 + u)):
                return u
        raise ConvergenceError(
            f"static solve did not converge in {max_iterations} iterations (residual "
            f"{np.max(np.abs(r)):.3e} N)", float("nan"), max_iterations, float(np.max(np.abs(r))))

    def modes(self, n_modes: int = 20, u: np.ndarray | None = None):
        """Natural frequencies [Hz] (ascending) and mass-normalised mode shapes (n_dof, n_modes)
        of the undamped structure linearised at ``x0 + u`` (default: the reference)."""
        s = self.s
        x = s.x0 + (u if u is not None else 0.0)
        free = np.nonzero(s.free)[0]
        return free_modes(s.tangent(x)[free][:, free], sp.diags(s.mass[free]), free, s.n_dof,
                          n_modes)

    def energy(self):
        """[J] kinetic and potential (elastic − work of the constant load) energy."""
        s = self.s
        kinetic = 0.5 * float(np.dot(s.mass * self.v, self.v))
        potential = s.strain_energy(s.x0 + self.u) - float(np.dot(s.f_const, self.u))
        return kinetic, potential


def free_modes(k, m, free: np.ndarray, n_dof: int, n_modes: int):
    """Frequencies [Hz] (ascending) and M-normalised shapes (n_dof, n_modes) of K φ = ω² M φ on
    the free DOFs ``free`` (shift-invert Lanczos about 0, scipy ``eigsh``)."""
    n_modes = min(n_modes, free.size - 2)
    w2, phi = spla.eigsh(k.tocsc(), k=n_modes, M=m.tocsc(), sigma=0.0, which="LM")
    order = np.argsort(w2)
    w2, phi = w2[order], phi[:, order]
    shapes = np.zeros((n_dof, n_modes))
    shapes[free] = phi
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi), shapes


def residual_floor(a: sp.spmatrix, x: np.ndarray) -> float:
    """[N] the finest the internal-force residual at the positions ``x`` can be computed: the
    round-off of the coordinates (ε·max|x|, the line's X reaches its length) times the
    largest row sum of the tangent ``a`` (‖K_t‖∞ ≈ 2 EA/l on short cable elements). The
    residual cannot converge below it: measured on the seed line (500 m) under a 20 m/s wind,
    Newton's residual stalls at 0.3–0.4× this bound (1.1–1.5e-6 N at 0.125 m elements,
    2.2–2.7e-6 N at 0.0625 m, where 1e-7 N alone was never reached)."""
    return float(np.finfo(float).eps * np.max(np.abs(x)) * abs(a).sum(axis=1).max())


def _solve_spd_or_lu(ab: np.ndarray, a: sp.csr_matrix, r: np.ndarray) -> np.ndarray:
    cb, info = dpbtrf(ab, lower=1)
    if info == 0:
        return dpbtrs(cb, r, lower=1)[0]
    return spla.splu(a.tocsc()).solve(r)
