"""Element maths as pure, vectorised functions of arrays (no loops over elements).

Cable and dropper are both 2-node bars in 3D with large displacements (total Lagrangian, exact
kinematics). For a bar with end positions a, b: d = b − a, l = |d|, e = d / l,

- cable (always active):           N = k (l − l0),  k = EA / l0   (unstressed length l0)
- dropper (tension only):          N = k · max(0, l − l0)          (exactly 0 when slack)

Internal nodal forces: f_a = −N e, f_b = +N e. Tangent stiffness of the bar (e.g. Crisfield,
"Non-linear finite element analysis of solids and structures", vol. 1, §3.3):

    K_e = k_t e eᵀ + (N / l)(I − e eᵀ),   k_t = dN/dl,   block [[K_e, −K_e], [−K_e, K_e]].

A slack dropper has N = 0 and k_t = 0, hence K_e = 0.

The dropper slack law, defined here once (:func:`tension_only`, :func:`is_slack`,
:func:`transmitted`, :func:`damping_share`): a dropper transmits its elastic force
k(l − l0) while it is positive and exactly 0 otherwise; the fast path calls a dropper slack
when its total force (elastic plus damping) is ≤ 0, and a dropper of its slack set transmits
exactly 0; the reference path ramps a dropper's damping in over the first ``ramp`` of
elongation. The compiled kernels keep a copy in :mod:`.kernels.slack_law` (numba, scalar),
held to these by a test on the same inputs (the edge cases ±0, ±inf, NaN included).
"""

from __future__ import annotations

import numpy as np


def bar_geometry(xa: np.ndarray, xb: np.ndarray):
    """Bar vectors and lengths.

    xa, xb : [m] end positions, shape (E, 3). Returns d (E, 3) [m] and l (E,) [m].
    """
    d = xb - xa
    l = np.sqrt(np.einsum("ij,ij->i", d, d))
    return d, l


def tension_only(x: np.ndarray) -> np.ndarray:
    """A dropper's elastic force (or elongation) ``x`` where it is positive, exactly +0 where
    it is ≤ 0 (−0 included); NaN stays NaN."""
    return np.where(x <= 0.0, 0.0, x)


def is_slack(total: np.ndarray) -> np.ndarray:
    """Whether a dropper whose total axial force (elastic + damping) is ``total`` [N] is
    slack: ``total`` ≤ 0 (NaN: not slack)."""
    return total <= 0.0


def transmitted(n: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """[N] the force a dropper of elastic force ``n`` transmits: exactly 0 in the slack set
    ``slack``, else :func:`tension_only`."""
    return np.where(slack, 0.0, tension_only(n))


def damping_share(n_axial: np.ndarray, k: np.ndarray, ramp: float) -> np.ndarray:
    """[1] the share of a dropper's stiffness-proportional damping on the reference path:
    its elongation N/k over ``ramp`` [m], at most 1 (0 when slack: N = 0)."""
    return np.minimum(n_axial / (k * ramp), 1.0)


def bar_axial_force(l: np.ndarray, l0: np.ndarray, k: np.ndarray, n_cable: int) -> np.ndarray:
    """[N] axial force, shape (E,); elements from index ``n_cable`` on are tension only."""
    n = k * (l - l0)
    if n_cable < n.shape[0]:
        n[n_cable:] = tension_only(n[n_cable:])
    return n


def bar_tangent_blocks(d: np.ndarray, l: np.ndarray, n: np.ndarray, kt: np.ndarray) -> np.ndarray:
    """[N/m] 3×3 tangent blocks K_e = k_t e eᵀ + (N/l)(I − e eᵀ), shape (E, 3, 3)."""
    e = d / l[:, None]
    g = n / l
    blocks = (kt - g)[:, None, None] * e[:, :, None] * e[:, None, :]
    blocks[:, 0, 0] += g
    blocks[:, 1, 1] += g
    blocks[:, 2, 2] += g
    return blocks


def bar_strain_energy(l: np.ndarray, l0: np.ndarray, k: np.ndarray, n_cable: int) -> float:
    """[J] elastic energy ½ k (l − l0)² of the bars (tension-only bars only when taut)."""
    s = l - l0
    if n_cable < s.shape[0]:
        s = s.copy()
        s[n_cable:] = tension_only(s[n_cable:])
    return float(0.5 * np.dot(k, s * s))


def shape_weights(x_nodes: np.ndarray, x: np.ndarray):
    """Linear shape functions of the 2-node element that contains each ``x``.

    x_nodes : [m] increasing node abscissae, shape (n,); x : [m] query points, shape (K,).
    Returns (i, xi): left node index (K,) and local coordinate xi ∈ [0, 1] (K,), so that a
    field value is ``f[i] * (1 − xi) + f[i + 1] * xi``.
    """
    x = np.asarray(x, dtype=float)
    i = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, x_nodes.shape[0] - 2)
    xi = (x - x_nodes[i]) / (x_nodes[i + 1] - x_nodes[i])
    return i, np.clip(xi, 0.0, 1.0)
