"""Matrix-free products and the pseudo-force of the fast step (numba).

    M x  = m ∘ x + Σ_cables c_e [[−1, 1], [1, −1]] ⊗ I₃ x,   c_e = μ m_e l_e / 6
    K0 x = Σ_bars ±K_e (x_b − x_a) + springs,   K_e q = g q + c d0 (d0·q)  (cables, compact record)
    p(u) = Σ_bars [f_e(x0 + u) − f_e(x0) − K_e (u_b − u_a)]   (cables; taut droppers only)

with the droppers' remainder k(l − l0) − (N0 + k e0·Gⱼu) beside p (what the slack decision
adds to the linearised force). Equations of the step: :mod:`..linear_dynamics`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit



@njit(cache=True, error_model="numpy")
def _add_consistent(x, c_st, c_a, c_b, c_mc, out):
    """out += each cable's consistent-mass correction c_e [[−1, 1], [1, −1]] ⊗ I₃ times x
    (cable e joins nodes e and e + ``c_st`` when ``c_st`` > 0, else ``c_a[e]``, ``c_b[e]``)."""
    if c_st > 0:
        for e in range(c_mc.size):
            a3 = 3 * e
            b3 = a3 + 3 * c_st
            _consistent_one(x, c_mc[e], a3, b3, out)
    else:
        for e in range(c_mc.size):
            _consistent_one(x, c_mc[e], 3 * c_a[e], 3 * c_b[e], out)


@njit(cache=True, error_model="numpy", inline="always")
def _consistent_one(x, mc, a3, b3, out):
    for c in range(3):
        t = mc * (x[b3 + c] - x[a3 + c])
        out[a3 + c] += t
        out[b3 + c] -= t


@njit(cache=True, error_model="numpy")
def mass_product(x, mass, c_st, c_a, c_b, c_mc, fixed, out):
    """out = M x, matrix-free: the lumped masses ``mass`` (n,) plus each cable's consistent
    correction c_e [[−1, 1], [1, −1]] ⊗ I₃ (c_e = μ m_e l_e/6, ``c_mc``); fixed rows 0."""
    for i in range(x.size):
        out[i] = mass[i] * x[i]
    _add_consistent(x, c_st, c_a, c_b, c_mc, out)
    for i in range(x.size):
        if fixed[i]:
            out[i] = 0.0


@njit(cache=True, error_model="numpy")
def _add_block_products_scaled(x, a, b, blk, scale, out):
    """out += scale · Σ_e ±blk_e (x_b − x_a) (+ at node b, − at node a) for the bars a, b."""
    for e in range(a.size):
        a3, b3 = 3 * a[e], 3 * b[e]
        d0 = x[b3] - x[a3]
        d1 = x[b3 + 1] - x[a3 + 1]
        d2 = x[b3 + 2] - x[a3 + 2]
        for c in range(3):
            t = scale * (blk[e, c, 0] * d0 + blk[e, c, 1] * d1 + blk[e, c, 2] * d2)
            out[b3 + c] += t
            out[a3 + c] -= t


#: rows of the compact cable record ``c_rec`` (8, nc), eight values per cable at x0, each
#: row contiguous over the cables (so that the pseudo-force's cable loop vectorises): the bar
#: vector d0 = x0_b − x0_a (3), its length L, L², k l0/L, c = (k − g)/L² and g = N0/L
#: (N0 = k (L − l0)), so that the tangent block is K_e q = g q + c d0 (d0·q) and the force
#: beyond the linearisation (:func:`_cable_excess`) needs neither x0 nor the 3×3 block
REC_L, REC_L2, REC_KL, REC_C, REC_G = 3, 4, 5, 6, 7


def cable_record(d0, l, l0, k):
    """The compact cable record (8, nc) of :data:`REC_L` … from the bar vectors ``d0`` (nc, 3)
    and lengths ``l`` at x0, rest lengths ``l0`` and axial stiffnesses ``k`` (numpy, once)."""
    g = k * (l - l0) / l
    rec = np.zeros((8, l.size))
    rec[:3] = d0.T
    rec[REC_L] = l
    rec[REC_L2] = l * l
    rec[REC_KL] = k * l0 / l
    rec[REC_C] = (k - g) / (l * l)
    rec[REC_G] = g
    return rec


@njit(cache=True, error_model="numpy", inline="always")
def _cable_block(x, rec, e, a3, b3, scale, out):
    """out += scale·(±K_e (x_b − x_a)) (+ at b, − at a), K_e q = g q + c d0 (d0·q)."""
    q0 = x[b3] - x[a3]
    q1 = x[b3 + 1] - x[a3 + 1]
    q2 = x[b3 + 2] - x[a3 + 2]
    r0, r1, r2 = rec[0, e], rec[1, e], rec[2, e]
    cd = rec[REC_C, e] * (r0 * q0 + r1 * q1 + r2 * q2)
    g = rec[REC_G, e]
    _scatter3(out, a3, b3, scale * (g * q0 + cd * r0), scale * (g * q1 + cd * r1),
              scale * (g * q2 + cd * r2))


@njit(cache=True, error_model="numpy", inline="always")
def _scatter3(out, a3, b3, t0, t1, t2):
    """out += (t0, t1, t2) at node b, −(t0, t1, t2) at node a."""
    out[b3] += t0
    out[a3] -= t0
    out[b3 + 1] += t1
    out[a3 + 1] -= t1
    out[b3 + 2] += t2
    out[a3 + 2] -= t2


@njit(cache=True, error_model="numpy")
def _add_cable_blocks(x, c_st, c_a, c_b, c_rec, scale, out):
    """out += scale · K_c0 x over the cables (the compact record)."""
    if c_st > 0:
        for e in range(c_rec.shape[1]):
            a3 = 3 * e
            _cable_block(x, c_rec, e, a3, a3 + 3 * c_st, scale, out)
    else:
        for e in range(c_rec.shape[1]):
            _cable_block(x, c_rec, e, 3 * c_a[e], 3 * c_b[e], scale, out)


@njit(cache=True, error_model="numpy", inline="always")
def _add_node_blocks(x, g_dof, g_blk, scale, out):
    """out[3n:3n+3] += scale · (B x[3n:3n+3]) for every node block (the anchored bars' tangent
    blocks at x0: steady arms hinged at a fixed point); ``g_dof`` the nodes' first DOFs."""
    for k in range(g_dof.size):
        i3 = g_dof[k]
        for i in range(3):
            acc = g_blk[k, i, 0] * x[i3] + g_blk[k, i, 1] * x[i3 + 1] \
                + g_blk[k, i, 2] * x[i3 + 2]
            out[i3 + i] += scale * acc


