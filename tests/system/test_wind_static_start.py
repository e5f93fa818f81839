"""The reference path's wind-static start at a fine mesh: on seed 1 of the two-pantograph wind
scenario at 0.0625 m / 0.125 ms the static solve needs 71 Newton iterations (measured), which
the former cap of 60 refused ("static solve did not converge in 60 iterations (residual
2.812e-01 N)"); docs/journal/2026-12-15-two-pantographs-wind-fast-path.md asks for this
reference where a trailing
pantograph's contact margin matters. One step after the start: the start is the point. (The
model package is not imported here: the FMU brings its own copy, FMI-NOTES 1.)"""
import pytest

DT = 0.000125
_FINE = {"instances__catenary__parameters__solver": "nonlinear",
         "instances__catenary__parameters__element_length": 0.0625,
         "instances__catenary__parameters__time_step": DT,
         "instances__pantograph1__parameters__time_step": DT,
         "instances__pantograph2__parameters__time_step": DT,
         "simulation__step_size": DT, "simulation__output_interval": DT,
         "instances__wind__step_multiple": 40, "simulation__seed": 1,
         "simulation__stop_time": DT}


@pytest.mark.slow
def test_fine_reference_starts_in_the_wind_equilibrium_of_the_two_pantograph_scenario(run):
    _, res, _ = run("wind_two_pantographs_300.toml", "fine_static_start", **_FINE)
    assert res.steps == 1               # the run fixture also checks the stop time was reached
