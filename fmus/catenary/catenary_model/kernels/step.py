"""One HHT-α step of the fast path in one call (numba): :func:`fast_step`.

    b  = M (a0 ũ − (1+α) α_R w) − (1+α)[β_R K0 w + f0 − f_ext] + α g_n,   a0 = 1/(βh²),
    u_{k+1} = (A − G_Sᵀ D G_S)⁻¹ (b − (1+α) p(u_k) + (1+α) f_aero)        (fixed point)
    a_{n+1} = a0 (u_{n+1} − ũ),  v_{n+1} = ṽ + γ h a_{n+1},  g_{n+1} = (α g_n − M a_{n+1})/(1+α)

(ũ, ṽ the Newmark predictions, w = ṽ − cu ũ; equations in :mod:`..linear_dynamics`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .aerodynamics import _same_wind, aero_force, aero_linear, aero_linearise
from .banded import _increment, step_solve
from .codes import (AERO_ITERATE, AERO_LINEAR, AERO_PREDICTOR, DIVERGED, LIN_COLUMNS,
                    NO_WIND, NOT_CONVERGED, OK)
from .forces import (_add_anchor_excess, _add_block_products_scaled, _add_cable_blocks,
                     _add_consistent, _add_node_blocks, _add_pseudo_force, _cable_block,
                     _consistent_one)
from .record import StepRecord
from .slack import _slack_solve, dropper_forces


@njit(cache=True, error_model="numpy")
def fast_step(u, v, a, g_prev, slack, f_ext, with_wind, wind_mid, lin_wind, lin, dforce, dcount,
              constants):
    """One HHT-α step of the fast path. Returns (u, v, a, g_prev, slack, status, iterates,
    active-set iterations, last increment norm, lin_wind, lin); the inputs are not changed
    (new arrays, but for ``zstore``/``zhave``/``zwin``/``zg``, the cache of the slack droppers'
    columns A⁻¹Gⱼᵀ). ``constants``: ``tuple(record)`` of a :class:`.record.StepRecord`
    (:mod:`.record`: its fields, and why a plain tuple).
    ``with_wind``: :data:`NO_WIND`, :data:`AERO_ITERATE` (the aerodynamic force at every
    iterate's velocity), :data:`AERO_PREDICTOR` (once, at the predictor's velocity) or
    :data:`AERO_LINEAR` (once, at the predictor's velocity, by :func:`aero_linear` from the
    linearisation ``lin`` made with the element wind ``lin_wind``; when ``wind_mid`` differs
    from ``lin_wind`` (or ``lin_wind`` is empty), by :func:`aero_linearise`, which also makes
    the new linearisation, returned with a copy of ``wind_mid``; otherwise the two are
    returned as given).
    ``dforce`` (J,), ``dcount`` (1,): written only by a step that ends OK, with the droppers'
    forces at the new state as :func:`dropper_forces` gives them and the count of those that
    are 0 (``J − count_nonzero``: a NaN counts as not 0), the FMU's ``dropper_force`` and
    ``slack_droppers`` without a second call (the caller knows which state they belong to).
    ``r.r_tol`` [N] (``pseudo_force = "predictor"``; < 0: off, the plain fixed point): the step
    ends after its first iterate when the pseudo-force there differs from the predictor's by at
    most ``r.r_tol`` at every DOF; otherwise it goes on exactly as the plain fixed point (the
    pseudo-force at the first iterate is the second iterate's).

    Vector passes per step (n entries): one node pass over u, v, a (the Newmark predictions,
    w, b's lumped and load parts, the zeroed pseudo-force buffer and, with the cables' stride,
    each cable's consistent mass and K0 w scattered into b right after its second node; the
    droppers' K0 blocks and the springs after it); per iterate the pseudo-force (element loop
    on the compact cable record), one solve that forms its right-hand side as it reads it,
    zeroes the buffer again and measures the increment (a separate pass only when slack
    droppers corrected u); at the end one pass for a, v (with HHT-α and the stride, M a and
    g_{n+1} in the same pass)."""
    r = StepRecord(*constants)
    w, u_it, v_it, b, p = _right_hand_side(u, v, a, g_prev, f_ext, with_wind, r)
    status, un, cur, k_done, iters, norm, lin_wind_new, lin_new = _fixed_point(
        w, u_it, v_it, b, p, slack, with_wind, wind_mid, lin_wind, lin, r)
    if status != OK:
        return u, v, a, g_prev, cur, status, k_done, iters, norm, lin_wind, lin
    a_new, v_new, g_new = _new_state(u, v, a, g_prev, un, r)
    dropper_forces(un, cur, r.x0, r.d_a, r.d_b, r.d_l0, r.d_k, r.d_n0, r.d_ke, dforce)
    nonzero = 0
    for j in range(dforce.size):
        if dforce[j] != 0.0:
            nonzero += 1
    dcount[0] = dforce.size - nonzero
    return un, v_new, a_new, g_new, cur, OK, k_done, iters, norm, lin_wind_new, lin_new


@njit(cache=True, error_model="numpy")
def _right_hand_side(u, v, a, g_prev, f_ext, with_wind, r):
    """(w, u_it, v_it, b, p) of the step: the offset of the velocity (v = w + cu·u), the
    predictor's u and (with wind) v, the right-hand side b and the zeroed pseudo-force buffer."""
    h, beta, gamma, hht, cu = r.h, r.beta, r.gamma, r.hht, r.cu
    mass, f0, c_st, c_mc, c_rec = r.mass, r.f0, r.c_st, r.c_mc, r.c_rec
    n = u.size
    a0 = 1.0 / (beta * h * h)
    opa = 1.0 + hht
    w = np.empty(n)
    t = np.empty(n)
    u_it = np.empty(n)
    v_it = np.empty(n if with_wind else 0)
    b = np.empty(n)
    p = np.empty(n)                        # the pseudo-force buffer, zeroed here
    # b = M (a0 base_u − (1+α) α_R w) − (1+α)[β_R K0 w + f0 − f_ext] + α g_n: its lumped and
    # load parts per DOF, the cables' consistent mass and K0 w scattered into it; with the
    # stride, cable e (nodes e, e + c_st) right after node e + c_st's predictions, in one pass
    ob = -opa * r.beta_r
    bh = (0.5 - beta) * h * h
    gh = (1.0 - gamma) * h
    oar = opa * r.alpha_r
    bhh = beta * h * h
    gmh = gamma * h
    s3 = 3 * c_st
    for node in range(n // 3):
        i3 = 3 * node
        for i in range(i3, i3 + 3):
            ai = a[i]
            bu = u[i] + h * v[i] + bh * ai
            bv = v[i] + gh * ai
            wi = bv - cu * bu
            w[i] = wi
            ti = a0 * bu - oar * wi
            t[i] = ti
            bi = mass[i] * ti - opa * (f0[i] - f_ext[i])
            if hht != 0.0:                 # the same bits: + 0·g_n is + 0
                bi += hht * g_prev[i]
            b[i] = bi
            p[i] = 0.0
            u_it[i] = bu + bhh * ai        # predictor a_{n+1} = a_n
            if with_wind:
                v_it[i] = bv + gmh * ai
        if c_st > 0 and node >= c_st:      # cable e = node − c_st: nodes e and node
            e = node - c_st
            _consistent_one(t, c_mc[e], i3 - s3, i3, b)
            _cable_block(w, c_rec, e, i3 - s3, i3, ob, b)
    if c_st == 0:
        _add_consistent(t, c_st, r.c_a, r.c_b, c_mc, b)
        _add_cable_blocks(w, c_st, r.c_a, r.c_b, c_rec, ob, b)
    _add_block_products_scaled(w, r.d_a, r.d_b, r.d_blk0, ob, b)
    s_dof, s_k = r.s_dof, r.s_k
    for k in range(s_dof.size):
        b[s_dof[k]] += ob * (s_k[k] * w[s_dof[k]])
    _add_node_blocks(w, r.g_dof, r.g_blk, ob, b)
    for i in r.fixed_idx:
        b[i] = 0.0
    return w, u_it, v_it, b, p


@njit(cache=True, error_model="numpy")
def _pseudo_force(u_it, cur, r, p, rem):
    """p += the pseudo-force at ``u_it`` (slack set ``cur``), 0 at the fixed DOFs; the droppers'
    remainder into ``rem``."""
    _add_pseudo_force(u_it, cur, r.x0, r.c_st, r.c_a, r.c_b, r.c_rec, r.d_a, r.d_b, r.d_l0,
                      r.d_k, r.d_n0, r.d_n0e0, r.d_ke, r.d_blk, p, rem)
    _add_anchor_excess(u_it, r.g_dof, r.g_d0, r.g_l0, r.g_k, r.g_n0e0, r.g_blk, p)
    for i in r.fixed_idx:                      # b is 0 there: the rhs is 0 too
        p[i] = 0.0


@njit(cache=True, error_model="numpy")
def _aero(v_it, wind_mid, with_wind, k, relinearise, lin, lin_new, r, fa):
    """The iterate ``k``'s aerodynamic force into ``fa`` (0 at the fixed DOFs), when
    ``with_wind`` asks for one there (every iterate, or the first only; else ``fa`` is left)."""
    if with_wind == AERO_ITERATE or (with_wind == AERO_PREDICTOR and k == 0):
        aero_force(v_it, wind_mid, r.w_a, r.w_b, r.w_ny, r.w_half_coef, r.w_group, r.t_alpha,
                   r.t_cd, r.t_cl, r.t_off, r.t_const, r.s_speed, r.s_cd, r.s_off, r.s_ref, fa)
    elif with_wind == AERO_LINEAR and k == 0:
        if relinearise:
            aero_linearise(v_it, wind_mid, r.w_a, r.w_b, r.w_ny, r.w_half_coef, r.w_group,
                           r.t_alpha, r.t_cd, r.t_cl, r.t_off, r.t_const, r.s_speed, r.s_cd,
                           r.s_off, r.s_ref, fa, lin_new)
        else:
            aero_linear(v_it, wind_mid, r.w_a, r.w_b, r.w_ny, lin, fa)
    else:
        return
    for i in r.fixed_idx:
        fa[i] = 0.0


@njit(cache=True, error_model="numpy")
def _fixed_point(w, u_it, v_it, b, p, slack, with_wind, wind_mid, lin_wind, lin, r):
    """The fixed point on the pseudo-force (and the aerodynamic force) from the predictor
    ``u_it``: (status, u, slack set, iterates, active-set iterations, last increment norm —
    NaN when the step failed before measuring one —, lin_wind, lin)."""
    n = u_it.size
    opa = 1.0 + r.hht
    u_old = u_it
    fa = np.empty(n if with_wind else 0)
    lin_new, lin_wind_new = lin, lin_wind
    relinearise = with_wind == AERO_LINEAR and not _same_wind(lin_wind, wind_mid)
    if relinearise:
        lin_new = np.empty((r.w_a.size, LIN_COLUMNS))
        lin_wind_new = wind_mid.copy()
    rem = np.empty(r.d_a.size)
    guard = r.r_tol >= 0.0
    p_pred = np.empty(n if guard else 0)   # the predictor's pseudo-force (the solve zeroes p)
    have_p = False                         # p holds this iterate's pseudo-force already
    cur = slack
    prev = -1.0
    iters = 0
    norm = 0.0
    un = u_it
    status = NOT_CONVERGED
    k_done = 0
    for k in range(r.max_iter):
        k_done = k + 1
        if not have_p:
            _pseudo_force(u_it, cur, r, p, rem)
        have_p = False
        if guard and k == 0:
            for i in range(n):
                p_pred[i] = p[i]
        _aero(v_it, wind_mid, with_wind, k, relinearise, lin, lin_new, r, fa)
        un = np.empty(n)
        norm, finite = step_solve(r.fac, r.fac_d2, b, p, fa, opa, with_wind != NO_WIND, u_old,
                                  un)
        if not finite:      # before the slack set: its small solve refuses non-finite input
            return DIVERGED, un, cur, k_done, iters, np.nan, lin_wind_new, lin_new
        cur, it, st = _slack_solve(un, w, cur, rem, r.fac, r.fac_d2, r.zstore, r.zhave, r.zwin,
                                   r.zg, r.d_a, r.d_b, r.d_n0, r.d_n0e0, r.d_ke, r.d_blk, r.hht,
                                   r.beta_r, r.cu, r.cs, r.max_iter)
        iters += it
        if st != OK:
            return st, un, cur, k_done, iters, np.nan, lin_wind_new, lin_new
        if np.any(cur):                      # the slack correction changed u: again
            norm, finite = _increment(un, u_old, 0, un.size)
        if with_wind == AERO_ITERATE:        # the aerodynamic force's velocity
            for i in range(n):
                v_it[i] = w[i] + r.cu * un[i]
        if not finite or not math.isfinite(norm):
            last = np.nan if not finite else norm
            return DIVERGED, un, cur, k_done, iters, last, lin_wind_new, lin_new
        # estimated error |Δu| ρ/(1 − ρ) (integrator.estimated_error)
        if prev < 0.0:
            err = norm
        else:
            rate = norm / prev if prev > 0.0 else 0.0
            err = norm * rate / (1.0 - rate) if rate < 1.0 else np.inf
        u_it = un
        if err <= r.tol:
            status = OK
            break
        if guard and k == 0:
            # the guarded predictor: the pseudo-force at the first iterate (the second
            # iterate's, as the plain loop would make it) against the predictor's
            _pseudo_force(un, cur, r, p, rem)
            have_p = True
            # max |p − p_pred| (a max is exact in any order: :func:`_increment`'s four in
            # flight, ≈ 11 µs instead of ≈ 17 for one compare chain over the seed §6.1 mesh);
            # a NaN never accepted
            dev, same_finite = _increment(p, p_pred, 0, n)
            if same_finite and dev <= r.r_tol:
                status = OK
                break
        prev = norm
        u_old = un
    return status, un, cur, k_done, iters, norm, lin_wind_new, lin_new


@njit(cache=True, error_model="numpy")
def _new_state(u, v, a, g_prev, un, r):
    """(a, v, g) at the step's end from its solved u ``un``: a_{n+1} = a0 (u_{n+1} − ũ),
    v_{n+1} = ṽ + γ h a_{n+1}, and with HHT-α g_{n+1} = (α g_n − M a_{n+1})/(1+α)."""
    h, beta, gamma, hht, c_st = r.h, r.beta, r.gamma, r.hht, r.c_st
    mass, c_mc = r.mass, r.c_mc
    n = u.size
    a0 = 1.0 / (beta * h * h)
    opa = 1.0 + hht
    bh = (0.5 - beta) * h * h
    gh = (1.0 - gamma) * h
    gmh = gamma * h
    a_new = np.empty(n)
    v_new = np.empty(n)
    g_new = np.empty(n) if hht != 0.0 else g_prev
    if hht != 0.0 and c_st > 0:
        # a, v, M a and g_{n+1} = (α g_n − M a_{n+1})/(1+α) in one pass: cable e's consistent
        # mass after node e + c_st, node e final then (the same operations, in the same order)
        s3 = 3 * c_st
        for node in range(n // 3):
            i3 = 3 * node
            for i in range(i3, i3 + 3):
                bu = u[i] + h * v[i] + bh * a[i]         # the predictor's base again
                ai = (un[i] - bu) * a0
                a_new[i] = ai
                v_new[i] = (v[i] + gh * a[i]) + gmh * ai
                g_new[i] = mass[i] * ai
            if node >= c_st:
                e3 = i3 - s3
                _consistent_one(a_new, c_mc[node - c_st], e3, i3, g_new)
                for i in range(e3, e3 + 3):
                    g_new[i] = (hht * g_prev[i] - g_new[i]) / opa
        for i in range(n - 3 * c_st, n):
            g_new[i] = (hht * g_prev[i] - g_new[i]) / opa
        for i in r.fixed_idx:
            g_new[i] = (hht * g_prev[i] - 0.0) / opa
    else:
        for i in range(n):
            bu = u[i] + h * v[i] + bh * a[i]                    # the predictor's base again
            ai = (un[i] - bu) * a0
            a_new[i] = ai
            v_new[i] = (v[i] + gh * a[i]) + gmh * ai
            if hht != 0.0:
                g_new[i] = mass[i] * ai
        if hht != 0.0:
            # from M a_{n+1} + (1+α) g_{n+1} − α g_n = 0 (exact for the solved step)
            _add_consistent(a_new, c_st, r.c_a, r.c_b, c_mc, g_new)
            for i in r.fixed_idx:
                g_new[i] = 0.0
            for i in range(n):
                g_new[i] = (hht * g_prev[i] - g_new[i]) / opa
    return a_new, v_new, g_new
