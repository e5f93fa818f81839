"""Compiled kernels (numba) of the fast solver path: one HHT-α step of
:class:`~.linear_dynamics.LinearDynamics` in one call.

Same equations, same order of decisions as the numpy step (``LinearDynamics._step_numpy``;
equations in the docstring of :mod:`.linear_dynamics`), fused into loops so that each of the
n = 14 406 entries of the EN 50318 mesh is visited a few times per iterate instead of ~30
numpy passes: the HHT-α right-hand side (predictions, M t and K0 w in one pass over the nodes),
then per iterate of the fixed point the pseudo-force p(u) element by element (cables and taut
droppers: exact force minus its linearisation at x0, scattered to the nodes, together with
the droppers' exact-minus-linear remainder), the aerodynamic force (with wind), the banded
Cholesky forward and back substitution on the stored factor (the loops of LAPACK's dtbsv), and
the slack droppers' Woodbury correction evaluated at the dropper DOFs only (the active set
iterates on 6 entries per dropper; the full vector is formed once, when the set has settled).
Results equal the numpy path's to round-off (different summation order), tested.

Not imported by the model directly: :mod:`.kernel_loader` loads this file from a
content-addressed copy in a user cache folder, so numba's on-disk cache (``cache=True``,
written next to the loaded file) survives the FMU's temporary unzip folder.

Status codes returned by :func:`fast_step` (the caller raises the model's errors):
0 converged; 1 the slack set did not settle; 2 non-finite increment; 3 no convergence.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OK, SLACK_UNSETTLED, DIVERGED, NOT_CONVERGED = 0, 1, 2, 3
#: ``with_wind`` of :func:`fast_step`: no wind; the aerodynamic force at every iterate's wire
#: velocity; once per step at the predictor's velocity; once per step at the predictor's
#: velocity from a linearisation made when the element wind changes (``aero_velocity`` of the
#: parameters)
NO_WIND, AERO_ITERATE, AERO_PREDICTOR, AERO_LINEAR = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def scaled_factor(cbt, dinv):
    """(cs, dinv2) of the solves from the lower banded Cholesky factor ``cbt`` (n, kd+1),
    cbt[j, i] = L[j+i, j] (the transpose of LAPACK's dpbtrf ``ab``), and ``dinv`` = 1/L[j, j]:
    cs (n, kd), cs[j, i−1] = L[j+i, j]/L[j, j] (the sub-diagonal columns of the unit factor
    of L D Lᵀ, D = diag(L)²; its unit diagonal is not stored), dinv2 = 1/L[j, j]²."""
    n, kdp = cbt.shape
    cs = np.empty((n, kdp - 1))
    for j in range(n):
        for i in range(1, kdp):
            cs[j, i - 1] = cbt[j, i] * dinv[j]
    return cs, dinv * dinv


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def banded_solve(cs, dinv2, x):
    """Solve L Lᵀ x = r in place, the factor given as :func:`scaled_factor` (``x`` = r on
    entry): L Lᵀ = U D Uᵀ with the unit lower factor U (``cs``), forward U y = r, then
    x = D⁻¹y − Uᵀ-part backward; the loops of LAPACK's dtbsv, column-oriented forward,
    dot-product backward. The unit factor takes the multiplication by the diagonal off the
    dependent recurrence (one multiply-add per row on it instead of a multiply, a multiply and
    a subtraction; ``fastmath={"contract"}`` lets LLVM fuse it): round-off against dpbtrs.
    Half-bandwidth 8 (the catenary's interleaved numbering) takes :func:`_banded_solve_kd8`,
    with the pending values in registers (measured 49 µs against 84 µs for the previous
    L-factor loops and 330 µs for dpbtrs on the EN mesh)."""
    n, kd = cs.shape
    if kd == 8 and n > 16:
        _banded_solve_kd8(cs, dinv2, x, x, x, x, 0.0, 0.0, 1.0, x)     # r = x
        return
    head = max(n - kd, 0)
    for j in range(head):                        # U y = r  (full band); x = D⁻¹ y
        xj = x[j]
        x[j] = xj * dinv2[j]
        for i in range(1, kd + 1):
            x[j + i] -= cs[j, i - 1] * xj
    _forward_tail(cs, dinv2, x, head)
    _backward_tail(cs, x, head)
    for j in range(head - 1, -1, -1):            # Uᵀ x = D⁻¹ y  (full band)
        s = x[j]
        for i in range(kd, 0, -1):
            s -= cs[j, i - 1] * x[j + i]
        x[j] = s


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _forward_tail(cs, dinv2, x, head):
    n = x.size
    for j in range(head, n):                     # the last kd rows of U y = r
        xj = x[j]
        x[j] = xj * dinv2[j]
        for i in range(1, n - j):
            x[j + i] -= cs[j, i - 1] * xj


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _backward_tail(cs, x, head):
    n = x.size
    for j in range(n - 1, head - 1, -1):         # the last kd rows of Uᵀ x = D⁻¹ y
        s = x[j]
        for i in range(n - 1 - j, 0, -1):
            s -= cs[j, i - 1] * x[j + i]
        x[j] = s


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _banded_solve_kd8(cs, dinv2, x, b, p, fa, opa, opf, keep, u_old):
    """:func:`banded_solve` for kd = 8 (n > 16), the right-hand side r = (b − opa p) + opf fa
    read as the forward sweep reaches it (the fixed point's b − (1+α)(p − f_aero) is never
    stored as a vector; ``b = p = fa = x``, ``opa = opf = 0`` solves x in place; x finite):
    forward, the 8 partial sums not yet final carried in registers (no store-to-load round
    trip on the dependent chain); backward, the 8 newest values carried. One loop for every
    use: a branch on the kind of right-hand side in the loop made it 10× slower (measured).
    Also, in the same sweeps: p ← keep·p once read (``keep`` = 0 zeroes the pseudo-force
    buffer for the next iterate, 1 leaves it), and returns (max |x − u_old|, finite) (the
    fixed point's increment; ``u_old = x`` gives 0)."""
    n = x.size
    head = n - 8
    a0 = (b[0] - opa * p[0]) + opf * fa[0]
    a1 = (b[1] - opa * p[1]) + opf * fa[1]
    a2 = (b[2] - opa * p[2]) + opf * fa[2]
    a3 = (b[3] - opa * p[3]) + opf * fa[3]
    a4 = (b[4] - opa * p[4]) + opf * fa[4]
    a5 = (b[5] - opa * p[5]) + opf * fa[5]
    a6 = (b[6] - opa * p[6]) + opf * fa[6]
    a7 = (b[7] - opa * p[7]) + opf * fa[7]
    for i in range(8):
        p[i] = keep * p[i]
    for j in range(head):
        y = a0                                   # row j final: U has a unit diagonal
        x[j] = y * dinv2[j]
        a0 = a1 - cs[j, 0] * y
        a1 = a2 - cs[j, 1] * y
        a2 = a3 - cs[j, 2] * y
        a3 = a4 - cs[j, 3] * y
        a4 = a5 - cs[j, 4] * y
        a5 = a6 - cs[j, 5] * y
        a6 = a7 - cs[j, 6] * y
        pj = p[j + 8]
        a7 = ((b[j + 8] - opa * pj) + opf * fa[j + 8]) - cs[j, 7] * y
        p[j + 8] = keep * pj
    x[head] = a0
    x[head + 1] = a1
    x[head + 2] = a2
    x[head + 3] = a3
    x[head + 4] = a4
    x[head + 5] = a5
    x[head + 6] = a6
    x[head + 7] = a7
    _forward_tail(cs, dinv2, x, head)
    _backward_tail(cs, x, head)
    norm, finite = _increment(x, u_old, head, n)   # the tail rows; the others in the sweep
    b1, b2, b3, b4 = x[head], x[head + 1], x[head + 2], x[head + 3]
    b5, b6, b7, b8 = x[head + 4], x[head + 5], x[head + 6], x[head + 7]
    for j in range(head - 1, -1, -1):
        s = x[j] - cs[j, 7] * b8 - cs[j, 6] * b7 - cs[j, 5] * b6 - cs[j, 4] * b5 \
            - cs[j, 3] * b4 - cs[j, 2] * b3 - cs[j, 1] * b2
        xj = s - cs[j, 0] * b1
        x[j] = xj
        b8, b7, b6, b5, b4, b3, b2 = b7, b6, b5, b4, b3, b2, b1
        b1 = xj
        dlt = abs(xj - u_old[j])
        if dlt > norm:
            norm = dlt
        elif dlt != dlt:
            finite = False
    return norm, finite


@njit(cache=True, error_model="numpy")
def step_solve(cs, dinv2, b, p, fa, opa, with_fa, u_old, x):
    """x = A⁻¹ ((b − opa p) + opa fa) (``fa`` only ``with_fa``; without, the same bits as
    b − opa p), the right-hand side formed as the forward sweep reads it (kd = 8) or first
    (other kd); ``x`` is written, not read; ``p`` is zeroed (the next iterate's buffer).
    Returns (max |x − u_old|, finite)."""
    if not with_fa:
        fa = p
    opf = opa if with_fa else 0.0
    if cs.shape[1] == 8 and x.size > 16:
        return _banded_solve_kd8(cs, dinv2, x, b, p, fa, opa, opf, 0.0, u_old)
    for i in range(x.size):
        x[i] = (b[i] - opa * p[i]) + opf * fa[i]
        p[i] = 0.0
    banded_solve(cs, dinv2, x)
    return _increment(x, u_old, 0, x.size)


@njit(cache=True, error_model="numpy")
def _increment(x, u_old, lo, hi):
    """(max |x − u_old|, finite) over the entries ``lo:hi``: the fixed point's increment
    norm (a NaN entry does not enter it), and whether no NaN was seen. Four maxima and two
    sums in flight instead of one compare chain (a max is exact in any order; a sum of
    |·| ≥ 0 is NaN exactly when an entry is): the same result, ≈ 11 µs instead of ≈ 16 µs
    over the EN mesh's 14 406 rows (the pass after a slack dropper's correction)."""
    m0 = m1 = m2 = m3 = 0.0
    s0 = s1 = 0.0
    i = lo
    while i + 4 <= hi:
        d0 = abs(x[i] - u_old[i])
        d1 = abs(x[i + 1] - u_old[i + 1])
        d2 = abs(x[i + 2] - u_old[i + 2])
        d3 = abs(x[i + 3] - u_old[i + 3])
        m0 = _larger(d0, m0)
        m1 = _larger(d1, m1)
        m2 = _larger(d2, m2)
        m3 = _larger(d3, m3)
        s0 += d0 + d1
        s1 += d2 + d3
        i += 4
    while i < hi:
        d0 = abs(x[i] - u_old[i])
        m0 = _larger(d0, m0)
        s0 += d0
        i += 1
    s = s0 + s1
    return _larger(_larger(m1, m0), _larger(m3, m2)), s == s


@njit(cache=True, error_model="numpy", inline="always")
def _larger(d, m):
    """d if d > m else m: a NaN d leaves m."""
    return d if d > m else m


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


@njit(cache=True, error_model="numpy")
def stiffness_product(x, c_st, c_a, c_b, c_rec, d_a, d_b, d_blk0, s_dof, s_k, fixed, out):
    """out = K0 x, matrix-free: each bar's tangent block at x0 times its relative
    displacement (+ at b, − at a), plus the springs; fixed rows 0."""
    out[:] = 0.0
    _add_cable_blocks(x, c_st, c_a, c_b, c_rec, 1.0, out)
    _add_block_products_scaled(x, d_a, d_b, d_blk0, 1.0, out)
    for k in range(s_dof.size):
        out[s_dof[k]] += s_k[k] * x[s_dof[k]]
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
        out[j] = 0.0 if slack[j] else max(n, 0.0)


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


#: columns of the aerodynamic linearisation ``lin`` (E, 8) of ``aero_velocity = "linear"``
#: (:func:`aero_linearise`), one row per wind element: the relative wind (w_y', w_z) it was made
#: at, the element's half force (F_y', F_z) there (what :func:`aero_force` gives each node) and
#: its Jacobian ∂(F_y', F_z)/∂(w_y', w_z), row by row (∂F_y'/∂w_y', ∂F_y'/∂w_z, ∂F_z/∂w_y',
#: ∂F_z/∂w_z)
LIN_WY, LIN_WZ, LIN_FY, LIN_FZ, LIN_J = 0, 1, 2, 3, 4
LIN_COLUMNS = 8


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
    (``python bench/catenary_kernel.py --against /work/main --seed61``). So the lookups stay
    written out twice. Both are held to np.interp's values by tests: the compiled force in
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
            new[j] = t <= 0.0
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


@njit(cache=True, error_model="numpy")
def fast_step(u, v, a, g_prev, slack, f_ext, with_wind, wind_mid, lin_wind, lin, dforce, dcount,
              h, beta, gamma, hht, alpha_r, beta_r, cu, cs, tol, max_iter, r_tol,
              fixed_idx, mass, c_mc, f0, x0, fcs, fd2, zstore, zhave, zwin, zg,
              c_st, c_a, c_b, c_rec, d_a, d_b, d_l0, d_k, d_n0, d_n0e0, d_ke, d_blk,
              d_blk0, s_dof, s_k,
              w_a, w_b, w_ny, w_half_coef, w_group, t_alpha, t_cd, t_cl,
              t_off, t_const, s_speed, s_cd, s_off, s_ref):
    """One HHT-α step of the fast path. Returns (u, v, a, g_prev, slack, status, iterates,
    active-set iterations, last increment norm, lin_wind, lin); the inputs are not changed
    (new arrays, but for ``zstore``/``zhave``/``zwin``/``zg``, the cache of the slack droppers'
    columns A⁻¹Gⱼᵀ).
    ``fixed_idx``: the fixed DOFs; ``fcs``, ``fd2``: the factor as :func:`scaled_factor`.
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
    ``r_tol`` [N] (``pseudo_force = "predictor"``; < 0: off, the plain fixed point): the step
    ends after its first iterate when the pseudo-force there differs from the predictor's by at
    most ``r_tol`` at every DOF; otherwise it goes on exactly as the plain fixed point (the
    pseudo-force at the first iterate is the second iterate's).

    Vector passes per step (n entries): one node pass over u, v, a (the Newmark predictions,
    w, b's lumped and load parts, the zeroed pseudo-force buffer and, with the cables' stride,
    each cable's consistent mass and K0 w scattered into b right after its second node; the
    droppers' K0 blocks and the springs after it); per iterate the pseudo-force (element loop
    on the compact cable record), one solve that forms its right-hand side as it reads it,
    zeroes the buffer again and measures the increment (a separate pass only when slack
    droppers corrected u); at the end one pass for a, v (with HHT-α and the stride, M a and
    g_{n+1} in the same pass)."""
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
    ob = -opa * beta_r
    bh = (0.5 - beta) * h * h
    gh = (1.0 - gamma) * h
    oar = opa * alpha_r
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
        _add_consistent(t, c_st, c_a, c_b, c_mc, b)
        _add_cable_blocks(w, c_st, c_a, c_b, c_rec, ob, b)
    _add_block_products_scaled(w, d_a, d_b, d_blk0, ob, b)
    for k in range(s_dof.size):
        b[s_dof[k]] += ob * (s_k[k] * w[s_dof[k]])
    for i in fixed_idx:
        b[i] = 0.0
    u_old = u_it
    fa = np.empty(n if with_wind else 0)
    lin_new, lin_wind_new = lin, lin_wind
    relinearise = with_wind == AERO_LINEAR and not _same_wind(lin_wind, wind_mid)
    if relinearise:
        lin_new = np.empty((w_a.size, LIN_COLUMNS))
        lin_wind_new = wind_mid.copy()
    rem = np.empty(d_a.size)
    guard = r_tol >= 0.0
    p_pred = np.empty(n if guard else 0)   # the predictor's pseudo-force (the solve zeroes p)
    have_p = False                         # p holds this iterate's pseudo-force already
    cur = slack
    prev = -1.0
    iters = 0
    norm = 0.0
    un = u_it
    status = NOT_CONVERGED
    k_done = 0
    for k in range(max_iter):
        k_done = k + 1
        if not have_p:
            _add_pseudo_force(u_it, cur, x0, c_st, c_a, c_b, c_rec, d_a, d_b, d_l0,
                              d_k, d_n0, d_n0e0, d_ke, d_blk, p, rem)
            for i in fixed_idx:                      # b is 0 there: the rhs is 0 too
                p[i] = 0.0
        have_p = False
        if guard and k == 0:
            for i in range(n):
                p_pred[i] = p[i]
        if with_wind == AERO_ITERATE or (with_wind == AERO_PREDICTOR and k == 0):
            aero_force(v_it, wind_mid, w_a, w_b, w_ny, w_half_coef, w_group, t_alpha, t_cd,
                       t_cl, t_off, t_const, s_speed, s_cd, s_off, s_ref, fa)
            for i in fixed_idx:
                fa[i] = 0.0
        elif with_wind == AERO_LINEAR and k == 0:
            if relinearise:
                aero_linearise(v_it, wind_mid, w_a, w_b, w_ny, w_half_coef, w_group, t_alpha,
                               t_cd, t_cl, t_off, t_const, s_speed, s_cd, s_off, s_ref, fa,
                               lin_new)
            else:
                aero_linear(v_it, wind_mid, w_a, w_b, w_ny, lin, fa)
            for i in fixed_idx:
                fa[i] = 0.0
        un = np.empty(n)
        norm, finite = step_solve(fcs, fd2, b, p, fa, opa, with_wind != NO_WIND, u_old, un)
        if not finite:      # before the slack set: its small solve refuses non-finite input
            return u, v, a, g_prev, cur, DIVERGED, k_done, iters, np.nan, lin_wind, lin
        cur, it, st = _slack_solve(un, w, cur, rem, fcs, fd2, zstore, zhave, zwin, zg, d_a, d_b,
                                   d_n0, d_n0e0, d_ke, d_blk, hht, beta_r, cu, cs, max_iter)
        iters += it
        if st != OK:
            return u, v, a, g_prev, cur, st, k_done, iters, np.nan, lin_wind, lin
        if np.any(cur):                      # the slack correction changed u: again
            norm, finite = _increment(un, u_old, 0, un.size)
        if with_wind == AERO_ITERATE:        # the aerodynamic force's velocity
            for i in range(n):
                v_it[i] = w[i] + cu * un[i]
        if not finite or not math.isfinite(norm):
            last = np.nan if not finite else norm
            return u, v, a, g_prev, cur, DIVERGED, k_done, iters, last, lin_wind, lin
        # estimated error |Δu| ρ/(1 − ρ) (integrator.estimated_error)
        if prev < 0.0:
            err = norm
        else:
            rate = norm / prev if prev > 0.0 else 0.0
            err = norm * rate / (1.0 - rate) if rate < 1.0 else np.inf
        u_it = un
        if err <= tol:
            status = OK
            break
        if guard and k == 0:
            # the guarded predictor: the pseudo-force at the first iterate (the second
            # iterate's, as the plain loop would make it) against the predictor's
            _add_pseudo_force(un, cur, x0, c_st, c_a, c_b, c_rec, d_a, d_b, d_l0,
                              d_k, d_n0, d_n0e0, d_ke, d_blk, p, rem)
            for i in fixed_idx:
                p[i] = 0.0
            have_p = True
            r = 0.0
            for i in range(n):
                d = abs(p[i] - p_pred[i])
                if not d <= r:                       # NaN too: then never accepted
                    r = d
            if r <= r_tol:
                status = OK
                break
        prev = norm
        u_old = un
    if status != OK:
        return u, v, a, g_prev, cur, status, k_done, iters, norm, lin_wind, lin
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
        for i in fixed_idx:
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
            _add_consistent(a_new, c_st, c_a, c_b, c_mc, g_new)
            for i in fixed_idx:
                g_new[i] = 0.0
            for i in range(n):
                g_new[i] = (hht * g_prev[i] - g_new[i]) / opa
    dropper_forces(un, cur, x0, d_a, d_b, d_l0, d_k, d_n0, d_ke, dforce)
    nonzero = 0
    for j in range(dforce.size):
        if dforce[j] != 0.0:
            nonzero += 1
    dcount[0] = dforce.size - nonzero
    return un, v_new, a_new, g_new, cur, OK, k_done, iters, norm, lin_wind_new, lin_new
