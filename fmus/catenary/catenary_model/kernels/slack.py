"""The slack droppers of the fast step (numba): the Woodbury correction and its active set.

    (A − G_Sᵀ D G_S)⁻¹ y = y' + Z_S (I − D G_S Z_S)⁻¹ D G_S y',   y' = A⁻¹ y,  Z_S = A⁻¹ G_Sᵀ,
    D = c_s blockdiag(Kⱼ),  c_s = (1+α_H)(1 + β_R γ/(βh)),

S the droppers whose total force N0 + k e0·Gⱼ(u + β_R u̇) + remainder is ≤ 0
(:mod:`.slack_law`), iterated on the dropper DOFs only; Z_j computed once per dropper (:func:`dropper_columns`),
only the window of its rows above :data:`Z_DROP` stored.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .banded import banded_solve
from .codes import OK, SLACK_UNSETTLED
from .forces import _bar
from .slack_law import is_slack, transmitted


#: [1] an entry of a slack dropper's columns A⁻¹Gⱼᵀ is dropped when it is below this share of the
#: columns' largest: A is dominated by M/(βh²), so the response to a point force decays by ~1
#: decade per 2.3 m of line (measured on the EN mesh: 1e-20 of the peak at ≈ ±1000 DOFs of
#: the 14 406); a dropped term is ≤ 1e-20 of the correction's largest displacement, below the
#: round-off of u (1.1e-16 of |u|) wherever the correction matters
Z_DROP = 1e-20


@njit(cache=True, error_model="numpy")
def dropper_columns(cs, dinv2, zstore, zhave, zwin, zg, j, node_a, node_b):
    """Z_j = A⁻¹ Gⱼᵀ into ``zstore[j]`` (n, 3), once per dropper (``zhave``); dropper j joins
    nodes ``node_a[j]`` and ``node_b[j]``. Only the window ``zwin[j]`` = [lo, hi) of the rows
    whose entries reach :data:`Z_DROP` of the largest is stored (and ever read): the pages of
    ``zstore`` outside it are never touched. ``zg[j]`` (J, 3, 3): G_i Z_j for every dropper i
    (the windowed columns' relative motion at each dropper, what the active set needs)."""
    if zhave[j]:
        return
    n = cs.shape[0]
    col = np.empty((3, n))
    big = 0.0
    for c in range(3):
        col[c, :] = 0.0
        col[c, 3 * node_b[j] + c] = 1.0
        col[c, 3 * node_a[j] + c] = -1.0
        banded_solve(cs, dinv2, col[c])
        for k in range(n):
            big = max(big, abs(col[c, k]))
    lo, hi = n, 0
    for k in range(n):
        if abs(col[0, k]) > Z_DROP * big or abs(col[1, k]) > Z_DROP * big \
                or abs(col[2, k]) > Z_DROP * big:
            lo = min(lo, k)
            hi = k + 1
    for k in range(lo, hi):
        for c in range(3):
            zstore[j, k, c] = col[c, k]
    hi = max(hi, lo)
    zwin[j, 0] = lo
    zwin[j, 1] = hi
    for i in range(node_a.size):
        for c in range(3):
            kb, ka = 3 * node_b[i] + c, 3 * node_a[i] + c
            for cc in range(3):
                zb = col[cc, kb] if lo <= kb < hi else 0.0
                za = col[cc, ka] if lo <= ka < hi else 0.0
                zg[j, i, c, cc] = zb - za
    zhave[j] = True


@njit(cache=True, error_model="numpy")
def dropper_forces(u, slack, x0, d_a, d_b, d_l0, d_k, d_n0, d_ke, out):
    """[N] elastic axial force of every dropper into ``out`` (J,), exactly 0 for the slack
    set: :meth:`~.linear_dynamics.LinearDynamics.dropper_force` (the same operations)."""
    d = np.empty(3)
    du = np.empty(3)
    for j in range(d_a.size):
        l = _bar(u, x0, 3 * d_a[j], 3 * d_b[j], d, du)
        lin = d_ke[j, 0] * du[0] + d_ke[j, 1] * du[1] + d_ke[j, 2] * du[2]
        n = (d_n0[j] + lin) + ((d_k[j] * (l - d_l0[j]) - d_n0[j]) - lin)
        out[j] = transmitted(n, slack[j])


@njit(cache=True, error_model="numpy")
def _slack_solve(z, w, slack, rem, fcs, fd2, zstore, zhave, zwin, zg, d_a, d_b, d_n0, d_n0e0, d_ke,
                 d_blk, hht, beta_r, cu, cs, max_iter):
    """u of (A − G_Sᵀ D G_S) u = b + G_Sᵀ q_S with the slack set consistent with u (active
    set from ``slack``), ``z`` = A⁻¹ b; returns (slack, iterations, status), u written over
    ``z`` (the caller's fresh buffer). The set is iterated on the dropper DOFs only; u is
    formed once the set has settled, on the stored windows of the slack droppers' columns
    (:func:`dropper_columns`)."""
    nj = d_a.size
    # relative motion of every dropper: G z, G w; and the slack droppers' columns' G Z
    gz_all = np.empty((nj, 3))
    gw = np.empty((nj, 3))
    for j in range(nj):
        for c in range(3):
            gz_all[j, c] = z[3 * d_b[j] + c] - z[3 * d_a[j] + c]
            gw[j, c] = w[3 * d_b[j] + c] - w[3 * d_a[j] + c]
    fac = 1.0 + beta_r * cu
    cur = slack.copy()
    for it in range(max_iter):
        idx = np.nonzero(cur)[0]
        ns = idx.size
        coef = np.zeros(3 * ns)            # u = z + Σ_S Z_j coef_j
        gu = gz_all.copy()                 # G u for every dropper
        if ns > 0:
            for jj in range(ns):
                dropper_columns(fcs, fd2, zstore, zhave, zwin, zg, idx[jj], d_a, d_b)
            # G_all Z_S: (nj, 3, 3 ns), relative motion of every dropper per slack column
            gzs = np.empty((nj, 3, 3 * ns))
            for jj in range(ns):
                js = idx[jj]
                for j in range(nj):
                    for c in range(3):
                        for cc in range(3):
                            gzs[j, c, 3 * jj + cc] = zg[js, j, c, cc]
            q = np.empty(3 * ns)
            for jj in range(ns):
                js = idx[jj]
                for c in range(3):
                    q[3 * jj + c] = (1.0 + hht) * (d_n0e0[js, c] + beta_r * (
                        d_blk[js, c, 0] * gw[js, 0] + d_blk[js, c, 1] * gw[js, 1]
                        + d_blk[js, c, 2] * gw[js, 2]))
            # y = z + Z_S q;  D G_S y,  D G_S Z_S  (D = cs blockdiag K_j)
            gy = np.empty((ns, 3))
            for jj in range(ns):
                js = idx[jj]
                for c in range(3):
                    s = gz_all[js, c]
                    for k in range(3 * ns):
                        s += gzs[js, c, k] * q[k]
                    gy[jj, c] = s
            mat = np.zeros((3 * ns, 3 * ns))
            rhs = np.empty(3 * ns)
            for jj in range(ns):
                js = idx[jj]
                for c in range(3):
                    r = 3 * jj + c
                    rhs[r] = cs * (d_blk[js, c, 0] * gy[jj, 0] + d_blk[js, c, 1] * gy[jj, 1]
                                   + d_blk[js, c, 2] * gy[jj, 2])
                    for k in range(3 * ns):
                        mat[r, k] = -cs * (d_blk[js, c, 0] * gzs[js, 0, k]
                                           + d_blk[js, c, 1] * gzs[js, 1, k]
                                           + d_blk[js, c, 2] * gzs[js, 2, k])
                    mat[r, r] += 1.0
            x = np.linalg.solve(mat, rhs)
            for k in range(3 * ns):
                coef[k] = q[k] + x[k]
            for j in range(nj):
                for c in range(3):
                    s = 0.0
                    for k in range(3 * ns):
                        s += gzs[j, c, k] * coef[k]
                    gu[j, c] += s
        # total force of every dropper at u, v = w + cu u: N0 + k e0·G(u + β_R v) + remainder
        new = np.empty(nj, dtype=np.bool_)
        same = True
        for j in range(nj):
            t = d_n0[j] + rem[j]
            for c in range(3):
                t += d_ke[j, c] * (fac * gu[j, c] + beta_r * gw[j, c])
            new[j] = is_slack(t)
            if new[j] != cur[j]:
                same = False
        if same:
            for jj in range(ns):
                js = idx[jj]
                c0, c1, c2 = coef[3 * jj], coef[3 * jj + 1], coef[3 * jj + 2]
                for k in range(zwin[js, 0], zwin[js, 1]):
                    z[k] += zstore[js, k, 0] * c0 + zstore[js, k, 1] * c1 + zstore[js, k, 2] * c2
            return cur, it + 1, OK
        cur = new
    return cur, max_iter, SLACK_UNSETTLED