@njit(cache=True, error_model="numpy")
def _add_anchor_excess(u, g_dof, g_d0, g_l0, g_k, g_n0e0, g_blk, f):
    """f += each anchored bar's force at x0 + u minus its linearisation at x0 (the numpy
    step's :meth:`LinearDynamics._anchor_excess`): with d = d0 + u_n (d0 hinge → node at x0,
    no difference of the line's large coordinates), d k(l − l0)/l − N0 e0 − B u_n."""
    for k in range(g_dof.size):
        i3 = g_dof[k]
        u0, u1, u2 = u[i3], u[i3 + 1], u[i3 + 2]
        d0, d1, d2 = g_d0[k, 0] + u0, g_d0[k, 1] + u1, g_d0[k, 2] + u2
        l = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        t = g_k[k] * (l - g_l0[k]) / l
        f[i3] += d0 * t - g_n0e0[k, 0] - (g_blk[k, 0, 0] * u0 + g_blk[k, 0, 1] * u1
                                          + g_blk[k, 0, 2] * u2)
        f[i3 + 1] += d1 * t - g_n0e0[k, 1] - (g_blk[k, 1, 0] * u0 + g_blk[k, 1, 1] * u1
                                              + g_blk[k, 1, 2] * u2)
        f[i3 + 2] += d2 * t - g_n0e0[k, 2] - (g_blk[k, 2, 0] * u0 + g_blk[k, 2, 1] * u1
                                              + g_blk[k, 2, 2] * u2)


