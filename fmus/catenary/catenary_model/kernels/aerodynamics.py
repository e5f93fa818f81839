"""The aerodynamic force of the fast step (numba): the compiled twin of
:mod:`..aerodynamics` (its equations: seed eqs. 11–15 per wind element, half to each node), the
tables searched with np.interp's arithmetic, and the linearisation of ``aero_velocity =
"linear"``:

    (F_y', F_z)(w) ≈ (F_y', F_z)(w_lin) + J (w − w_lin),   J = ∂(F_y', F_z)/∂(w_y', w_z).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .codes import LIN_COLUMNS, LIN_FY, LIN_FZ, LIN_J, LIN_WY, LIN_WZ  # noqa: F401


@njit(cache=True, error_model="numpy")
def _segment(x, xs, lo, hi, a):
    """The node ``a`` of ``xs[lo:hi]`` (increasing) with ``xs[a] <= x < xs[a+1]``, for ``x``
    strictly inside ``(xs[lo], xs[hi-1])``: np.interp's segment (for a strictly increasing table
    the only one, so any search finds it). ``a`` on entry is a guess (the previous lookup's, kept
    by the caller): taken when it brackets ``x``, else bisection."""
    if lo <= a < hi - 1 and xs[a] <= x < xs[a + 1]:
        return a
    a, b = lo, hi - 1                     # xs[a] < x < xs[b]
    while b - a > 1:
        m = (a + b) // 2
        if xs[m] <= x:
            a = m
        else:
            b = m
    return a


@njit(cache=True, error_model="numpy")
def _segment_slopes(xs, ys):
    """The slope of every segment of ``ys`` over ``xs`` as :func:`_interp_segment` forms it
    (the same operations: the same bits); the last entry, of no segment, unused."""
    sl = np.empty(xs.size)
    for a in range(xs.size - 1):
        sl[a] = (ys[a + 1] - ys[a]) / (xs[a + 1] - xs[a])
    if xs.size:
        sl[-1] = 0.0
    return sl


@njit(cache=True, error_model="numpy")
def _interp_segment(x, xs, ys, a):
    """np.interp's value on segment ``a`` (:func:`_segment`): a node returns its value,
    slope·(x − x_a) + y_a, the other side if that is NaN."""
    if x == xs[a]:
        return ys[a]
    return _interp_sloped(x, xs, ys, a, (ys[a + 1] - ys[a]) / (xs[a + 1] - xs[a]))


@njit(cache=True, error_model="numpy")
def _interp_sloped(x, xs, ys, a, slope):
    """:func:`_interp_segment` off a node, its segment's slope given."""
    r = slope * (x - xs[a]) + ys[a]
    if r != r:
        r = slope * (x - xs[a + 1]) + ys[a + 1]
        if r != r and ys[a] == ys[a + 1]:
            r = ys[a]
    return r


@njit(cache=True, error_model="numpy")
def _interp_table(x, xs, ys, lo, hi):
    """``np.interp(x, xs[lo:hi], ys[lo:hi])`` for one scalar ``x``, with numpy's arithmetic
    (its C loop: ends held, a node returns its value, slope·(x − x_j) + y_j, the other side if
    that is NaN): a binary search instead of numba's ``np.interp``, which checks the whole table
    at every call (measured: it made the wind step of a 606-DOF mesh cost ~1 ms)."""
    if x != x:
        return np.nan
    if x <= xs[lo]:
        return ys[lo]
    if x >= xs[hi - 1]:
        return ys[hi - 1]
    return _interp_segment(x, xs, ys, _segment(x, xs, lo, hi, -1))


@njit(cache=True, error_model="numpy")
def wind_at_elements(wind, i0, i1, w1, out):
    """[m/s] the wind points' ``wind`` (N, 3) interpolated to the wind elements' midpoints into
    ``out`` (E, 3): :meth:`~.structure.Structure.wind_at_elements`, (1 − w1)·wind[i0] +
    w1·wind[i1], the same operations (indices checked by the caller)."""
    for e in range(i0.size):
        c1 = w1[e]
        c0 = 1.0 - c1
        j0, j1 = i0[e], i1[e]
        for c in range(3):
            out[e, c] = c0 * wind[j0, c] + c1 * wind[j1, c]


