"""A run's results as an xarray Dataset (``ocsim.open_run(DIR).to_xarray()``), netCDF export,
and what ``open_run`` says of a folder that is not a run, a damaged results file or a newer
format (issue 22). Runs of the fake line system (tests/fakes.py) and synthetic results files:
no FMU."""
from __future__ import annotations

import json
import signal
import textwrap

import h5py
import numpy as np
import pytest
import xarray as xr

import ocsim
from fakes import LINE_FAKES_TOML, describe_line_fakes
from ocsim.cli import EXIT_BAD_INPUT, main
from ocsim.cosim.interrupt import RunInterrupted
from ocsim.cosim.results import HDF5Writer, Signal, read_results
from ocsim.cosim.results import dataset as dataset_module
from ocsim.cosim.results.dataset import results_dataset
from ocsim.line.run import run_scenario
from ocsim.line.scenario import parse_scenario
from test_run_reliability import SendSignal, _factory

TEXT = LINE_FAKES_TOML + textwrap.dedent("""
    [instances.pantograph1.parameters]
    speed = 50.0
    [record]
    signals = ["catenary.support_uplift[*]", "catenary.contact_z", "pantograph1.contact_force"]
    [postprocess]
    span_length = 5.0
    spans = [1]
    """)


def _run(tmp_path, stop_after=None, overrides=None):
    sc = parse_scenario(TEXT, describe=describe_line_fakes, overrides=overrides)
    observers = [SendSignal(stop_after, signal.SIGTERM)] if stop_after else []
    if stop_after:
        with pytest.raises(RunInterrupted):
            run_scenario(sc, tmp_path, slave_factory=_factory, progress=False,
                         extra_observers=observers)
    else:
        run_scenario(sc, tmp_path, slave_factory=_factory, progress=False)
    return ocsim.open_run(tmp_path)


def test_a_run_as_a_dataset_with_time_units_vectors_positions_and_attrs(tmp_path):
    run = _run(tmp_path, overrides={"simulation.stop_time": 0.1})
    assert run.status == "completed" and not run.partial
    assert run.overrides == {"simulation.stop_time": 0.1}
    ds = run.to_xarray()
    res = read_results(tmp_path / "results.h5")
    np.testing.assert_array_equal(ds["time"].values, res.time)
    assert ds["time"].attrs["units"] == "s" and ds.sizes["time"] == 101
    # a vector along its own dimension, the FMI index as coordinate, X = (j - 1)·L at supports
    up = ds["catenary.support_uplift"]
    assert up.dims == ("time", "catenary.support_uplift_index")
    assert list(ds["catenary.support_uplift_index"].values) == [1, 2, 3]
    np.testing.assert_array_equal(ds["catenary.support_uplift_x"].values, [0.0, 5.0, 10.0])
    assert ds["catenary.support_uplift_x"].attrs["units"] == "m"
    for j in (1, 2, 3):   # bit for bit the recorded columns
        np.testing.assert_array_equal(up.sel({"catenary.support_uplift_index": j}).values,
                                      res[f"catenary.support_uplift[{j}]"])
    np.testing.assert_array_equal(ds["pantograph1.contact_force"].values,
                                  res["pantograph1.contact_force"])
    assert ds["pantograph1.contact_force"].dims == ("time",)
    assert ds["pantograph1.contact_force"].attrs["fmi_type"] == "Real"
    # the scenario, its overrides and the manifest travel with the data
    assert ds.attrs["partial"] == 0 and ds.attrs["status"] == "completed"
    assert json.loads(ds.attrs["overrides"]) == {"simulation.stop_time": 0.1}
    assert json.loads(ds.attrs["manifest"])["title"] == run.title
    assert "[simulation]" in ds.attrs["scenario"]
    # only some signals
    some = run.to_xarray(["catenary.support_uplift", "pantograph1.contact_force"])
    assert set(some.data_vars) == {"catenary.support_uplift", "pantograph1.contact_force"}
    with pytest.raises(KeyError, match="no recorded signal `catenary.contact_zz`"):
        run.to_xarray(["catenary.contact_zz"])