@njit(cache=True, error_model="numpy")
def stiffness_product(x, c_st, c_a, c_b, c_rec, d_a, d_b, d_blk0, s_dof, s_k, g_dof, g_blk,
                      fixed, out):
    """out = K0 x, matrix-free: each bar's tangent block at x0 times its relative
    displacement (+ at b, − at a), plus the springs and the anchored bars' node blocks; fixed
    rows 0."""
    out[:] = 0.0
    _add_cable_blocks(x, c_st, c_a, c_b, c_rec, 1.0, out)
    _add_block_products_scaled(x, d_a, d_b, d_blk0, 1.0, out)
    for k in range(s_dof.size):
        out[s_dof[k]] += s_k[k] * x[s_dof[k]]
    _add_node_blocks(x, g_dof, g_blk, 1.0, out)
    for i in range(x.size):
        if fixed[i]:
            out[i] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _bar(u, x0, a3, b3, d, du):
    """Bar vector d = x_b − x_a at x0 + u and relative displacement du = u_b − u_a (into
    ``d``, ``du``); returns the length |d|."""
    ll = 0.0
    for c in range(3):
        d[c] = (x0[b3 + c] + u[b3 + c]) - (x0[a3 + c] + u[a3 + c])
        du[c] = u[b3 + c] - u[a3 + c]
        ll += d[c] * d[c]
    return math.sqrt(ll)


@njit(cache=True, error_model="numpy", inline="always")
def _scatter_excess(f, a3, b3, d, t, force0, blk, du):
    """f += ±(d·t − force0 − blk du) at nodes b (+) and a (−): a bar's force beyond its
    linearisation at x0."""
    for c in range(3):
        pe = d[c] * t - force0[c] - (blk[c, 0] * du[0] + blk[c, 1] * du[1] + blk[c, 2] * du[2])
        f[b3 + c] += pe
        f[a3 + c] -= pe


@njit(cache=True, error_model="numpy")
def pseudo_force(u, slack, x0, c_st, c_a, c_b, c_rec,
                 d_a, d_b, d_l0, d_k, d_n0, d_n0e0, d_ke, d_blk, f, rem):
    """p(u) into ``f`` (zeroed here) and the droppers' remainder k(l − l0) − (N0 + k e0·Gⱼu)
    into ``rem`` (J,): per element, exact force minus force at x0 minus tangent × relative
    displacement, scattered +at b, −at a (nodes a, b of each bar)."""
    f[:] = 0.0
    _add_pseudo_force(u, slack, x0, c_st, c_a, c_b, c_rec, d_a, d_b, d_l0, d_k,
                      d_n0, d_n0e0, d_ke, d_blk, f, rem)


@njit(cache=True, error_model="numpy", inline="always")
def _cable_excess(u, rec, e, a3, b3, f):
    """f += ±(cable e's force at x0 + u minus its linearisation at x0) (+ at b, − at a),
    from the compact record: with q = u_b − u_a, d = d0 + q, l = |d|, the force
    d k (l − l0)/l minus d0 g minus (g q + c d0 (d0·q)) is d0 (s − c d0·q) + q s, where
    s = k(l − l0)/l − g = (k l0/L) (l − L)/l and l − L = (2 d0·q + q·q)/(l + L): no
    difference of large numbers (the form x0 + u lost the bits of u below those of the
    ~1 km coordinates), one square root and one division as before."""
    t0, t1, t2 = _excess_terms(u[b3] - u[a3], u[b3 + 1] - u[a3 + 1], u[b3 + 2] - u[a3 + 2],
                               rec[0, e], rec[1, e], rec[2, e], rec[REC_L, e],
                               rec[REC_L2, e], rec[REC_KL, e], rec[REC_C, e])
    _scatter3(f, a3, b3, t0, t1, t2)