@njit(cache=True, error_model="numpy", inline="always")
def _relative_wind(v, wind_mid, w_a, w_b, w_ny, e):
    """(a3, b3, w_y', w_z) of wind element e: the element wind minus the mean of its two
    nodes' velocities, projected on the cross-section (:func:`~.aerodynamics.relative_wind`;
    the one form of :func:`aero_force`, :func:`aero_linearise` and :func:`aero_linear`)."""
    a3, b3 = 3 * w_a[e], 3 * w_b[e]
    wx = wind_mid[e, 0] - 0.5 * (v[a3] + v[b3])
    wyg = wind_mid[e, 1] - 0.5 * (v[a3 + 1] + v[b3 + 1])
    wz = wind_mid[e, 2] - 0.5 * (v[a3 + 2] + v[b3 + 2])
    return a3, b3, wx * w_ny[e, 0] + wyg * w_ny[e, 1], wz


@njit(cache=True, error_model="numpy", inline="always")
def _scatter_aero(f, a3, b3, ny, e, fy, fz):
    """f += the element's half force F_y' y' + F_z z at both its nodes (:func:`aero_force`)."""
    for c in range(3):
        h = fy * ny[e, c]
        if c == 2:
            h += fz
        f[a3 + c] += h
        f[b3 + c] += h


@njit(cache=True, error_model="numpy")
def aero_force(v, wind_mid, w_a, w_b, w_ny, w_half_coef, w_group, t_alpha, t_cd, t_cl,
               t_off, t_const, s_speed, s_cd, s_off, s_ref, f):
    """Nodal aerodynamic force at wire velocity ``v`` into ``f`` (zeroed here): seed eqs.
    11–15 per wind element (:func:`~.aerodynamics.relative_wind`,
    :meth:`~.aerodynamics.AeroTable.coefficients`, :func:`~.aerodynamics.
    forces_from_coefficients`), half to each node; tables of group g at
    ``t_*[t_off[g]:t_off[g+1]]``, the C_D speed scaling at ``s_*[s_off[g]:s_off[g+1]]``
    (empty: none) divided by ``s_ref[g]``.

    The values of :func:`_interp_table` (np.interp's), cheaper: the attack angle (atan2) only
    for a group whose table is not constant; C_D and C_L from one search of the α nodes; each
    search starts from the segment of the group's previous element (neighbours along a wire
    see nearly the same relative wind, so the guess almost always holds and the branches are
    predictable)."""
    f[:] = 0.0
    ng = t_const.size
    ga = np.full(ng, -1, dtype=np.int64)     # per group: the last α segment
    gs = np.full(ng, -1, dtype=np.int64)     # per group: the last speed segment
    sl_cd = _segment_slopes(t_alpha, t_cd)   # the segments' slopes, once per call
    sl_cl = _segment_slopes(t_alpha, t_cl)
    sl_s = _segment_slopes(s_speed, s_cd)
    for e in range(w_a.size):
        a3, b3, wy, wz = _relative_wind(v, wind_mid, w_a, w_b, w_ny, e)
        ur = math.sqrt(wy * wy + wz * wz)
        g = w_group[e]
        lo, hi = t_off[g], t_off[g + 1]
        if t_const[g]:
            cd = t_cd[lo]
            cl = t_cl[lo]
        else:
            alpha = math.degrees(math.atan2(wz, abs(wy)))
            if alpha != alpha:
                cd = cl = np.nan
            elif alpha <= t_alpha[lo]:
                cd, cl = t_cd[lo], t_cl[lo]
            elif alpha >= t_alpha[hi - 1]:
                cd, cl = t_cd[hi - 1], t_cl[hi - 1]
            else:
                j = _segment(alpha, t_alpha, lo, hi, ga[g])
                ga[g] = j
                if alpha == t_alpha[j]:
                    cd, cl = t_cd[j], t_cl[j]
                else:
                    cd = _interp_sloped(alpha, t_alpha, t_cd, j, sl_cd[j])
                    cl = _interp_sloped(alpha, t_alpha, t_cl, j, sl_cl[j])
        slo, shi = s_off[g], s_off[g + 1]
        if shi > slo:
            if ur != ur:
                sc = np.nan
            elif ur <= s_speed[slo]:
                sc = s_cd[slo]
            elif ur >= s_speed[shi - 1]:
                sc = s_cd[shi - 1]
            else:
                j = _segment(ur, s_speed, slo, shi, gs[g])
                gs[g] = j
                sc = (s_cd[j] if ur == s_speed[j]
                      else _interp_sloped(ur, s_speed, s_cd, j, sl_s[j]))
            cd *= sc / s_ref[g]
        s = -1.0 if wy < 0.0 else 1.0
        cu = w_half_coef[e] * ur
        fy = cu * (cd * wy - cl * s * wz)
        fz = cu * (cd * wz + cl * s * wy)
        _scatter_aero(f, a3, b3, w_ny, e, fy, fz)


