"""The fast path's ``pseudo_force`` (fmus/catenary/README.md §6.5): the cables' geometric
nonlinearity (the pseudo-force p) iterated in every step until the estimated error is below
``newton_tolerance`` (``iterate``), or the guarded predictor (``predictor``): the step ends
after its first solve, from the predictor's p, when p at that solution differs from the
predictor's by at most ``pseudo_force_tolerance`` at every DOF; else it iterates on exactly as
``iterate`` (the p it just evaluated is the second iterate's).

Glossary
    r         [N] max over the DOFs of |p(u₁) − p(u_pred)| (u₁ the first solve's displacement)
    iterates  solves of a step (``nfev`` of the fast path counts them)
    ptp       the range (max − min) of a run's contact-point height
"""
import numpy as np
import pytest

from ocsim_catenary import (CatenaryModel, ConvergenceError, ParameterError, build_for,
                            get_parameter_set)


def _model(element_length=0.5, **changes):
    p = get_parameter_set("en50318-2002").with_values(
        element_length=element_length, time_step=0.0005, solver="fast", **changes)
    return CatenaryModel(p, build_for(p, spans=3, wind_points_per_span=5, pantographs=1))


def _drive(model, n=400, mean=400.0, amp=200.0):
    """A contact force mean ± amp [N] at 8 Hz moving at 300 km/h from x = 20 m, 1 ms
    communication steps (two 0.5 ms steps each); the contact-point heights."""
    z = np.empty(n)
    for k in range(n):
        model.step(0.001, np.array([mean + amp * np.sin(2 * np.pi * 8 * k * 1e-3)]),
                   np.array([20.0 + 83.3 * k * 1e-3]))
        z[k] = model.contact_z()[0]
    return z


def _iterates_per_step(model):
    return model.counters()["nfev"] / model.dynamics.n_steps


def test_pseudo_force_is_validated():
    p = get_parameter_set("en50318-2002")
    assert p.pseudo_force == "iterate" and p.pseudo_force_tolerance == 30.0    # the defaults
    with pytest.raises(ParameterError, match=r"`pseudo_force` must be one of iterate, "
                                             r"predictor, got 'predictr' \(did you mean "
                                             r"`predictor`\?\)"):
        p.with_values(pseudo_force="predictr")
    with pytest.raises(ParameterError, match=r"`pseudo_force_tolerance` must be non-negative, "
                                             r"got -1.0 N"):
        p.with_values(pseudo_force_tolerance=-1.0)
    with pytest.raises(ParameterError, match=r"`pseudo_force` = 'predictor' needs "
                                             r"`aero_velocity` = 'predictor' or 'linear' "
                                             r"with wind"):
        p.with_values(solver="fast", pseudo_force="predictor", wind_enabled=True,
                      aero_velocity="iterate")


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_a_zero_tolerance_is_the_iterated_path_exactly(kernel):
    """With 0 N no step ends early (r > 0): every step goes on as the plain fixed point, from
    the same second iterate, so the trajectory is the iterated one bit for bit."""
    z_it = _drive(it := _model(kernel=kernel))
    z_pr = _drive(pr := _model(kernel=kernel, pseudo_force="predictor",
                               pseudo_force_tolerance=0.0))
    assert z_pr.tolist() == z_it.tolist()
    assert pr.counters() == it.counters()
    assert pr.dynamics.u.tolist() == it.dynamics.u.tolist()


def test_one_solve_per_step_on_an_en50318_load_close_to_the_iterated_answer():
    """120 ± 40 N (the EN 50318 300 km/h load) on the 0.25 m mesh: about one solve per step
    instead of two, and the contact height within 1e-4 of its range of the iterated one
    (measured 4.2e-5; the mesh's own error is ~1e-2)."""
    z_it = _drive(it := _model(0.25), mean=120.0, amp=40.0)
    z_pr = _drive(pr := _model(0.25, pseudo_force="predictor"), mean=120.0, amp=40.0)
    assert _iterates_per_step(it) > 2.0
    assert _iterates_per_step(pr) < 1.05
    assert np.max(np.abs(z_pr - z_it)) <= 1e-4 * np.ptp(z_it)
    assert not np.array_equal(z_pr, z_it)             # the option does change the step


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")   # unguarded
def test_the_guard_keeps_a_heavy_load_on_a_fine_mesh_stable():
    """400 ± 200 N on the 0.25 m mesh, droppers slackening: a step that always ended after its
    first solve (the explicit pseudo-force: the guard switched off) grows without bound
    within about 30 steps; with the guard (30 N) the steps where p moves more are iterated,
    and the run stays within 1e-3 of the contact height's range of the iterated one (measured
    2.2e-4)."""
    z_it = _drive(_model(0.25))
    z_pr = _drive(_model(0.25, pseudo_force="predictor"))
    assert np.max(np.abs(z_pr - z_it)) <= 1e-3 * np.ptp(z_it)
    unguarded = _model(0.25, pseudo_force="predictor")
    unguarded.dynamics.r_tol = np.inf              # every step ends after its first solve
    unguarded.dynamics.compiled.forget()
    try:
        grew = not np.all(np.abs(_drive(unguarded)) < 1.0)      # [m] metres of "uplift"
    except ConvergenceError:                  # non-finite: the step (and its fallback) failed
        grew = True
    assert grew, "the explicit pseudo-force stayed bounded: the guard is not what holds it"


def test_compiled_kernel_gives_the_numpy_trajectory_with_the_guard():
    """Same decisions (which steps end after one solve) and the same trajectory to round-off
    on both step implementations, with steps of both kinds (0.5 m mesh, 400 ± 200 N)."""
    zc = _drive(c := _model(kernel="compiled", pseudo_force="predictor"))
    zn = _drive(n := _model(kernel="numpy", pseudo_force="predictor"))
    assert 1.05 < _iterates_per_step(c) < 3.0                   # both kinds of step
    assert c.counters() == n.counters()
    assert np.max(np.abs(zc - zn)) <= 1e-10 * np.ptp(zn)