@njit(cache=True, error_model="numpy", inline="always")
def _excess_terms(q0, q1, q2, r0, r1, r2, ll, l2, kl, c):
    """:func:`_cable_excess`'s force at node b (−it at node a) from the relative displacement
    q and the cable's record values."""
    dq = r0 * q0 + r1 * q1 + r2 * q2
    rr = 2.0 * dq + (q0 * q0 + q1 * q1 + q2 * q2)
    l = math.sqrt(l2 + rr)
    s = kl * rr / (l * (l + ll))
    m = s - c * dq
    return r0 * m + q0 * s, r1 * m + q1 * s, r2 * m + q2 * s


@njit(cache=True, error_model="numpy")
def _add_cable_excess_strided(u, st, rec, f):
    """:func:`_cable_excess` of every cable e (nodes e and e + ``st``) added to ``f``, the
    same bits as the element loop, in three loops that vectorise: the relative displacements
    (3, nc), the forces (:func:`_excess_terms` on the record's contiguous rows: packed square
    roots and divisions, the element loop's bound), then per node (f + incoming) − outgoing,
    the element loop's order (cable e − st reaches node e before cable e leaves it). Measured
    on the EN mesh: ≈ 20 µs against ≈ 30 µs for the element loop."""
    nc = rec.shape[1]
    s3 = 3 * st
    q = np.empty((3, nc))
    for e in range(nc):
        a3 = 3 * e
        q[0, e] = u[a3 + s3] - u[a3]
        q[1, e] = u[a3 + s3 + 1] - u[a3 + 1]
        q[2, e] = u[a3 + s3 + 2] - u[a3 + 2]
    t = np.empty((3, nc))
    _excess_rows(q[0], q[1], q[2], rec[0], rec[1], rec[2], rec[REC_L], rec[REC_L2],
                 rec[REC_KL], rec[REC_C], t[0], t[1], t[2])
    nn = f.size // 3
    for i in range(min(st, nc)):                 # nodes with an outgoing cable only
        for c in range(3):
            f[3 * i + c] -= t[c, i]
    for i in range(st, nc):                      # in and out
        for c in range(3):
            f[3 * i + c] = (f[3 * i + c] + t[c, i - st]) - t[c, i]
    for i in range(max(st, nc), min(nc + st, nn)):   # incoming only
        for c in range(3):
            f[3 * i + c] += t[c, i - st]


@njit(cache=True, error_model="numpy")
def _excess_rows(q0, q1, q2, r0, r1, r2, ll, l2, kl, c, t0, t1, t2):
    """:func:`_excess_terms` over contiguous rows (a loop LLVM vectorises)."""
    for e in range(q0.size):
        t0[e], t1[e], t2[e] = _excess_terms(q0[e], q1[e], q2[e], r0[e], r1[e], r2[e], ll[e],
                                            l2[e], kl[e], c[e])


@njit(cache=True, error_model="numpy")
def _add_pseudo_force(u, slack, x0, c_st, c_a, c_b, c_rec,
                      d_a, d_b, d_l0, d_k, d_n0, d_n0e0, d_ke, d_blk, f, rem):
    """:func:`pseudo_force` added to ``f`` (the fast step keeps its buffer zeroed). The
    cables from the compact record (:func:`_cable_excess`; with the stride, cable e joins
    nodes e and e + ``c_st``: no index arrays read, and the loops that vectorise,
    :func:`_add_cable_excess_strided`), the droppers as the numpy step."""
    if c_st > 0:
        _add_cable_excess_strided(u, c_st, c_rec, f)
    else:
        for e in range(c_rec.shape[1]):
            _cable_excess(u, c_rec, e, 3 * c_a[e], 3 * c_b[e], f)
    d = np.empty(3)
    du = np.empty(3)
    for j in range(d_a.size):
        a3, b3 = 3 * d_a[j], 3 * d_b[j]
        l = _bar(u, x0, a3, b3, d, du)
        el = d_k[j] * (l - d_l0[j])
        rem[j] = el - d_n0[j] - (d_ke[j, 0] * du[0] + d_ke[j, 1] * du[1] + d_ke[j, 2] * du[2])
        if not slack[j]:
            _scatter_excess(f, a3, b3, d, el / l, d_n0e0[j], d_blk[j], du)
