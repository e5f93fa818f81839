"""The compiled step of the fast path (``kernel = "compiled"``): the kernel's data assembled
once from a :class:`~.linear_dynamics.LinearDynamics` as one record
(:class:`.kernels.record.StepRecord`), the calls of :func:`.kernels.step.fast_step` and of the
compiled dropper forces and element wind, the kernel's codes turned into the model's errors.

The step's equations, and the numpy reference the kernel equals to round-off, are
:class:`~.linear_dynamics.LinearDynamics`'s; the kernels are loaded from their cached copy
(:mod:`.kernel_loader`). Not part of a state: the record holds constants of the structure and
the cache of the slack droppers' columns, rebuilt on demand.
"""

from __future__ import annotations

import time

import numpy as np

from . import kernel_loader
from .elements import bar_tangent_blocks
from .errors import CatenaryError


class CompiledStep:
    """The compiled kernel's side of a :class:`~.linear_dynamics.LinearDynamics` ``dyn``
    (its arrays at x0: ``d``, ``l``, ``nn`` the bar vectors, lengths and forces)."""

    def __init__(self, dyn, d, l, nn, cable_mass, mixing):
        s = dyn.s
        nc = s.n_cable
        c = np.ascontiguousarray
        kern = kernel_loader.load_kernels()
        ia = s.elem_a.astype(np.int64)
        ib = s.elem_b.astype(np.int64)
        # K0's dropper blocks as Structure.tangent builds them (a dropper slack at x0 has none)
        kt = np.where(nn[nc:] > 0.0, s.elem_k[nc:], 0.0)
        fac, fac_d2 = kern.scaled_factor(c(dyn._cb.T), c(1.0 / dyn._cb[0]))
        #: the record's arrays and scalars of the structure (:meth:`record` adds the
        #: integrator's and the column store)
        self.data = {
            "fixed_idx": np.flatnonzero(dyn._fixed).astype(np.int64),
            "mass": c(np.where(dyn._fixed, 0.0, s.mass)), "c_mc": c(mixing * cable_mass / 6.0),
            "f0": c(dyn._f0), "x0": c(s.x0), "fac": fac, "fac_d2": fac_d2,
            "c_st": int(s.cable_stride), "c_a": c(ia[:nc]), "c_b": c(ib[:nc]),
            # the cables' compact record (bar vector, length, stiffness terms at x0: 8 rows)
            "c_rec": c(kern.cable_record(d[:nc], l[:nc], s.elem_l0[:nc], s.elem_k[:nc])),
            "d_a": c(ia[nc:]), "d_b": c(ib[nc:]), "d_l0": c(s.elem_l0[nc:]),
            "d_k": c(dyn._kd), "d_n0": c(dyn._n0), "d_n0e0": c(dyn._n0e0),
            "d_ke": c(dyn._ke), "d_blk": c(dyn._kblk),
            "d_blk0": c(bar_tangent_blocks(d[nc:], l[nc:], nn[nc:], kt)),
            "s_dof": c(s.spring_dof, np.int64), "s_k": c(s.spring_k, float),
            **self._anchor_data(s),
            **self._aero_data(s.aero_layout),
        }
        layout = s.aero_layout
        # the wind points' interpolation to the element midpoints (wind_at_elements)
        zi = np.zeros(0, dtype=np.int64)
        self._w_i0 = zi if layout is None else c(layout.wind_i0, np.int64)
        self._w_i1 = zi if layout is None else c(layout.wind_i1, np.int64)
        self._w_w1 = np.zeros(0) if layout is None else c(layout.wind_w1.ravel())
        self._w_points = (int(max(self._w_i0.max(), self._w_i1.max())) + 1
                          if self._w_i0.size else 0)
        self._args = None          # tuple(record), built at the first step (:meth:`args`)
        self._no_wind = np.zeros((0, 3))
        # the step's dropper forces and slack count at its new state, and that state's
        # (u, slack) arrays (state arrays are replaced, never changed in place: get_state's
        # rule, so their identity tells whether the two are still the current state's; None:
        # no such step since the last change)
        self._dforce = np.zeros(dyn._n0.size)
        self._dcount = np.zeros(1, dtype=np.int64)
        self._dforce_of = None

    @staticmethod
    def _anchor_data(s) -> dict:
        """The record's anchored bars (steady arms): node DOFs and tangent blocks at x0."""
        c = np.ascontiguousarray
        da, la, na = s.anchor_state(s.x0)
        return {"g_dof": c(3 * s.anchor_node, np.int64),
                "g_blk": c(bar_tangent_blocks(da, la, na, s.anchor_k).reshape(-1, 3, 3)),
                "g_d0": c(da.reshape(-1, 3)), "g_l0": c(s.anchor_l0, float),
                "g_k": c(s.anchor_k, float),
                "g_n0e0": c((da * (na / la)[:, None]).reshape(-1, 3))}

    @staticmethod
    def _aero_data(layout) -> dict:
        """The record's wind elements and tables (empty without wind sections)."""
        c = np.ascontiguousarray
        if layout is None:
            zi, zf = np.zeros(0, dtype=np.int64), np.zeros(0)
            return {"w_a": zi, "w_b": zi, "w_ny": np.zeros((0, 3)), "w_half_coef": zf,
                    "w_group": zi, "t_alpha": zf, "t_cd": zf, "t_cl": zf,
                    "t_off": np.zeros(1, dtype=np.int64), "t_const": np.zeros(0, dtype=bool),
                    "s_speed": zf, "s_cd": zf, "s_off": np.zeros(1, dtype=np.int64),
                    "s_ref": zf}
        tabs = layout.tables
        t_off = np.cumsum([0] + [t.alpha_deg.size for t in tabs])
        s_off = np.cumsum([0] + [0 if t.speed is None else t.speed.size for t in tabs])
        cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)  # noqa: E731
        return {
            "w_a": c(layout.node_a, np.int64), "w_b": c(layout.node_b, np.int64),
            "w_ny": c(layout.ny), "w_half_coef": c(0.5 * layout.coef),
            "w_group": c(layout.group, np.int64),
            "t_alpha": c(cat([t.alpha_deg for t in tabs])), "t_cd": c(cat([t.cd for t in tabs])),
            "t_cl": c(cat([t.cl for t in tabs])), "t_off": c(t_off, np.int64),
            "t_const": np.array([t.constant for t in tabs]),
            "s_speed": c(cat([t.speed for t in tabs if t.speed is not None])),
            "s_cd": c(cat([t.cd_speed for t in tabs if t.speed is not None])),
            "s_off": c(s_off, np.int64),
            "s_ref": np.array([1.0 if t.speed is None else float(t.cd_reference) for t in tabs]),
        }

    def record(self, dyn):
        """The kernel's :class:`~.kernels.record.StepRecord` of ``dyn`` (the column store of the
        slack droppers allocated with it: ``np.empty``, so only the rows of a dropper's stored
        window are ever touched)."""
        nj, n = dyn._n0.size, dyn.s.n_dof
        kern = kernel_loader.load_kernels()
        return kern.record.make_record(
            h=dyn.h, beta=dyn.beta, gamma=dyn.gamma, hht=dyn.hht, alpha_r=dyn.alpha_r,
            beta_r=dyn.beta_r, cu=dyn._cu, cs=dyn._cs, tol=dyn.tol, max_iter=dyn.max_iter,
            r_tol=dyn.r_tol, zstore=np.empty((nj, n, 3)), zhave=np.zeros(nj, dtype=bool),
            zwin=np.zeros((nj, 2), dtype=np.int64), zg=np.empty((nj, nj, 3, 3)), **self.data)

    def args(self, dyn) -> tuple:
        """``tuple(record)``, built once (why a tuple: :mod:`.kernels.record`); ``forget``
        after a change of ``dyn``'s constants."""
        if self._args is None:
            self._args = tuple(self.record(dyn))
        return self._args

    def forget(self) -> None:
        """Build the record again at the next step (after a change of the integrator's
        constants, e.g. ``r_tol``)."""
        self._args = None

    def call(self, dyn, f_ext, wind):
        """The kernel's step from ``dyn``'s state (its result tuple, nothing changed but the
        dropper forces' buffer)."""
        if wind is None:
            wind_mid = self._no_wind
        else:
            wind_mid = np.ascontiguousarray(wind, dtype=float)
            n_aero = self.data["w_a"].size
            if wind_mid.shape != (n_aero, 3):
                raise CatenaryError(f"wind at the elements must have shape ({n_aero}, 3), "
                                    f"got {wind_mid.shape}")
        self._dforce_of = None           # the kernel may write them for another state
        return kernel_loader.load_kernels().fast_step(
            dyn.u, dyn.v, dyn.a, dyn._g_prev, dyn._slack,
            np.ascontiguousarray(f_ext, dtype=float),
            0 if wind is None else dyn._aero_mode, wind_mid, dyn._aero_lin_wind, dyn._aero_lin,
            self._dforce, self._dcount, self.args(dyn))

    def step(self, dyn, f_ext, wind) -> None:
        """One step of ``dyn`` (same equations as its ``_step_numpy``); a failure raises the
        model's :class:`~.errors.ConvergenceError` (worded by ``dyn``), the state unchanged."""
        k = kernel_loader.load_kernels()
        u, v, a, g_prev, slack, status, n_it, iters, norm, lin_wind, lin = self.call(
            dyn, f_ext, wind)
        dyn.nfev += n_it
        t_new = (dyn.n_steps + 1) * dyn.h
        if status == k.SLACK_UNSETTLED:
            raise dyn._slack_unsettled(t_new)
        if status == k.DIVERGED:
            raise dyn._diverged(t_new, n_it, norm)
        if status == k.NOT_CONVERGED:
            raise dyn._not_converged(t_new, norm, slack)
        dyn.last_iterations = iters
        dyn.u, dyn.v, dyn.a, dyn._g_prev = u, v, a, g_prev
        dyn._slack = slack
        dyn._aero_lin_wind, dyn._aero_lin = lin_wind, lin
        self._dforce_of = (u, slack)
        dyn.n_steps += 1

    def warm_up(self, dyn) -> dict:
        """Compile the step (or load it from numba's cache) now, at the model's build, not in
        the first step: one step of the unloaded structure at rest, its result discarded
        (state and counters unchanged). Returns the kernel's info: the cache folder, whether
        it persists, the seconds of the module's import (0 if this process had it) and of this
        first call (compilation, or loading numba's cache, once per process)."""
        had = kernel_loader._LOADED is not None
        t0 = time.perf_counter()
        kernel_loader.load_kernels()
        t1 = time.perf_counter()
        self.call(dyn, dyn.s.f_const, None)
        self.dropper_forces(dyn.u, dyn._slack)
        info = kernel_loader.LOAD_INFO
        out = {"folder": info["folder"], "persistent": info["persistent"],
               "import_s": 0.0 if had else t1 - t0, "first_call_s": time.perf_counter() - t1}
        kernel_loader.mark_compiled(out["import_s"] + out["first_call_s"])  # once a process
        return out

    def counted(self, u, slack) -> bool:
        """The last step's dropper forces and count are those of the state (``u``, ``slack``)."""
        of = self._dforce_of
        return of is not None and of[0] is u and of[1] is slack

    def slack_count(self) -> int:
        """The number of droppers whose force is 0 at the last step's state (see
        :meth:`counted`)."""
        return int(self._dcount[0])

    def last_dropper_forces(self) -> np.ndarray:
        """[N] the last step's dropper forces (a copy; see :meth:`counted`)."""
        return self._dforce.copy()

    def dropper_forces(self, u, slack) -> np.ndarray:
        """[N] :func:`.kernels.slack.dropper_forces` at ``u`` with the slack set ``slack``."""
        kd = self.data
        out = np.empty(kd["d_a"].size)
        kernel_loader.load_kernels().dropper_forces(
            np.ascontiguousarray(u, dtype=float), np.ascontiguousarray(slack, dtype=bool),
            kd["x0"], kd["d_a"], kd["d_b"], kd["d_l0"], kd["d_k"], kd["d_n0"], kd["d_ke"], out)
        return out

    def wind_at_elements(self, wind):
        """[m/s] :func:`.kernels.aerodynamics.wind_at_elements` (the same operations as
        :func:`~.aerodynamics.wind_at_elements`, the same bits; the numpy gathers cost
        ≈ 0.13–0.27 ms per call on the seed §6.1 mesh's 4 000 wind elements), or None when
        ``wind`` is not an array it takes (the caller then takes numpy's)."""
        wind = np.asarray(wind)
        if (self._w_points and wind.dtype == np.float64 and wind.ndim == 2
                and wind.shape[1] == 3 and wind.shape[0] >= self._w_points):
            out = np.empty((self._w_i0.size, 3))
            kernel_loader.load_kernels().wind_at_elements(
                np.ascontiguousarray(wind), self._w_i0, self._w_i1, self._w_w1, out)
            return out
        return None

    def __getstate__(self):
        # the record holds the column store of the slack droppers, a cache of the constant
        # factor (up to J·n·3 values): not copied, rebuilt on demand
        state = self.__dict__.copy()
        state["_args"] = None
        return state
