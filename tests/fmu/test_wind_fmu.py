"""WindField.fmu alone in FMPy."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from ocsim.line.build import validate


def _run(path, step, stop, **start_values):
    outputs = [f"wind_v{a}[{i}]" for a in "xyz" for i in (1, 7, 11, 22)]
    r = simulate_fmu(str(path), stop_time=stop, output_interval=step, start_values=start_values,
                     output=outputs, fmi_type="CoSimulation")
    # FMI-NOTES 9: simulate_fmu stops silently on a failed step, so check the end time
    assert r["time"][-1] == pytest.approx(stop, abs=1e-12)
    return r, outputs


def test_default_build_validates_and_has_the_seeds_102_points(built_fmus):
    path = built_fmus("wind", spans=10)
    assert validate(path) == []
    from fmpy import read_model_description
    names = {v.name for v in read_model_description(str(path)).modelVariables}
    assert {"wind_vx[102]", "wind_vy[1]", "wind_vz[52]"} <= names
    assert "wind_vx[103]" not in names


def test_same_seed_is_bit_identical_and_another_seed_differs(built_fmus):
    path = built_fmus("wind")
    a, names = _run(path, 0.05, 2.0, seed=11)
    b, _ = _run(path, 0.05, 2.0, seed=11)
    c, _ = _run(path, 0.05, 2.0, seed=12)
    for n in names:
        np.testing.assert_array_equal(a[n], b[n])
        assert np.all(a[n][1:] != c[n][1:])


def test_1ms_and_50ms_steps_give_the_same_values_at_common_times(built_fmus):
    path = built_fmus("wind")
    fine, names = _run(path, 0.001, 1.0, seed=5)
    coarse, _ = _run(path, 0.05, 1.0, seed=5)
    idx = np.searchsorted(fine["time"], coarse["time"] - 1e-9)
    np.testing.assert_allclose(fine["time"][idx], coarse["time"], atol=1e-12)
    for n in names:
        np.testing.assert_array_equal(fine[n][idx], coarse[n])


def test_mean_wind_without_turbulence_is_the_log_law(built_fmus):
    path = built_fmus("wind")
    r, _ = _run(path, 0.1, 0.5, turbulence=False, mean_speed=15.0, deflection_angle=90.0,
                attack_angle=0.0)
    # gamma = 90 deg, alpha0 = 0: purely lateral wind of 15 m/s at 5.3 m on the contact wire
    np.testing.assert_allclose(r["wind_vy[1]"], 15.0, rtol=1e-12)
    np.testing.assert_allclose(r["wind_vx[1]"], 0.0, atol=1e-12)
    np.testing.assert_allclose(r["wind_vz[1]"], 0.0, atol=1e-12)
    # messenger point 22 (of W = 11 per wire) at 6.9 m: U = 15 ln(6.9/0.05)/ln(5.3/0.05)
    assert r["wind_vy[22]"][0] == pytest.approx(15.0 * np.log(6.9 / 0.05) / np.log(5.3 / 0.05),
                                                rel=1e-12)


def test_spectral_method_runs_is_step_independent_and_differs_from_ar(built_fmus):
    path = built_fmus("wind")
    fine, names = _run(path, 0.001, 0.5, seed=5, method="spectral")
    coarse, _ = _run(path, 0.05, 0.5, seed=5, method="spectral")
    ar, _ = _run(path, 0.05, 0.5, seed=5)
    idx = np.searchsorted(fine["time"], coarse["time"] - 1e-9)
    for n in names:
        np.testing.assert_array_equal(fine[n][idx], coarse[n])
        assert np.all(coarse[n] != ar[n])
    # the fluctuation is there: values vary in time around the log-law mean
    assert np.std(coarse["wind_vy[1]"]) > 0.01