@njit(cache=True, error_model="numpy")
def aero_linearise(v, wind_mid, w_a, w_b, w_ny, w_half_coef, w_group, t_alpha, t_cd, t_cl,
                   t_off, t_const, s_speed, s_cd, s_off, s_ref, f, lin):
    """:func:`aero_force` at wire velocity ``v`` into ``f`` (zeroed here; the same tables and
    searches, the same formulas) and, per wind element, its linearisation in the relative
    wind into ``lin`` (E, :data:`LIN_COLUMNS`) for :func:`aero_linear`.

    The Jacobian is analytic, from the quantities the force has already formed: with
    F_y' = c U_r (C_D w_y' − s C_L w_z), F_z = c U_r (C_D w_z + s C_L w_y') (c = ½ρDL/2,
    s = sign w_y'), ∂U_r/∂w = w/U_r, ∂α/∂w_y' = −s w_z/U_r², ∂α/∂w_z = s w_y'/U_r² (rad;
    α = atan2(w_z, |w_y'|)), C_D and C_L piecewise linear in α (the slope of the segment the
    search found: above a node at a node, 0 beyond the table's ends and for a constant table)
    and C_D's speed scaling piecewise linear in U_r likewise. One pass instead of the two or
    four more force evaluations of finite differences (one perturbed evaluation costs as much
    as the force itself, ≈ 40 ns per element), and no perturbation size to choose against the
    tables' kinks. At U_r = 0 the force is quadratic in the wind: its Jacobian is 0.

    The table lookups below repeat :func:`aero_force`'s, with the slopes kept. One inline
    helper (``inline="always"``) returning (C_D, C_L, slopes) for both was tried. It was
    bit-identical, but :func:`aero_force` took 513 against 180 µs per call on the seed §6.1 mesh
    (``python bench/catenary_kernel.py --against <checkout of the commit before> --seed61``).
    So the lookups stay written out twice. Both are held to np.interp's values by tests: the compiled force in
    ``test_catenary_fast.py``, this one's force against the numpy force in
    ``test_catenary_aero_velocity.py``."""
    f[:] = 0.0
    ng = t_const.size
    ga = np.full(ng, -1, dtype=np.int64)     # per group: the last α segment
    gs = np.full(ng, -1, dtype=np.int64)     # per group: the last speed segment
    sl_cd = _segment_slopes(t_alpha, t_cd)
    sl_cl = _segment_slopes(t_alpha, t_cl)
    sl_s = _segment_slopes(s_speed, s_cd)
    deg = 180.0 / math.pi
    for e in range(w_a.size):
        a3, b3, wy, wz = _relative_wind(v, wind_mid, w_a, w_b, w_ny, e)
        ur = math.sqrt(wy * wy + wz * wz)
        g = w_group[e]
        lo, hi = t_off[g], t_off[g + 1]
        dcd = dcl = 0.0                      # per degree of α
        if t_const[g]:
            cd = t_cd[lo]
            cl = t_cl[lo]
        else:
            alpha = math.degrees(math.atan2(wz, abs(wy)))
            if alpha != alpha:
                cd = cl = dcd = dcl = np.nan
            elif alpha <= t_alpha[lo]:
                cd, cl = t_cd[lo], t_cl[lo]
            elif alpha >= t_alpha[hi - 1]:
                cd, cl = t_cd[hi - 1], t_cl[hi - 1]
            else:
                j = _segment(alpha, t_alpha, lo, hi, ga[g])
                ga[g] = j
                dcd, dcl = sl_cd[j], sl_cl[j]
                if alpha == t_alpha[j]:
                    cd, cl = t_cd[j], t_cl[j]
                else:
                    cd = _interp_sloped(alpha, t_alpha, t_cd, j, sl_cd[j])
                    cl = _interp_sloped(alpha, t_alpha, t_cl, j, sl_cl[j])
        dcd_u = 0.0                          # ∂C_D/∂U_r
        slo, shi = s_off[g], s_off[g + 1]
        if shi > slo:
            dsc = 0.0
            if ur != ur:
                sc = dsc = np.nan
            elif ur <= s_speed[slo]:
                sc = s_cd[slo]
            elif ur >= s_speed[shi - 1]:
                sc = s_cd[shi - 1]
            else:
                j = _segment(ur, s_speed, slo, shi, gs[g])
                gs[g] = j
                dsc = sl_s[j]
                sc = (s_cd[j] if ur == s_speed[j]
                      else _interp_sloped(ur, s_speed, s_cd, j, sl_s[j]))
            dcd_u = cd * (dsc / s_ref[g])
            dcd *= sc / s_ref[g]
            cd *= sc / s_ref[g]
        s = -1.0 if wy < 0.0 else 1.0
        hc = w_half_coef[e]
        cu = hc * ur
        fy = cu * (cd * wy - cl * s * wz)
        fz = cu * (cd * wz + cl * s * wy)
        _scatter_aero(f, a3, b3, w_ny, e, fy, fz)
        lin[e, LIN_WY] = wy
        lin[e, LIN_WZ] = wz
        lin[e, LIN_FY] = fy
        lin[e, LIN_FZ] = fz
        if ur > 0.0:
            r2 = ur * ur
            ay = -deg * s * wz / r2          # ∂α/∂w_y', ∂α/∂w_z [deg s/m]
            az = deg * s * wy / r2
            uy, uz = wy / ur, wz / ur        # ∂U_r/∂w_y', ∂U_r/∂w_z
            cdy = dcd * ay + dcd_u * uy      # ∂C_D/∂w, ∂C_L/∂w
            cdz = dcd * az + dcd_u * uz
            cly, clz = dcl * ay, dcl * az
            py = cd * wy - cl * s * wz       # F_y' = c U_r py, F_z = c U_r pz
            pz = cd * wz + cl * s * wy
            lin[e, LIN_J] = hc * (uy * py + ur * (cdy * wy + cd - cly * s * wz))
            lin[e, LIN_J + 1] = hc * (uz * py + ur * (cdz * wy - clz * s * wz - cl * s))
            lin[e, LIN_J + 2] = hc * (uy * pz + ur * (cdy * wz + cly * s * wy + cl * s))
            lin[e, LIN_J + 3] = hc * (uz * pz + ur * (cdz * wz + cd + clz * s * wy))
        else:
            for c in range(4):
                lin[e, LIN_J + c] = 0.0


