"""``import ocsim`` through the FMUs (issue 22): a run from Python gives the run folder the
command line gives, the results as an xarray Dataset with the FMUs' units and descriptions and
the positions along the line, and the command line's typed errors, raised, not printed."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

import ocsim


@pytest.fixture(scope="module")
def wind_run(scenario_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "wind"
    run = ocsim.run(scenario_dir / "wind_only.toml", out=out, progress=False,
                    set={"simulation.stop_time": 1.0})
    return run


def test_a_run_from_python_is_a_run_folder_with_its_summary(wind_run, capsys):
    run = wind_run
    assert isinstance(run, ocsim.Run) and run.status == "completed" and not run.partial
    assert run.manifest["overrides"] == {"simulation.stop_time": 1.0}
    assert run.manifest["sim_time_s"] == pytest.approx(1.0)
    again = ocsim.open_run(run.folder)
    assert again.summary == run.summary and again.signals == run.signals
    # the start-up (FMUs loaded, initialised) is recorded apart from the stepping
    m = run.manifest
    assert 0 < m["startup_wall_s"] and 0 < m["stepping_wall_s"]
    assert m["startup_wall_s"] + m["stepping_wall_s"] <= m["wall_time_s"] + 1e-6
    assert run.summary["stepping_wall_s"] == m["stepping_wall_s"]
    from ocsim.line.summary_text import format_summary

    text = format_summary(run.summary, m["postprocess"])
    assert f"({m['stepping_wall_s'] / m['sim_time_s']:.2f} s wall per simulated s)" in text


def test_the_dataset_carries_the_fmus_units_descriptions_and_positions(wind_run):
    ds = wind_run.to_xarray()
    with h5py.File(wind_run.results_path, "r") as f:
        rows = f["time"].shape[0]
        cw = np.column_stack([f[f"signals/catenary/cw_dz[{i}]"][:] for i in range(1, 52)])
    assert ds.sizes["time"] == rows == 51                  # 1 s at 20 ms, t = 0 included
    dz = ds["catenary.cw_dz"]
    assert dz.dims == ("time", "catenary.cw_dz_index") and dz.shape == (51, 51)
    np.testing.assert_array_equal(dz.values, cw)
    assert dz.attrs["units"] == "m"
    assert dz.attrs["description"].startswith("[m] Vertical displacement of the contact wire")
    assert "at point i of 51" in dz.attrs["description"]
    # X = (i - 1)·L/P: 50 m spans, 5 points per span (fmus/catenary/README.md §7)
    np.testing.assert_allclose(ds["catenary.cw_dz_x"].values, np.arange(51) * 10.0)
    np.testing.assert_allclose(ds["catenary.midspan_cw_dz_x"].values, 25.0 + 50.0 * np.arange(10))
    # the wind's point 28 is on the contact wire at ((28 - 1) mod 51)·10 m
    assert ds["wind.wind_vy_x"].values.tolist() == [270.0]
    assert ds["wind.wind_vy"].attrs["units"] == "m/s"
    assert ds["catenary.slack_droppers"].attrs["fmi_type"] == "Integer"
    assert json.loads(ds.attrs["manifest"])["fmus"]["catenary"]["kind"] == "catenary"


def test_the_api_raises_the_command_lines_typed_errors_and_prints_nothing(
        wind_run, scenario_dir, capsys):
    with pytest.raises(ocsim.UsageError, match="already holds a run of"):
        ocsim.run(scenario_dir / "wind_only.toml", out=wind_run.folder)
    with pytest.raises(ocsim.UsageError, match="unknown key `stop_tim` in \\[simulation\\]"):
        ocsim.run(scenario_dir / "wind_only.toml", out=wind_run.folder.parent / "x",
                  set={"simulation.stop_tim": 1.0})
    with pytest.raises(ocsim.UsageError, match="cannot read scenario"):
        ocsim.run(scenario_dir / "no_such.toml")
    with pytest.raises(ocsim.UsageError, match="--spans"):
        ocsim.build(wind_run.folder.parent / "fmus", counts={"spans": 0})
    assert capsys.readouterr().out == ""
