"""Lumped-mass chain (2 or 3 masses): element maths as pure functions plus the dynamics used by
:class:`ocsim_pantograph.Pantograph`.

Coordinates u_i [m] are vertical displacements of mass i from its static equilibrium (index 0
↔ FMI index 1 = head). In those coordinates the preloads cancel and

    M ü + C u̇ + K u = −e_1 (F_c − F_s),

with F_s = static + aerodynamic force (acting on the frame, balanced at equilibrium by the
preload of every spring above it) and F_c the contact force on the head. M = diag(m), and K, C
are the tridiagonal matrices of a chain whose last spring/damper ties the frame to the roof:
K[i,i] = k_{i-1} + k_i, K[i,i+1] = K[i+1,i] = −k_i (k_{-1} ≡ 0), same pattern for C.
"""

from __future__ import annotations

import numpy as np


def chain_matrix(coefficients) -> np.ndarray:
    """Stiffness (or damping) matrix of a chain of springs, last one grounded.

    Parameters
    ----------
    coefficients : array-like, [N/m] or [N·s/m], shape (n,); entry i joins mass i to mass i+1,
        entry n−1 joins mass n−1 (the frame) to the ground.

    Returns
    -------
    ndarray, shape (n, n), symmetric.
    """
    k = np.asarray(coefficients, dtype=float)
    n = k.size
    upper = np.concatenate(([0.0], k[:-1]))          # spring above mass i
    matrix = np.diag(upper + k)
    idx = np.arange(n - 1)
    matrix[idx, idx + 1] = -k[:-1]
    matrix[idx + 1, idx] = -k[:-1]
    return matrix


def chain_matrices(mass, stiffness, damping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of the chain, each shape (n, n)."""
    return (np.diag(np.asarray(mass, dtype=float)), chain_matrix(damping),
            chain_matrix(stiffness))


class LumpedDynamics:
    """First-order form ẏ = A y + b (F_c − F_s), y = [u, u̇], shape (2n,)."""

    def __init__(self, resolved) -> None:
        mass, damp, stiff = chain_matrices(resolved.mass, resolved.stiffness, resolved.damping)
        n = mass.shape[0]
        inv_m = np.diag(1.0 / np.diag(mass))
        self.n_dof = n
        self.matrix = np.block([[np.zeros((n, n)), np.eye(n)],
                                [-inv_m @ stiff, -inv_m @ damp]])
        self.force_vector = np.zeros(2 * n)
        self.force_vector[n] = -1.0 / mass[0, 0]
        self.uplift_force = resolved.uplift_force

    def derivative(self, y: np.ndarray, contact: float) -> np.ndarray:
        """[m/s, m/s²] ẏ for state y and contact force `contact` [N]."""
        return self.matrix @ y + self.force_vector * (contact - self.uplift_force)

    def scalar_rows(self) -> tuple[tuple[float, ...], ...]:
        """The rows of ``matrix`` as tuples of Python floats, for :func:`matvec`."""
        return tuple(tuple(float(a) for a in row) for row in self.matrix)

    def linear_system(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b): the exact linear first-order system, b the input of an upward head force."""
        return self.matrix.copy(), -self.force_vector


#: state lengths 2n that :func:`matvec` sums in the order of numpy's ``matrix @ y``
SCALAR_SIZES = (4, 6)


def matvec(rows, y) -> list:
    """[same unit as ``rows @ y``] ``rows @ y`` for 2n = 4 or 6 (2 or 3 masses), summed in the
    order of OpenBLAS's ``dgemv`` as numpy calls it for ``matrix @ y`` (measured, on this
    project's numpy/OpenBLAS: a block of four columns as (c0 + c2) + (c1 + c3), the remaining
    columns added one by one; no fused multiply-add), so it gives the same bits;
    ``tests/unit/test_pantograph_fast_step.py`` checks that order against numpy.

    Parameters
    ----------
    rows : tuple of tuples of float, shape (2n, 2n) (:meth:`LumpedDynamics.scalar_rows`)
    y : sequence of float, shape (2n,)
    """
    if len(y) == 4:
        y0, y1, y2, y3 = y
        return [(a[0] * y0 + a[2] * y2) + (a[1] * y1 + a[3] * y3) for a in rows]
    y0, y1, y2, y3, y4, y5 = y
    return [(((a[0] * y0 + a[2] * y2) + (a[1] * y1 + a[3] * y3)) + a[4] * y4) + a[5] * y5
            for a in rows]