@njit(cache=True, error_model="numpy")
def aero_linear(v, wind_mid, w_a, w_b, w_ny, lin, f):
    """The aerodynamic force at wire velocity ``v`` from the linearisation ``lin``
    (:func:`aero_linearise`, made with this ``wind_mid``) into ``f`` (zeroed here): per wind
    element (F_y', F_z) + J Δw, Δw the change of its relative wind (w_y', w_z) since the
    linearisation, scattered as :func:`aero_force`. Between the wind's updates only the wire
    velocity moves the relative wind (≈ 0.1–1 m/s against ≈ 20 m/s): no attack angle, square
    root or table search per element."""
    f[:] = 0.0
    for e in range(w_a.size):
        a3, b3, wy, wz = _relative_wind(v, wind_mid, w_a, w_b, w_ny, e)
        dy = wy - lin[e, LIN_WY]
        dz = wz - lin[e, LIN_WZ]
        fy = lin[e, LIN_FY] + (lin[e, LIN_J] * dy + lin[e, LIN_J + 1] * dz)
        fz = lin[e, LIN_FZ] + (lin[e, LIN_J + 2] * dy + lin[e, LIN_J + 3] * dz)
        _scatter_aero(f, a3, b3, w_ny, e, fy, fz)


@njit(cache=True, error_model="numpy")
def _same_wind(lin_wind, wind_mid):
    """Whether ``lin_wind`` (the element wind a linearisation was made with) is ``wind_mid``
    entry for entry (an empty ``lin_wind``: no linearisation)."""
    if lin_wind.shape != wind_mid.shape:
        return False
    for e in range(wind_mid.shape[0]):
        for c in range(3):
            if lin_wind[e, c] != wind_mid[e, c]:
                return False
    return True
