"""The pantographs' step in Python floats (``Pantograph._advance_scalar`` and its
2-mass form ``_advance_two_masses``; ``_advance_multibody`` with
``MultibodyDynamics.scalar_derivative``) gives the same bits as the numpy step it replaces
(``Pantograph._advance_numpy``, ``LumpedDynamics.derivative``: ``matrix @ y + b·(F_c − F_s)``;
``MultibodyDynamics.derivative``).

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
import pickle

import numpy as np
import pytest

from ocsim_pantograph import Pantograph, PantographParams
from ocsim_pantograph.errors import ParameterError
from ocsim_pantograph.lumped import matvec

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


def _drive_alike(fast, slow, exact, amplitude, lift, seed, rate=0.01):
    """3 000 communication steps of 1–3 internal steps of both models against the same moving
    wire (the wire lifted away by ``lift`` [m] in steps 1000–1099: released); states and
    contact forces equal bit for bit (``exact``) or to 1e-12 relative. Returns the number of
    steps ended out of contact."""
    rng = np.random.default_rng(seed)
    released = 0
    for k in range(3000):
        z = 5.3 + amplitude * np.sin(rate * k) + 1e-4 * rng.standard_normal() \
            + (lift if 1000 <= k < 1100 else 0.0)
        vz = 10.0 * amplitude * np.cos(rate * k) + 1e-3 * rng.standard_normal()
        h = 0.0005 * (1 + k % 3)
        for m in (fast, slow):
            m.step(h, float(z), float(vz))
        released += fast.contact_force == 0.0
        if exact:
            assert fast.state.tolist() == slow.state.tolist(), k
            assert fast.contact_force == slow.contact_force, k
        else:
            np.testing.assert_allclose(fast.state, slow.state, rtol=1e-12, atol=1e-15)
    return released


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
    released = _drive_alike(fast, slow, exact, amplitude=0.02, lift=0.05, seed=3)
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


def test_multibody_scalar_derivative_equals_derivative():
    """The float form of the multibody right-hand side gives the bits of
    ``MultibodyDynamics.derivative`` (dict kinematics, rods summed by ``sum``, numpy array)
    over the working range and beyond, at rest and moving fast, with and without contact."""
    model = _model("dsa380-multibody")
    dyn = model.dynamics
    f = dyn.scalar_derivative()
    rng = np.random.default_rng(11)
    lo, hi = dyn.geometry.working_range
    for _ in range(5000):
        y = rng.standard_normal(6) * rng.choice([0.0, 1e-6, 1e-3, 1e-1, 1.0], size=6)
        y[2] = rng.uniform(lo - 0.05, hi + 0.05) - dyn.operating_angle
        contact = float(rng.choice([0.0, 1.0, 150.0, 400.0]) * rng.uniform(0.5, 1.5))
        assert list(f(*y.tolist(), contact)) == dyn.derivative(y, contact).tolist()


def test_multibody_scalar_derivative_raises_as_derivative():
    dyn = _model("dsa380-multibody").dynamics
    y = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]           # θ far outside the linkage's reach
    with pytest.raises(ParameterError) as numpy_error:
        dyn.derivative(np.array(y), 100.0)
    with pytest.raises(ParameterError) as float_error:
        dyn.scalar_derivative()(*y, 100.0)
    assert str(float_error.value) == str(numpy_error.value)


def test_multibody_scalar_step_equals_numpy_step():
    """As test_scalar_step_equals_numpy_step for the multibody frame (no BLAS involved: equal
    bit for bit on any machine), at 300 km/h-like wire motion with losses of contact."""
    fast, slow = _model("dsa380-multibody"), _model("dsa380-multibody")
    assert fast._scalar and fast._multibody
    slow._scalar = False            # the numpy step, as before
    for m in (fast, slow):
        m.initialize(5.3, 0.0)
    released = _drive_alike(fast, slow, True, amplitude=0.03, lift=0.08, seed=5, rate=0.02)
    assert fast.nfev == slow.nfev == 4 * sum(1 + k % 3 for k in range(3000))
    assert 0 < released < 3000
    assert type(fast.state) is np.ndarray and fast.state.shape == (6,)
    copies = [copy.deepcopy(fast), pickle.loads(pickle.dumps(fast))]   # continue identically
    for m in (fast, *copies):
        m.step(0.0005, 5.31, 0.01)
    assert fast.state.tolist() == copies[0].state.tolist() == copies[1].state.tolist()