def test_an_interrupted_run_reads_as_the_exact_prefix_on_disk_marked_partial(tmp_path):
    run = _run(tmp_path, stop_after=60)
    assert run.status == "interrupted" and run.partial
    ds = run.to_xarray()
    with h5py.File(tmp_path / "results.h5", "r") as f:
        rows = f["time"].shape[0]
        force = f["signals/pantograph1/contact_force"][:]
    assert ds.sizes["time"] == rows == 61            # t = 0 … 0.060 s, every step recorded
    np.testing.assert_array_equal(ds["pantograph1.contact_force"].values, force)
    assert ds.attrs["partial"] == 1
    assert ds.attrs["partial_note"] == 'partial run (status "interrupted"; 0.06 of 0.2 s simulated)'


def _synthetic(path, rows: int, n_vector: int, interval: float):
    """A results file shaped like a long wind run: ``wind.wind_vy[1..n]`` and one scalar."""
    signals = [Signal("wind", f"wind_vy[{i}]", unit="m/s",
                      description=f"[m/s] Wind velocity Y at point {i}")
               for i in range(1, n_vector + 1)] + [Signal("catenary", "slack_droppers",
                                                          "Integer", "1", "[1] slack")]
    w = HDF5Writer(path, signals, attrs={"title": "synthetic"}, chunk_rows=1024)
    t = np.arange(rows) * interval
    for k in range(rows):
        w.append(t[k], [float(k + i) for i in range(n_vector)] + [k % 3])
    w.close()
    return t


def test_a_600_s_wind_record_is_read_only_where_asked(tmp_path, monkeypatch):
    path = tmp_path / "results.h5"
    t = _synthetic(path, rows=30001, n_vector=40, interval=0.02)    # 600 s at 50 Hz
    reads = []
    real = dataset_module._column

    def counting(f, name, rows, dtype):
        a = real(f, name, rows, dtype)
        reads.append((name, np.size(a)))
        return a

    monkeypatch.setattr(dataset_module, "_column", counting)
    ds = results_dataset(path)
    assert reads == []                               # only `time` is read to make it
    assert ds["wind.wind_vy"].shape == (30001, 40) and ds["time"].values[-1] == t[-1]
    assert ds["wind.wind_vy"].attrs["description"] == "[m/s] Wind velocity Y at point i"
    one = ds["wind.wind_vy"].sel({"wind.wind_vy_index": 7}).isel(time=slice(100, 110)).values
    np.testing.assert_array_equal(one, np.arange(100, 110) + 6.0)
    assert reads == [("wind.wind_vy[7]", 10)]         # one column, ten rows
    reads.clear()
    assert int(ds["catenary.slack_droppers"][-1]) == 30000 % 3
    assert reads == [("catenary.slack_droppers", 1)]


def test_a_column_shorter_than_time_cuts_every_variable_to_the_common_prefix(tmp_path):
    path = tmp_path / "results.h5"
    _synthetic(path, rows=50, n_vector=3, interval=0.1)
    with h5py.File(path, "a") as f:       # a writer killed between two columns' writes
        f["signals/wind/wind_vy[2]"].resize((47,))
    ds = results_dataset(path)
    assert ds.sizes["time"] == 47
    np.testing.assert_array_equal(ds["wind.wind_vy"].values[:, 1], np.arange(47) + 1.0)


def test_netcdf_export_round_trips_through_xarray(tmp_path, capsys):
    run = _run(tmp_path / "run", overrides={"simulation.stop_time": 0.05})
    assert main(["export-netcdf", str(run.folder)]) == 0
    out = capsys.readouterr().out.strip()
    assert out == str(run.folder / "results.nc")
    with xr.open_dataset(out, engine="h5netcdf") as back:
        ds = run.to_xarray()
        np.testing.assert_array_equal(back["catenary.support_uplift"].values,
                                      ds["catenary.support_uplift"].values)
        np.testing.assert_array_equal(back["catenary.support_uplift_x"].values, [0.0, 5.0, 10.0])
        assert back["time"].attrs["units"] == "s"
        assert back.attrs["title"] == run.title and back.attrs["partial"] == 0
    other = tmp_path / "f.nc"
    assert main(["export-netcdf", str(run.folder), "--out", str(other), "--signals",
                 "pantograph1.contact_force"]) == 0
    with xr.open_dataset(other, engine="h5netcdf") as back:
        assert set(back.data_vars) == {"pantograph1.contact_force"}


