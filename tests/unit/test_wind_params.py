"""Parameter rules of the wind field: each bad input names the variable, value and rule."""
import math

import numpy as np
import pytest

from ocsim_wind import ParameterError, WindBuild, WindField, WindParams, wind_axes, wind_points


@pytest.mark.parametrize("change,pattern", [
    ({"mean_speed": 0.0}, r"`mean_speed` must be > 0, got 0.0 m/s"),
    ({"mean_speed": -5.0}, r"`mean_speed` must be > 0"),
    ({"reference_height": 0.01}, r"`reference_height` must be above `roughness_length`"),
    ({"contact_wire_height": 0.02}, r"`contact_wire_height` must be above `roughness_length`"),
    ({"ar_order": 0}, r"`ar_order` must be an integer >= 1, got 0"),
    ({"sample_interval": 0.5}, r"`sample_interval` must resolve the spectra up to `max_frequency`"),
    ({"mean_speed": math.nan}, r"`mean_speed` must be finite, got nan"),
    ({"attack_angle": 95.0}, r"`attack_angle` must be in \(-90, 90\)"),
    ({"coherence_cx": -1.0}, r"`coherence_cx` must be >= 0"),
    ({"spectrum_cross": "tielman"}, r"`spectrum_cross` must be one of .*did you mean 'tieleman'"),
])
def test_bad_parameters_are_rejected_with_a_clear_message(change, pattern):
    with pytest.raises(ParameterError, match=pattern):
        WindParams(**change)


def test_bad_build_counts():
    with pytest.raises(ParameterError, match=r"`spans` must be an integer >= 1, got 0"):
        WindBuild(spans=0)


def test_default_layout_is_the_seeds_102_points():
    b = WindBuild()
    pts = wind_points(WindParams(), b)
    assert b.n_points == 102 and pts.shape == (102, 3)
    np.testing.assert_allclose(pts[:51, 0], np.arange(51) * 10.0)
    np.testing.assert_allclose(pts[51:, 2], 5.3 + 1.6)
    # zig-zag: +stagger at even supports, -stagger at odd ones
    np.testing.assert_allclose(pts[[0, 5, 10], 1], [0.3, -0.3, 0.3], atol=1e-15)


def test_wind_axes_are_orthonormal_and_reduce_to_seed_eq7():
    T = wind_axes(80.0, 20.0)
    np.testing.assert_allclose(T.T @ T, np.eye(3), atol=1e-15)
    g = np.radians(80.0)
    T0 = wind_axes(80.0, 0.0)
    # seed eq. 7: u_X = u_h cos g + u_p sin g, u_Y = u_h sin g - u_p cos g, u_Z = u_v
    np.testing.assert_allclose(T0 @ [1, 0, 0], [np.cos(g), np.sin(g), 0], atol=1e-15)
    np.testing.assert_allclose(T0 @ [0, 1, 0], [np.sin(g), -np.cos(g), 0], atol=1e-15)
    np.testing.assert_allclose(T0 @ [0, 0, 1], [0, 0, 1], atol=1e-15)
    # seed eq. 10: sin(phi) = sin(g) sin(alpha0), phi the elevation of the mean wind
    assert T[2, 0] == pytest.approx(np.sin(g) * np.sin(np.radians(20.0)), abs=1e-15)


def test_no_turbulence_gives_the_mean_wind_exactly():
    f = WindField(WindParams(turbulence=False), WindBuild(spans=2))
    np.testing.assert_array_equal(f.velocity(3.21), f.mean_velocity)


def test_values_do_not_depend_on_the_query_pattern():
    build = WindBuild(spans=2)
    a = WindField(WindParams(seed=3), build)
    b = WindField(WindParams(seed=3), build)
    fine = {round(k * 0.001, 9): a.velocity(k * 0.001) for k in range(0, 2001)}
    for k in range(0, 41):
        t = k * 0.05
        np.testing.assert_array_equal(b.velocity(t), fine[round(t, 9)])


def test_seeds_reproduce_and_differ():
    build = WindBuild(spans=2)
    a = WindField(WindParams(seed=3), build).velocity(1.0)
    b = WindField(WindParams(seed=3), build).velocity(1.0)
    c = WindField(WindParams(seed=4), build).velocity(1.0)
    np.testing.assert_array_equal(a, b)
    assert np.all(a != c)
