"""Plots from synthetic data: every plot is written, is a real PNG, and report() finds them all.

Set OCSIM_PLOT_DIR to keep the figures (e.g. to look at them).
"""

import json
import os

import numpy as np
import pytest
import scipy.signal

from ocsim.line import plots
from ocsim.line import postprocess as pp
from ocsim.cosim.results import HDF5Writer, Signal

L, SPANS, V, FS = 60.0, 10, 300 / 3.6, 1000.0  # span [m], spans, speed [m/s], sample rate [Hz]
PPS = 6  # wire points per span (10 m apart)


def synthetic_run(n_wire=SPANS * PPS + 1):
    """A contact force with span and dropper periodicity, uplift peaks as the pantograph passes,
    and a wind-driven AR(2)-like mid-span sway with a 1 Hz resonance."""
    rng = np.random.default_rng(2018)
    t = np.arange(0, SPANS * L / V, 1 / FS)
    x = V * t
    force = (115 + 25 * np.sin(2 * np.pi * x / L) + 12 * np.sin(2 * np.pi * x / 6.5)
             + 15 * rng.standard_normal(t.size))
    force = np.maximum(force, 0.0)
    sup_x = np.arange(SPANS + 1) * L
    uplift = 0.055 * np.exp(-(((x[:, None] - sup_x[None, :]) / 12.0) ** 2))
    r, f0 = 0.995, 1.0  # resonance at 1 Hz
    a = [1, -2 * r * np.cos(2 * np.pi * f0 / FS), r**2]
    sway = scipy.signal.lfilter([1.0], a, rng.standard_normal(t.size)) * 2e-4
    xs = np.arange(n_wire) * L / PPS
    shape = np.abs(np.sin(np.pi * xs / L))
    dy = 0.08 * shape[None, :] + sway[:, None] * shape[None, :]
    dz = 0.01 * shape[None, :] + 0.3 * sway[:, None] * shape[None, :]
    return t, x, force, uplift, xs, dy, dz


@pytest.fixture
def plot_dir(tmp_path):
    keep = os.environ.get("OCSIM_PLOT_DIR")
    return type(tmp_path)(keep) if keep else tmp_path


def is_png(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000  # a blank figure is smaller


def wind_sway(duration=80.0, fs=100.0):
    """80 s of mid-span sway at 100 Hz: mean deflection plus a 1 Hz resonance (seed §4.1)."""
    rng = np.random.default_rng(80)
    t = np.arange(0, duration, 1 / fs)
    r = 0.99
    a = [1, -2 * r * np.cos(2 * np.pi * 1.0 / fs), r**2]
    sway = scipy.signal.lfilter([1.0], a, rng.standard_normal(t.size)) * 1e-3
    return t, 0.08 + sway, 0.01 + 0.3 * sway


def test_every_plot_function_writes_a_png(plot_dir):
    t, x, force, uplift, xs, dy, dz = synthetic_run()
    tw, yw, zw = wind_sway()
    filt = pp.filter_contact_force(force, FS)
    stats = pp.contact_statistics(filt, x, [5, 6], L, force_raw=force, uplift=uplift)
    mid = 4 * PPS + PPS // 2  # 0-based column of the middle of span 5
    lat = pp.max_deviation_along_spans(dy, xs, [5, 6], L)
    ver = pp.max_deviation_along_spans(dz, xs, [5, 6], L)
    paths = [
        plots.plot_contact_force(plot_dir / "contact_force.png", x, force, filt, stats, spans=[5, 6],
                                 span_length=L, title="Synthetic contact force, 300 km/h"),
        plots.plot_force_spectrum(plot_dir / "force_spectrum.png", force, filt, FS, speed=V, span_length=L),
        plots.plot_support_uplift(plot_dir / "uplift.png", t, uplift, evaluated=[5, 6, 7]),
        plots.plot_midspan_displacement(plot_dir / "midspan.png", tw, {"U = 20 m/s": yw,
                                        "U = 10 m/s": 0.25 * yw}, {"U = 20 m/s": zw, "U = 10 m/s": 0.25 * zw}),
        plots.plot_displacement_spectra(plot_dir / "spectra.png", yw, zw, 100.0,
                                        natural_frequencies={"lateral": 1.0, "vertical": 1.0}),
        plots.plot_max_deviation(plot_dir / "max_deviation.png", lat["x"], lat["max_abs"], ver["max_abs"],
                                 spans=[5, 6], span_length=L),
        plots.plot_b_indices(plot_dir / "b.png", {
            f"T = {T} kN": pp.displacement_indices(t, dy[:, mid] * s, dz[:, mid] * s)
            for T, s in ((20, 1.0), (25, 0.8), (30, 0.65))}, xlabel="Contact wire tension"),
        plots.plot_boxplots(plot_dir / "box.png", {f"γ = {g}°": dy[:, mid] * (g / 90) for g in (30, 60, 90)},
                            ylabel="Lateral displacement [mm]", xlabel="Wind deflection angle"),
    ]
    for p in paths:
        assert is_png(p), p


def test_report_from_a_run_directory(tmp_path):
    t, x, force, uplift, xs, dy, dz = synthetic_run()
    names = ([Signal("pantograph1", "contact_force", unit="N"), Signal("pantograph1", "x", unit="m")]
             + [Signal("catenary", f"support_uplift[{j}]", unit="m") for j in range(1, SPANS + 2)]
             + [Signal("catenary", f"cw_dy[{i}]", unit="m") for i in range(1, xs.size + 1)]
             + [Signal("catenary", f"cw_dz[{i}]", unit="m") for i in range(1, xs.size + 1)])
    with HDF5Writer(tmp_path / "results.h5", names, chunk_rows=2000) as w:
        for k in range(t.size):
            w.append(t[k], [force[k], x[k], *uplift[k], *dy[k], *dz[k]])
    post = {"pantographs": ["pantograph1"], "catenary": "catenary", "spans": [5, 6], "span_length": L,
            "first_support_x": 0.0, "points_per_span": PPS, "midspan_span": 5}
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"title": "synthetic", "output_interval": 1 / FS, "postprocess": post}))
    written = plots.report(tmp_path)
    assert sorted(p.name for p in written) == sorted([
        "contact_force_pantograph1.png", "contact_force_spectrum_pantograph1.png", "support_uplift.png",
        "midspan_displacement.png", "midspan_spectra.png", "max_deviation.png", "b_indices.png"])
    assert all(is_png(p) for p in written)