def test_open_run_says_which_folder_is_not_a_run_and_why(tmp_path, capsys):
    with pytest.raises(ocsim.NotARunError, match="is not a run folder: it does not exist"):
        ocsim.open_run(tmp_path / "nothing")
    with pytest.raises(ocsim.NotARunError, match="is not a run folder: no manifest.json"):
        ocsim.open_run(tmp_path)
    (tmp_path / "manifest.json").write_text("{}")
    with pytest.raises(ocsim.NotARunError, match="not an ocsim run's manifest"):
        ocsim.open_run(tmp_path)
    # the CLI reports the same error, exit 2
    assert main(["export-netcdf", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "not an ocsim run's manifest" in capsys.readouterr().err


def test_open_run_refuses_a_newer_format_and_a_damaged_results_file(tmp_path):
    run = _run(tmp_path, overrides={"simulation.stop_time": 0.05})
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    newer = tmp_path.parent / f"{tmp_path.name}_newer"
    newer.mkdir()
    (newer / "manifest.json").write_text(json.dumps({**manifest, "ocsim_results_version": 99}))
    with pytest.raises(ocsim.NewerFormatError, match="written by a newer ocsim .results "
                                                     "format 99"):
        ocsim.open_run(newer)
    data = bytearray(run.results_path.read_bytes())
    data[len(data) // 2] ^= 0xFF                         # one flipped byte after the run
    run.results_path.write_bytes(bytes(data))
    with pytest.raises(ocsim.DamagedResultsError, match="is not the file the run wrote"):
        ocsim.open_run(tmp_path)
    assert issubclass(ocsim.DamagedResultsError, ocsim.UsageError)


def test_a_run_recorded_as_csv_gives_the_same_dataset_read_whole(tmp_path):
    h5 = _run(tmp_path / "h5", overrides={"simulation.stop_time": 0.05}).to_xarray()
    csv = _run(tmp_path / "csv", overrides={"simulation.stop_time": 0.05,
                                            "record.format": "csv"})
    assert csv.results_path.name == "results.csv"
    assert csv.signals == ocsim.open_run(tmp_path / "h5").signals
    ds = csv.to_xarray()
    for name in ("catenary.support_uplift", "pantograph1.contact_force"):
        assert ds[name].dims == h5[name].dims
        np.testing.assert_array_equal(ds[name].values, h5[name].values)
    assert list(ds["catenary.support_uplift_index"].values) == [1, 2, 3]
    np.testing.assert_array_equal(ds["catenary.support_uplift_x"].values, [0.0, 5.0, 10.0])


def test_descriptions_missing_from_an_older_file_come_from_the_callable(tmp_path):
    path = tmp_path / "results.h5"
    _synthetic(path, rows=5, n_vector=2, interval=0.1)
    asked = []
    with h5py.File(path, "a") as f:       # as written before the datasets had descriptions
        for name in ("wind_vy[1]", "wind_vy[2]"):
            del f[f"signals/wind/{name}"].attrs["description"]
    ds = results_dataset(path, descriptions=lambda: asked.append(1) or {
        "wind.wind_vy[1]": "[m/s] Wind velocity Y at point 1"})
    assert asked == [1]
    assert ds["wind.wind_vy"].attrs["description"] == "[m/s] Wind velocity Y at point i"
    results_dataset(tmp_path / "results.h5", signals=["catenary.slack_droppers"],
                    descriptions=lambda: asked.append(2) or {})
    assert asked == [1]                   # every selected dataset has one: not asked
