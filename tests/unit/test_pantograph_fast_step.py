"""The lumped pantographs' step in Python floats (``Pantograph._advance_scalar`` and its
2-mass form ``_advance_two_masses``) gives the same bits as the numpy step it replaces
(``Pantograph._advance_numpy``, ``LumpedDynamics.derivative``: ``matrix @ y + b·(F_c − F_s)``).

Glossary
    A, y      the first-order matrix (2n × 2n) and state (2n) of a lumped chain, n = 2 or 3
    h, Δt     communication step and internal step [s]

The only operation whose order numpy does not fix is the mat-vec ``A @ y`` (OpenBLAS's
``dgemv``); ``lumped.matvec`` reproduces the order measured on this project's numpy. If a
BLAS on another machine sums in another order, the first test says so (skip) and the step is
then checked to round-off instead of bit for bit.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pantograph_model import Pantograph, PantographParams
from pantograph_model.lumped import matvec

LUMPED = ["en50318-2002", "dsa380", "benchmark-2015"]


def _model(name, time_step=0.0005):
    return Pantograph(PantographParams(model=name, speed=83.3, x0=0.0, time_step=time_step))


def _blas_order_is_reproduced(model) -> bool:
    rows = model.dynamics.scalar_rows()
    rng = np.random.default_rng(7)
    for _ in range(2000):
        y = rng.standard_normal(2 * model.n_dof) * rng.choice([1e-6, 1e-3, 1.0, 1e3],
                                                              size=2 * model.n_dof)
        if matvec(rows, y.tolist()) != (model.dynamics.matrix @ y).tolist():
            return False
    return True


@pytest.mark.parametrize("name", LUMPED)
def test_matvec_sums_in_numpys_order(name):
    model = _model(name)
    if not _blas_order_is_reproduced(model):
        pytest.skip("this BLAS sums `matrix @ y` in another order (the step is then equal "
                    "to round-off: test_scalar_step_equals_numpy_step)")


@pytest.mark.parametrize("name", LUMPED)
def test_scalar_step_equals_numpy_step(name):
    """3 000 communication steps of 1–3 internal steps against a moving wire, with losses of
    contact and re-contacts: state, contact force and force evaluations equal bit for bit
    (to 1e-12 relative where the BLAS sums in another order: a few ulps per step)."""
    fast, slow = _model(name), _model(name)
    assert fast._scalar
    slow._scalar = False            # the numpy step, as before
    for m in (fast, slow):
        m.initialize(5.3, 0.0)
    exact = _blas_order_is_reproduced(fast)
    rng = np.random.default_rng(3)
    released = 0
    for k in range(3000):
        z = 5.3 + 0.02 * np.sin(0.01 * k) + 1e-4 * rng.standard_normal() \
            + (0.05 if 1000 <= k < 1100 else 0.0)        # the wire lifted away: released
        vz = 0.1 * np.cos(0.01 * k) + 1e-3 * rng.standard_normal()
        h = 0.0005 * (1 + k % 3)
        for m in (fast, slow):
            m.step(h, float(z), float(vz))
        released += fast.contact_force == 0.0
        if exact:
            assert fast.state.tolist() == slow.state.tolist(), k
            assert fast.contact_force == slow.contact_force, k
        else:
            np.testing.assert_allclose(fast.state, slow.state, rtol=1e-12, atol=1e-15)
    assert fast.nfev == slow.nfev == 4 * sum(1 + k % 3 for k in range(3000))
    assert 0 < released < 3000      # both contact states were exercised
    assert type(fast.state) is np.ndarray and fast.state.shape == (2 * fast.n_dof,)


def test_scalar_step_survives_copy_and_continues_identically():
    a = _model("en50318-2002")
    a.initialize(5.3, 0.0)
    a.step(0.001, 5.301, 0.01)
    b = copy.deepcopy(a)
    for m in (a, b):
        m.step(0.0005, 5.302, 0.02)
    assert a.state.tolist() == b.state.tolist()


def test_multibody_keeps_the_numpy_step():
    assert not _model("dsa380-multibody")._scalar
