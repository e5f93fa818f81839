"""The fast solver path (``solver = "fast"``): one constant factorisation, exact slack
droppers, the nonlinearity as a pseudo-force, mixed mass.

Equation of motion, split at the static (form-found) configuration x0:

    M ü + C u̇ + f0 + K0 u + p(u) − Σ_{j∈S} Gⱼᵀ (N0ⱼ e0ⱼ + Kⱼ Gⱼ (u + β_R u̇)) = f_ext + f_aero(u̇, U),
    C = α_R M + β_R K0,

f0 = f_int(x0) (the nonlinear internal force of the static configuration, = gravity to
round-off), K0 the tangent at x0 with every dropper taut, Gⱼ u = u_b − u_a the relative
displacement of dropper j, Kⱼ its 3×3 tangent block at x0 (k e eᵀ + (N0/l)(I − e eᵀ)),
N0ⱼ, e0ⱼ its static force and direction; p(u) the internal force beyond its linearisation
(:meth:`LinearDynamics.pseudo_force`: the cables' exact force minus f_c(x0) + K_c0 u, and for
every taut dropper its exact force k(l − l0) d/l minus N0 e0 + Kⱼ Gⱼ u). S is the slack set:
the droppers whose axial force Tⱼ = k(l − l0) + β_R k e0ⱼ·Gⱼ u̇ (elastic, exact elongation,
plus the stiffness-proportional damping) is ≤ 0; a slack dropper transmits exactly nothing
(its whole force, elastic and damping, is removed). Measured why p is kept: without it
(the structure linear but for the droppers) the EN 50318 300 km/h real min moves by 4 %.
Difference from the reference :class:`~.integrator.Dynamics` by construction: the reference
ramps a dropper's damping in over 0.1 mm of elongation, this path switches it with the total
force; and the mass (below).

Mass: M = M_lumped + μ Σ_cables m_e l_e [[−1/6, 1/6], [1/6, −1/6]] ⊗ I₃, μ = ``MASS_MIXING``
= ½: the average of the lumped and the consistent mass of the linear cable element. Its
dispersion error for a string, ω/(ck) − 1 = O((kh)⁴) instead of the lumped mass's −(kh)²/24
(ω²/(c²k²) = [2(1 − cos θ)/θ²] / [1 − μ(1 − cos θ)/3], θ = kh, whose θ² term vanishes for
μ = ½), is what lets 0.25 m elements carry the Doppler-shortened waves ahead of the pantograph
at least as well as the reference's lumped 0.125 m mesh. Point masses (clamps, droppers,
steady arms) stay lumped.

Time integration: the same HHT-α Newmark as the reference. The effective matrix
A = M/(βh²) + (1+α_H)[γ/(βh) C + K0] is constant: factorised once (banded Cholesky), never
again. Each step: the right-hand side b (two sparse mat-vecs), then a fixed point on p(u)
(and f_aero(u̇), which depends on the wire velocity) — each iterate one banded solve z = A⁻¹ b_k
and the slack droppers' rank-3 corrections by the Woodbury identity,

    (A − G_Sᵀ D G_S)⁻¹ y = y' + Z_S (I − D G_S Z_S)⁻¹ D G_S y',   y' = A⁻¹ y,  Z_S = A⁻¹ G_Sᵀ,
    D = c_s blockdiag(Kⱼ),  c_s = (1+α_H)(1 + β_R γ/(βh)),

with an active set over S inside it (S from the previous step, solve, recompute S, until it
repeats; Z_j computed once per dropper, on its first slackening, and cached). The fixed point
stops with the reference's criterion (estimated error |Δu|·ρ/(1 − ρ) ≤ ``tolerance``, the first
increment being the change of the predictor): 2 solves per step on the EN 50318 mesh. A step
whose fixed point fails (under strong wind it can cycle between two slack sets) is redone in
numpy, under-relaxed, the slack set decided at each iterate's exact elongation
(:data:`FALLBACK_RELAXATION`; fmus/catenary/README.md §6.4).

Kernels (``kernel``): ``"compiled"`` runs each step as one call of the numba kernel
:func:`.kernels.step.fast_step` (the same equations fused into loops; the Woodbury active set on
the dropper DOFs only), through :class:`.compiled_step.CompiledStep` (its data as one record,
the calls, the codes turned into errors); ``"numpy"`` is :meth:`LinearDynamics._step_numpy`, the
same step in numpy passes: the reference this class reads as. Both give the same trajectory to
round-off (tested); the compiled one is the default of the fast path (fmus/catenary/README.md
§6.1 for the profile that chose it).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dpbtrf, dpbtrs

from .elements import bar_tangent_blocks, is_slack, transmitted
from .errors import CatenaryError, ConvergenceError
from .integrator import Dynamics, SteppingState, estimated_error, free_modes
from .parameters import KERNELS, PSEUDO_FORCE_AT
from .structure import Structure
from . import kernel_loader
from .compiled_step import CompiledStep
from .kernels.codes import AERO_ITERATE, AERO_LINEAR, AERO_MODES
from .aerodynamics import AERO_LIN_COLUMNS


#: the fallback of a step whose fixed point does not converge (fmus/catenary/README.md §6.4,
#: measured under wind): the fixed point under-relaxed by these factors in turn, the slack set
#: decided with each iterate's exact dropper elongation (not the previous iterate's); measured:
#: the plain iteration cycles between two slack sets (28 <-> 18 droppers, the same increment
#: after 25 or 200 iterates; relaxation 0.3-0.7 alone still cycles); this converges in 16-26
#: iterates at 0.5, and where 0.5 cycles too (70 m/s) at 0.3 in 51, 0.2 in 74, 0.1 in 145, to
#: the same step (9e-11 m)
FALLBACK_RELAXATION = (0.5, 0.25, 0.1)
#: [1] fixed-point iterates each relaxation of the fallback may take (measured need <= 145)
FALLBACK_ITERATIONS = 200

#: [1] share of the consistent mass in the cable elements' mass matrix (½: fourth-order
#: dispersion of the linear string element, see the module docstring)
MASS_MIXING = 0.5


def mixed_mass_matrix(structure: Structure, cable_mass: np.ndarray,
                      mixing: float = MASS_MIXING) -> sp.csr_matrix:
    """[kg] mass matrix: the structure's lumped masses plus ``mixing`` × (consistent − lumped)
    of every cable element; ``cable_mass`` [kg] is m_e·l_e per cable, shape (n_cable,).

    The correction of one element is m_e l_e (1/3 − 1/2) on its two diagonal blocks and
    m_e l_e/6 off the diagonal (consistent mass of the linear bar, m l/6 [[2, 1], [1, 2]] ⊗ I₃);
    total mass is unchanged.
    """
    s = structure
    nc = s.n_cable
    if cable_mass.shape != (nc,):
        raise CatenaryError(f"`cable_mass` must have {nc} entries (cables), got {cable_mass.shape}")
    c = mixing * cable_mass / 6.0
    comp = np.arange(3)
    da = (3 * s.elem_a[:nc, None] + comp).ravel()
    db = (3 * s.elem_b[:nc, None] + comp).ravel()
    cc = np.repeat(c, 3)
    rows = np.concatenate([da, db, da, db])
    cols = np.concatenate([da, db, db, da])
    vals = np.concatenate([-cc, -cc, cc, cc])
    corr = sp.coo_matrix((vals, (rows, cols)), shape=(s.n_dof, s.n_dof))
    return (sp.diags(s.mass) + corr).tocsr()


class LinearDynamics(SteppingState):
    """Fixed-step HHT-α integrator of the linearised structure with exact slack droppers.

    Same interface as :class:`~.integrator.Dynamics` (state u, v, a, integer step count,
    ``advance``, ``static_solve``, ``get_state``/``set_state``, ``modes``, ``energy``).
    """

    #: what a step changes (restoring these continues bit-identically); ``_aero_lin_wind``,
    #: ``_aero_lin``: the aerodynamic linearisation of ``aero_velocity = "linear"`` and the
    #: element wind it was made with (empty: none yet)
    STATE_FIELDS = ("u", "v", "a", "n_steps", "_g_prev", "_slack", "_aero_lin_wind",
                    "_aero_lin")

    def __init__(self, structure: Structure, cable_mass: np.ndarray, time_step: float,
                 rayleigh_alpha: float, rayleigh_beta: float, hht_alpha: float = 0.0,
                 tolerance: float = 1e-9, max_iterations: int = 25,
                 mass_mixing: float = MASS_MIXING, kernel: str = "compiled",
                 pseudo_force: str = "iterate", pseudo_force_tolerance: float = 0.0):
        if kernel not in KERNELS:
            raise CatenaryError(f"`kernel` must be one of {', '.join(KERNELS)}, got {kernel!r}")
        if pseudo_force not in PSEUDO_FORCE_AT:
            raise CatenaryError(f"`pseudo_force` must be one of {', '.join(PSEUDO_FORCE_AT)}, "
                                f"got {pseudo_force!r}")
        if pseudo_force == "predictor" and structure.aero_groups \
                and structure.aero_velocity == "iterate":
            raise CatenaryError(       # (CatenaryParams refuses it first, naming the values)
                "`pseudo_force` = 'predictor' needs `aero_velocity` = 'predictor' or 'linear' "
                "with wind")
        #: [N] the guarded predictor's bound (README §6.5): a step ends after its first
        #: iterate when the pseudo-force there differs from the predictor's by at most this at
        #: every DOF; -1 with ``pseudo_force = "iterate"`` (never: the plain fixed point)
        self.r_tol = float(pseudo_force_tolerance) if pseudo_force == "predictor" else -1.0
        if kernel == "compiled":
            kernel_loader.require_numba()        # before any work: the message says what to do
        self.kernel = kernel
        #: the kernel's ``with_wind`` code for a step with wind (from ``aero_velocity``; one
        #: table for the kernels and the parameters: :data:`.kernels.codes.AERO_MODES`)
        self._aero_mode = AERO_MODES[structure.aero_velocity]
        self._init_state(structure, time_step, rayleigh_alpha, rayleigh_beta, hht_alpha,
                         tolerance, max_iterations)
        s = structure
        free = s.free.astype(float)
        self._fixed = ~s.free
        dmask = sp.diags(free)
        self._m = (dmask @ mixed_mass_matrix(s, cable_mass, mass_mixing) @ dmask).tocsr()
        self._k0 = (dmask @ s.tangent(s.x0) @ dmask).tocsr()
        self._f0 = s.internal_force(s.x0)[0]
        self._f0[self._fixed] = 0.0
        # cables: force and tangent at x0, for the pseudo-force of their geometric nonlinearity
        self._fc0 = s.cable_internal_force(s.x0)
        self._kc0 = (dmask @ s.cable_tangent(s.x0) @ dmask).tocsr()
        # droppers: static force, direction, axial stiffness, 3×3 tangent blocks, DOFs
        nc = s.n_cable
        d, l, nn = s.bar_state(s.x0)
        self._n0 = nn[nc:].copy()
        self._e0 = d[nc:] / l[nc:, None]
        self._kd = s.elem_k[nc:].copy()
        self._kblk = bar_tangent_blocks(d[nc:], l[nc:], nn[nc:], self._kd)     # (J,3,3)
        comp = np.arange(3)
        self._dof_a = 3 * s.elem_a[nc:, None] + comp                             # (J,3)
        self._dof_b = 3 * s.elem_b[nc:, None] + comp
        if np.any(self._fixed[self._dof_a]) or np.any(self._fixed[self._dof_b]):
            raise CatenaryError("the fast solver needs every dropper end to be free")
        self._n0e0 = self._n0[:, None] * self._e0
        # anchored bars (steady arms): hinge → node at x0, N0 e0 and tangent block, for their
        # geometric nonlinearity in the pseudo-force (their linear part is in K0)
        ga, gl, gn = s.anchor_state(s.x0)
        self._g_d0, self._g_n0e0 = ga, ga * (gn / gl)[:, None]
        self._g_blk = bar_tangent_blocks(ga, gl, gn, s.anchor_k)
        self._ke = self._kd[:, None] * self._e0      # k e0ᵀ: axial force per relative motion
        a0 = 1.0 / (self.beta * self.h ** 2)
        self._cu = self.gamma / (self.beta * self.h)                     # v = w + cu·u
        self._cs = (1.0 + self.hht) * (1.0 + self.beta_r * self._cu)    # slack block factor
        amat = a0 * self._m + (1.0 + self.hht) * (self._cu * (self.alpha_r * self._m
                                                               + self.beta_r * self._k0)
                                                  + self._k0)
        amat = amat + sp.diags(self._fixed.astype(float))
        self._cb = self._factor_banded(amat)
        self._zcache: dict[int, np.ndarray] = {}
        self._slack = np.zeros(self._n0.size, dtype=bool)
        self._no_lin()
        self._g_prev = self.g(self.u, self.v, s.f_const, None, self._slack)
        #: steps taken by the relaxed fallback (:data:`FALLBACK_RELAXATION`), a diagnostic
        self.fallback_steps = 0
        #: the compiled kernel's side (``kernel = "compiled"``, :mod:`.compiled_step`), None for
        #: ``"numpy"``; :attr:`kernel_info` what loading it did
        self.compiled = None
        if kernel == "compiled":
            self.compiled = CompiledStep(self, d, l, nn, cable_mass, mass_mixing)
            self.kernel_info = self.compiled.warm_up(self)

    def _no_lin(self) -> None:
        """No aerodynamic linearisation (``aero_velocity = "linear"``): the next step with
        wind makes one."""
        self._aero_lin_wind = np.zeros((0, 3))
        self._aero_lin = np.zeros((0, AERO_LIN_COLUMNS))

    # -- linear algebra ---------------------------------------------------------------------
    def _factor_banded(self, a: sp.spmatrix) -> np.ndarray:
        coo = a.tocoo()
        keep = coo.row >= coo.col
        kd = self.s.bandwidth
        ab = np.zeros((kd + 1, a.shape[0]))
        np.add.at(ab, (coo.row[keep] - coo.col[keep], coo.col[keep]), coo.data[keep])
        cb, info = dpbtrf(ab, lower=1)
        if info != 0:
            raise ConvergenceError(f"effective matrix of the fast solver is not positive "
                                   f"definite (LAPACK dpbtrf info {info})", 0.0, 0, float("nan"))
        self.nlu += 1
        return cb

    def _solve(self, cb: np.ndarray, r: np.ndarray) -> np.ndarray:
        x, info = dpbtrs(cb, r, lower=1)
        if info != 0:  # pragma: no cover - only on malformed input
            raise CatenaryError(f"LAPACK dpbtrs failed with info {info}")
        return x

    def _z(self, j: int) -> np.ndarray:
        """A⁻¹ Gⱼᵀ (n_dof, 3), cached: the response to a unit relative force on dropper j."""
        z = self._zcache.get(j)
        if z is None:
            g = np.zeros((self.s.n_dof, 3))
            g[self._dof_b[j], [0, 1, 2]] = 1.0
            g[self._dof_a[j], [0, 1, 2]] = -1.0
            z = self._solve(self._cb, g)
            self._zcache[j] = z
        return z

    def _rel(self, x: np.ndarray) -> np.ndarray:
        """Gⱼ x for every dropper, shape (J, 3)."""
        return x[self._dof_b] - x[self._dof_a]

    # -- forces -----------------------------------------------------------------------------
    def dropper_total_force(self, u: np.ndarray, v: np.ndarray,
                            remainder: np.ndarray | float = 0.0) -> np.ndarray:
        """[N] axial force Tⱼ a dropper would transmit if taut (elastic + damping), (J,): the
        linearised force plus ``remainder`` (:meth:`dropper_remainder` at the current iterate,
        so that at convergence Tⱼ = k(l − l0) + β_R k e0·Gⱼu̇ with the exact elongation)."""
        return self._n0 + np.einsum("jk,jk->j", self._ke, self._rel(u + self.beta_r * v)) \
            + remainder

    def slack_count(self) -> int | None:
        """The number of droppers whose :meth:`dropper_force` is 0 in the current state, if
        the compiled step that made this state counted them, else None (count them from
        :meth:`dropper_force`)."""
        return self.compiled.slack_count() if self._counted() else None

    def _counted(self) -> bool:
        """The compiled step's dropper forces and count are the current state's."""
        return self.compiled is not None and self.compiled.counted(self.u, self._slack)

    def dropper_remainder(self, u: np.ndarray) -> np.ndarray:
        """[N] exact minus linearised axial dropper force at ``u``: k(l − l0) − (N0 + k e0·Gⱼu)."""
        s = self.s
        x = s.x0 + u
        d = x[self._dof_b] - x[self._dof_a]
        l = np.sqrt(np.einsum("jk,jk->j", d, d))
        return self._kd * (l - s.elem_l0[s.n_cable:]) - self._n0 \
            - np.einsum("jk,jk->j", self._ke, self._rel(u))

    def dropper_force(self, u: np.ndarray, slack: np.ndarray | None = None) -> np.ndarray:
        """[N] elastic axial force k(l − l0) of every dropper (exact elongation), exactly 0
        for the droppers of the slack set, (J,)."""
        if slack is None and u is self.u and self._counted():
            return self.compiled.last_dropper_forces()   # the compiled step's, for this state
        slack = self._slack if slack is None else slack
        if self.kernel == "compiled":
            return self.compiled.dropper_forces(u, slack)
        n = self._n0 + np.einsum("jk,jk->j", self._ke, self._rel(u)) + self.dropper_remainder(u)
        return transmitted(n, slack)

    def pseudo_force(self, u: np.ndarray, slack: np.ndarray) -> np.ndarray:
        """[N] the internal force beyond its linearisation at x0 (second order in u): the
        cables' f_c(x0 + u) − f_c(x0) − K_c0 u, plus for every taut dropper its exact force
        k(l − l0)·d/l minus N0 e0 + Kⱼ Gⱼ u (the pendulum geometry of the droppers under
        lateral motion); slack droppers transmit nothing (the active set removes them)."""
        s = self.s
        f = s.cable_internal_force(s.x0 + u) - self._fc0 - self._kc0 @ u
        x = s.x0 + u
        d = x[self._dof_b] - x[self._dof_a]                                   # (J,3)
        l = np.sqrt(np.einsum("jk,jk->j", d, d))
        fj = d * (self._kd * (l - s.elem_l0[s.n_cable:]) / l)[:, None] - self._n0e0 \
            - np.einsum("jab,jb->ja", self._kblk, self._rel(u))
        fj[slack] = 0.0
        f3 = f.reshape(-1, 3)
        f3[s.elem_b[s.n_cable:]] += fj        # droppers join distinct nodes: fancy add exact
        f3[s.elem_a[s.n_cable:]] -= fj
        if s.anchor_node.size:
            f3[s.anchor_node] += self._anchor_excess(u)
        return f

    def _anchor_excess(self, u: np.ndarray) -> np.ndarray:
        """[N] (G, 3) each anchored bar's force at x0 + u beyond its linearisation at x0 (its
        rotation about the hinge: a steady arm turned by the support's uplift), d = d0 + u_n
        from the hinge → node vector d0 at x0 (no difference of large coordinates)."""
        s = self.s
        un = u.reshape(-1, 3)[s.anchor_node]
        d = self._g_d0 + un
        l = np.sqrt(np.einsum("jk,jk->j", d, d))
        return d * (s.anchor_k * (l - s.anchor_l0) / l)[:, None] - self._g_n0e0 \
            - np.einsum("jab,jb->ja", self._g_blk, un)

    def g(self, u, v, f_ext, wind, slack) -> np.ndarray:
        """C v + f0 + K0 u + (cable pseudo-force) − (slack droppers' linear force) − f_ext
        − f_aero."""
        s = self.s
        g = self.alpha_r * (self._m @ v) + self._k0 @ (u + self.beta_r * v) + self._f0 - f_ext \
            + self.pseudo_force(u, slack)
        if slack.any():
            idx = np.nonzero(slack)[0]
            fj = self._n0e0[idx] + np.einsum("jab,jb->ja", self._kblk[idx],
                                             self._rel(u + self.beta_r * v)[idx])
            g3 = g.reshape(-1, 3)
            np.add.at(g3, s.elem_b[s.n_cable + idx], -fj)
            np.add.at(g3, s.elem_a[s.n_cable + idx], fj)
        if wind is not None:
            g -= s.aero_force(s.x0 + u, v, wind)
        g[self._fixed] = 0.0
        self.nfev += 1
        return g

    # -- state ------------------------------------------------------------------------------
    def reset_after_state_change(self, f_ext: np.ndarray, wind: np.ndarray | None) -> None:
        """After u, v, a were set from outside: slack set and HHT history term at u, v."""
        w = self.s.wind_at_elements(wind) if wind is not None else None
        self._slack = is_slack(self.dropper_total_force(self.u, self.v,
                                                        self.dropper_remainder(self.u)))
        self._no_lin()
        self._g_prev = self.g(self.u, self.v, f_ext, w, self._slack)

    # -- stepping ---------------------------------------------------------------------------
    def advance(self, n_sub: int, f_ext: np.ndarray, wind_el: np.ndarray | None):
        """Advance ``n_sub`` internal steps with the external load and the wind at the elements
        ``wind_el`` (:meth:`element_wind`; None: no wind) held constant."""
        for _ in range(n_sub):
            self._step(f_ext, wind_el)

    def element_wind(self, wind: np.ndarray) -> np.ndarray:
        """[m/s] the wind at the aerodynamic elements' midpoints from the wind (N, 3) at the
        points: :meth:`~.structure.Structure.wind_at_elements`, compiled with the compiled
        kernel (:meth:`.compiled_step.CompiledStep.wind_at_elements`: the same bits)."""
        if self.kernel == "compiled":
            out = self.compiled.wind_at_elements(wind)
            if out is not None:
                return out
        return self.s.wind_at_elements(wind)

    def _solve_slack(self, z: np.ndarray, w: np.ndarray, slack: np.ndarray, t_new: float,
                     remainder: np.ndarray, exact: bool = False):
        """u of (A − G_Sᵀ D G_S) u = b + G_Sᵀ q_S for the slack set consistent with u
        (active set from ``slack``); ``z`` = A⁻¹ b, ``w`` the velocity offset (v = w + cu·u);
        ``exact``: decide the set with the exact elongation at each u instead of ``remainder``
        (the fallback's)."""
        cu, br = self._cu, self.beta_r
        rel_w = self._rel(w)
        for it in range(self.max_iter):
            if slack.any():
                idx = np.nonzero(slack)[0]
                zs = np.concatenate([self._z(j) for j in idx], axis=1)      # (n, 3s)
                q = (1.0 + self.hht) * (self._n0e0[idx] + br * np.einsum(
                    "jab,jb->ja", self._kblk[idx], rel_w[idx]))
                y = z + zs @ q.ravel()
                # D G_S y' and D G_S Z_S, D = c_s blockdiag(K_j)
                gy = self._rel(y)[idx]                                        # (s,3)
                gz = (zs[self._dof_b[idx].ravel()] - zs[self._dof_a[idx].ravel()])  # (3s,3s)
                kb = self._cs * self._kblk[idx]                               # (s,3,3)
                ns = idx.size
                dgy = np.einsum("jab,jb->ja", kb, gy).ravel()
                dgz = np.einsum("jab,jbc->jac", kb, gz.reshape(ns, 3, 3 * ns)).reshape(3 * ns, 3 * ns)
                x = np.linalg.solve(np.eye(3 * ns) - dgz, dgy)
                u = y + zs @ x
            else:
                u = z
            v = w + cu * u
            new = is_slack(self.dropper_total_force(
                u, v, self.dropper_remainder(u) if exact else remainder))
            if np.array_equal(new, slack):
                return u, slack, it + 1
            slack = new
        if exact:       # the fallback's relaxed fixed point settles it (README §6.4)
            return u, slack, self.max_iter
        raise self._slack_unsettled(t_new)

    # -- the step's failures, worded once for both kernels --------------------------------
    def _slack_unsettled(self, t_new: float) -> ConvergenceError:
        return ConvergenceError(
            f"slack set of the droppers did not settle in {self.max_iter} iterations in the "
            f"step ending at t = {t_new:.6f} s", t_new, self.max_iter, float("nan"))

    @staticmethod
    def _diverged(t_new: float, iterations: int, norm: float) -> ConvergenceError:
        return ConvergenceError(
            f"fast solver diverged (non-finite increment) in the step ending at "
            f"t = {t_new:.6f} s", t_new, iterations, norm)

    def _not_converged(self, t_new: float, norm: float, slack: np.ndarray,
                       iterations: int | None = None) -> ConvergenceError:
        """``iterations``: the iterates taken (default ``max_iter``, the plain step's)."""
        n = self.max_iter if iterations is None else iterations
        return ConvergenceError(
            f"fast solver did not converge in {n} iterations in the step ending "
            f"at t = {t_new:.6f} s (last increment {norm:.3e} m, tolerance {self.tol:.1e} m, "
            f"{int(slack.sum())} slack droppers)", t_new, n, norm)

    def _step(self, f_ext, wind):
        try:
            if self.kernel == "compiled":
                self.compiled.step(self, f_ext, wind)
            else:
                self._step_numpy(f_ext, wind)
        except ConvergenceError as plain:
            # the state is unchanged by a failed step: redo it relaxed (README §6.4)
            for relax in FALLBACK_RELAXATION:
                try:
                    self._step_numpy(f_ext, wind, relax=relax)
                    break
                except ConvergenceError as relaxed:
                    last = relaxed
            else:
                raise ConvergenceError(
                    f"{plain.args[0]}; the relaxed fallback step (relaxations "
                    f"{', '.join(f'{r:g}' for r in FALLBACK_RELAXATION)}, exact slack decision) "
                    f"failed too: {last.args[0]}", plain.t, plain.iterations,
                    plain.residual) from None
            self.fallback_steps += 1

    def _step_numpy(self, f_ext, wind, relax=None):
        """One step in numpy passes; ``relax``: the fallback (:data:`FALLBACK_RELAXATION`,
        up to :data:`FALLBACK_ITERATIONS` iterates, the exact slack decision)."""
        h, beta, gamma, hht = self.h, self.beta, self.gamma, self.hht
        a0 = 1.0 / (beta * h * h)
        base_u = self.u + h * self.v + (0.5 - beta) * h * h * self.a
        base_v = self.v + (1.0 - gamma) * h * self.a
        w = base_v - self._cu * base_u
        # b = a0 M base_u − (1+α)[C w + f0 − f_ext] + α g_n   (+ (1+α) f_aero with wind)
        b = self._m @ (a0 * base_u - (1.0 + hht) * self.alpha_r * w) \
            - (1.0 + hht) * (self.beta_r * (self._k0 @ w) + self._f0 - f_ext) + hht * self._g_prev
        b[self._fixed] = 0.0
        t_new = (self.n_steps + 1) * h
        slack = self._slack
        # fixed point on the cables' pseudo-force (and the aerodynamic force, which depends on
        # the wire velocity): each iterate one banded solve with the constant factor
        u_it = base_u + beta * h * h * self.a            # predictor a_{n+1} = a_n
        v_it = base_v + gamma * h * self.a
        prev = None
        u_old = u_it         # the first increment is the first solve's change of the predictor
        iters = 0
        s = self.s
        guard = self.r_tol >= 0.0 and relax is None     # the fallback iterates to tol
        p_next = None        # the guarded predictor's pseudo-force at the first iterate
        lin_wind, lin = self._aero_lin_wind, self._aero_lin
        for k in range(self.max_iter if relax is None else FALLBACK_ITERATIONS):
            p = self.pseudo_force(u_it, slack) if p_next is None else p_next
            p_next = None
            rhs = b - (1.0 + hht) * p
            self.nfev += 1          # one evaluation of the nonlinear forces per iterate
            if wind is not None:
                if k == 0 and self._aero_mode == AERO_LINEAR:
                    if np.array_equal(lin_wind, wind):
                        f_aero = s.aero_force_linear(v_it, wind, lin)
                    else:
                        f_aero, lin = s.aero_linearisation(v_it, wind)
                        lin_wind = wind.copy()
                    aero = (1.0 + hht) * f_aero
                elif k == 0 or self._aero_mode == AERO_ITERATE:
                    aero = (1.0 + hht) * s.aero_force(s.x0, v_it, wind)
                rhs += aero
            rhs[self._fixed] = 0.0
            u, slack, it = self._solve_slack(self._solve(self._cb, rhs), w, slack, t_new,
                                             self.dropper_remainder(u_it), relax is not None)
            if relax is not None and k > 0:
                u = u_old + relax * (u - u_old)
            iters += it
            u_it, v_it = u, w + self._cu * u
            norm = float(np.max(np.abs(u - u_old)))
            if not np.isfinite(norm):
                raise self._diverged(t_new, k + 1, norm)
            err, _ = estimated_error(norm, prev)
            if err <= self.tol:
                break
            if guard and k == 0:
                p_next = self.pseudo_force(u, slack)    # (nfev counts iterates, as compiled)
                p_next[self._fixed] = 0.0
                p_pred = p.copy()
                p_pred[self._fixed] = 0.0
                if np.max(np.abs(p_next - p_pred)) <= self.r_tol:    # NaN: not accepted
                    break
            prev = norm
            u_old = u
        else:
            raise self._not_converged(t_new, norm, slack, k + 1)
        self.last_iterations = iters
        a = (u - base_u) * a0
        v = base_v + gamma * h * a
        if hht != 0.0:
            # from M a_{n+1} + (1+α) g_{n+1} − α g_n = 0 (exact for the solved step)
            self._g_prev = (hht * self._g_prev - self._m @ a) / (1.0 + hht)
        self.u, self.v, self.a = u, v, a
        self._slack = slack
        self._aero_lin_wind, self._aero_lin = lin_wind, lin
        self.n_steps += 1

    # -- statics, modes, energy ---------------------------------------------------------------
    def static_solve(self, f_ext: np.ndarray, wind: np.ndarray | None = None,
                     tolerance: float = 1e-10, max_iterations: int = 60) -> np.ndarray:
        """[m] static displacement under ``f_ext`` (+ wind at rest) of the same model as the
        dynamics: K0, the cables' pseudo-force (fixed point) and the slack droppers of that
        state (active set; K0 is refactorised without them when the set changes). Does not
        change the dynamic state."""
        s = self.s
        if s.anchor_node.size:
            # steady-arm bars: the fixed point on K0 diverges (without the mass term an arm's
            # turn about its hinge, against its axial stiffness, is no small perturbation of
            # K0: measured on the seed line at 20 m/s). The static equilibrium of this model is
            # the exact one (p is exact, the slack droppers exact at rest): the reference's
            # Newton on the same structure gives it
            return Dynamics(s, self.h, 0.0, 0.0).static_solve(f_ext, wind, tolerance)
        zero = np.zeros(s.n_dof)
        rhs = f_ext - self._f0
        if wind is not None:
            rhs = rhs + s.aero_force(s.x0, zero, s.wind_at_elements(wind))
        rhs[self._fixed] = 0.0
        slack = np.zeros(self._n0.size, dtype=bool)
        cb = self._static_factor(slack)
        u = zero
        for _ in range(max_iterations):
            r = rhs - self.pseudo_force(u, slack)
            for j in np.nonzero(slack)[0]:
                r[self._dof_b[j]] += self._n0e0[j]
                r[self._dof_a[j]] -= self._n0e0[j]
            r[self._fixed] = 0.0
            u_new = self._solve(cb, r)
            new = is_slack(self.dropper_total_force(u_new, zero, self.dropper_remainder(u)))
            change = float(np.max(np.abs(u_new - u)))
            u = u_new
            if not np.array_equal(new, slack):
                slack = new
                cb = self._static_factor(slack)
            elif change <= tolerance:
                return u
        # the fixed point on K0 crawls where the wind load is large against the span's
        # stiffness (measured: 60 m spans at a 31.6 m/s peak, 60 iterations not enough). The
        # equilibrium it seeks is the exact one (K0 u + p(u) is the exact internal force, the
        # slack droppers exact at rest), so the reference's Newton on the same structure
        # gives it; only a solve that failed takes this path (a converging one keeps its bits)
        try:
            return Dynamics(s, self.h, 0.0, 0.0).static_solve(f_ext, wind, tolerance)
        except ConvergenceError as exc:
            raise ConvergenceError(
                f"static solve of the fast solver did not converge in {max_iterations} "
                f"iterations, nor the reference's Newton on the same structure ({exc.args[0]})",
                float("nan"), max_iterations, float("nan")) from exc

    def _static_factor(self, slack: np.ndarray) -> np.ndarray:
        """Banded factor of K0 without the blocks of the ``slack`` droppers."""
        k = self._k0
        idx = np.nonzero(slack)[0]
        if idx.size:
            dofs = np.concatenate([self._dof_a[idx], self._dof_b[idx]], axis=1)    # (s,6)
            blk = np.concatenate([np.concatenate([self._kblk[idx], -self._kblk[idx]], 2),
                                  np.concatenate([-self._kblk[idx], self._kblk[idx]], 2)], 1)
            rows = np.repeat(dofs, 6, axis=1).ravel()
            cols = np.tile(dofs, (1, 6)).ravel()
            k = k - sp.coo_matrix((blk.ravel(), (rows, cols)), shape=k.shape)
        return self._factor_banded(k + sp.diags(self._fixed.astype(float)))

    def modes(self, n_modes: int = 20, u: np.ndarray | None = None):
        """Natural frequencies [Hz] and M-normalised shapes of the linear structure (all
        droppers taut), mixed mass."""
        s = self.s
        free = np.nonzero(s.free)[0]
        return free_modes(self._k0[free][:, free], self._m[free][:, free], free, s.n_dof, n_modes)

    def energy(self):
        """[J] kinetic ½vᵀMv and potential ½uᵀK0u + (f0 − f_const)·u (all droppers taut)."""
        kinetic = 0.5 * float(self.v @ (self._m @ self.v))
        potential = 0.5 * float(self.u @ (self._k0 @ self.u)) + float(
            (self._f0 - self.s.f_const) @ self.u)
        return kinetic, potential
