"""The banded solves of the fast step (numba): A x = r with the constant factor of the
effective matrix A = L Lᵀ (LAPACK's dpbtrf, half-bandwidth kd), written as L Lᵀ = U D Uᵀ, U
unit lower (``cs``), D = diag(L)²:

    forward  U y = r,   x = D⁻¹ y,   backward  Uᵀ x = D⁻¹ y

(the loops of LAPACK's dtbsv), the fixed point's right-hand side r = (b − (1+α) p) + (1+α) f_aero
formed as the forward sweep reads it, and the increment norm max |x − u_old| measured in the
backward sweep.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
