"""PNG plots of a run, for railway overhead-line engineers (matplotlib, Agg, no pyplot state).

Each ``plot_*`` function takes arrays, writes one PNG and returns its path; :func:`report`
makes every plot a run directory supports (``ocsim report RUN_DIR``):

- ``contact_force_<pantograph>.png`` -- raw and 0–20 Hz filtered contact force over position,
  mean and mean ± 3σ of the evaluated spans, span boundaries (EN 50317 presentation);
- ``contact_force_spectrum_<pantograph>.png`` -- Welch PSD of the raw and filtered force;
- ``support_uplift.png`` -- uplift at each support over time and its maximum per support;
- ``midspan_displacement.png`` -- lateral/vertical displacement of the mid-span point over
  time (seed Fig. 7);
- ``midspan_spectra.png`` -- their Welch and Yule–Walker AR spectra, mean removed (seed Fig. 8);
- ``max_deviation.png`` -- maximum lateral/vertical deviation along the evaluated spans
  (seed Fig. 6);
- ``b_indices.png`` -- the seed's eq. 16 indices b_p, b_v, b_g (seed Figs. 11, 13, 15).
"""

from __future__ import annotations

import contextvars
import json
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import postprocess as pp

__all__ = [
    "plot_contact_force",
    "plot_force_spectrum",
    "plot_support_uplift",
    "plot_midspan_displacement",
    "plot_displacement_spectra",
    "plot_max_deviation",
    "plot_b_indices",
    "plot_boxplots",
    "report",
]

_DPI = 120


def _figure(nrows=1, ncols=1, height=4.2, width=9.0, sharex=False):
    fig = Figure(figsize=(width, height * nrows if nrows > 1 else height), dpi=_DPI,
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    return fig, axes


#: a note stamped on every figure saved while :func:`report` draws a partial run
_STAMP: contextvars.ContextVar[str] = contextvars.ContextVar("ocsim_plot_stamp", default="")


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if _STAMP.get():
        fig.suptitle(_STAMP.get().upper(), color="C3", fontsize=10, fontweight="bold")
    fig.savefig(path)
    return path


def _span_lines(ax, spans, span_length, first_support_x, xmin, xmax):
    if not span_length:
        return
    j0 = int(np.floor((xmin - first_support_x) / span_length))
    j1 = int(np.ceil((xmax - first_support_x) / span_length))
    for j in range(j0, j1 + 1):
        ax.axvline(first_support_x + j * span_length, color="0.6", lw=0.6, ls=":")
    for s in spans or ():
        ax.axvspan(first_support_x + (s - 1) * span_length, first_support_x + s * span_length,
                   color="tab:green", alpha=0.06, lw=0)


def plot_contact_force(path, position, force_raw, force_filtered, stats: Mapping | None = None, *,
                       spans=None, span_length=None, first_support_x=0.0, title="Contact force"):
    """Contact force [N] over position [m]: raw, filtered, mean and mean ± 3σ of ``stats``."""
    x = np.asarray(position, float)
    fig, ax = _figure(height=4.5, width=10)
    ax = ax[0, 0]
    _span_lines(ax, spans, span_length, first_support_x, x.min(), x.max())
    ax.plot(x, force_raw, color="0.7", lw=0.6, label="raw")
    ax.plot(x, force_filtered, color="tab:blue", lw=1.1, label="filtered 0–20 Hz")
    if stats and "mean" in stats:
        m, s = stats["mean"], stats["std"]
        ax.axhline(m, color="k", lw=1.0, label=f"mean $F_m$ = {m:.1f} N")
        ax.axhline(m + 3 * s, color="tab:red", ls="--", lw=1.0,
                   label=f"$F_m \\pm 3\\sigma$ ({m - 3 * s:.1f} … {m + 3 * s:.1f} N), σ = {s:.1f} N")
        ax.axhline(m - 3 * s, color="tab:red", ls="--", lw=1.0)
        if "max" in stats:
            ax.set_title(f"{title}\nspans {stats.get('spans_evaluated')}: max {stats['max']:.1f} N, "
                         f"min {stats['min']:.1f} N, contact loss "
                         f"{stats['contact_loss_percent']:.2f} %", fontsize=10)
    else:
        ax.set_title(title)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Pantograph position X [m]")
    ax.set_ylabel("Contact force [N]")
    ax.set_xlim(x.min(), x.max())
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return _save(fig, path)


def plot_force_spectrum(path, force_raw, force_filtered, fs: float, *, speed=None,
                        span_length=None, title="Contact force spectrum"):
    """Welch PSD [N²/Hz] of the raw and filtered force up to 50 Hz, with the 20 Hz cut-off and
    (given speed [m/s] and span length [m]) the span-passing frequency v/L and harmonics 2–5."""
    fig, ax = _figure()
    ax = ax[0, 0]
    curves = []
    for sig, label, kw in ((force_raw, "raw", dict(color="0.6", lw=0.8)),
                           (force_filtered, "filtered 0–20 Hz", dict(color="tab:blue", lw=1.2))):
        sig = np.asarray(sig, float)
        f, S = pp.welch_spectrum(sig, fs, nperseg=min(sig.size, max(256, sig.size // 4)))
        ax.semilogy(f[1:], S[1:], label=label, **kw)
        curves.append((f, S))
    ax.axvline(pp.FILTER_CUTOFF_HZ, color="tab:red", ls="--", lw=1, label="20 Hz cut-off")
    if speed and span_length:
        f_span = speed / span_length
        for n in range(1, 6):
            ax.axvline(n * f_span, color="tab:green", lw=0.8, alpha=0.6,
                       label=f"span passing v/L = {f_span:.2f} Hz, harmonics 2–5" if n == 1 else None)
    ax.set_xlim(0, min(50.0, fs / 2))
    _ylim_in(ax, curves, min(50.0, fs / 2))
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("PSD of contact force [N²/Hz]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_support_uplift(path, t, uplift, supports: Sequence[int] | None = None,
                        evaluated: Sequence[int] = (), title="Uplift at the supports"):
    """Uplift [mm] of the contact wire at each steady arm over time, and its maximum per support.

    ``uplift`` in m, shape (n_t, n_supports); ``evaluated`` supports are highlighted."""
    u = 1000.0 * np.asarray(uplift, float)
    supports = list(supports) if supports is not None else list(range(1, u.shape[1] + 1))
    fig, axes = _figure(2, 1, height=3.3)
    a0, a1 = axes[0, 0], axes[1, 0]
    cmap = [f"C{i % 10}" for i in range(len(supports))]
    for i, j in enumerate(supports):
        a0.plot(t, u[:, i], lw=1.3 if j in evaluated else 0.7, color=cmap[i],
                alpha=1.0 if j in evaluated else 0.5, label=f"support {j}")
    a0.set_xlabel("Time [s]")
    a0.set_ylabel("Uplift [mm]")
    a0.set_title(title)
    a0.legend(fontsize=7, ncol=min(6, len(supports)), loc="upper left")
    colors = ["tab:orange" if j in evaluated else "tab:gray" for j in supports]
    a1.bar([str(j) for j in supports], u.max(axis=0), color=colors)
    a1.set_xlabel("Support number" + (" (orange: bounding the evaluated spans)" if evaluated else ""))
    a1.set_ylabel("Maximum uplift [mm]")
    return _save(fig, path)


def plot_midspan_displacement(path, t, lateral, vertical, *, label="", title=None):
    """Lateral and vertical displacement [mm] of a wire point over time (seed Fig. 7).

    ``lateral``, ``vertical`` in m; a dict {case label: array} overlays several cases."""
    fig, axes = _figure(2, 1, height=3.2, sharex=True)
    for ax, data, name in ((axes[0, 0], lateral, "Lateral (Y)"), (axes[1, 0], vertical, "Vertical (Z)")):
        cases = data if isinstance(data, Mapping) else {label or None: data}
        for lab, y in cases.items():
            ax.plot(t, 1000.0 * np.asarray(y, float), lw=0.8, label=lab)
        ax.set_ylabel(f"{name} displacement [mm]")
        if any(k for k in cases):
            ax.legend(fontsize=8)
    axes[1, 0].set_xlabel("Time [s]")
    axes[0, 0].set_title(title or "Displacement of the contact wire at mid-span")
    return _save(fig, path)


def _ylim_in(ax, curves, xmax):
    vals = np.concatenate([S[(f > 0) & (f <= xmax)] for f, S in curves])
    vals = vals[vals > 0]
    if vals.size:
        ax.set_ylim(vals.min() / 3, vals.max() * 3)


def plot_displacement_spectra(path, lateral, vertical, fs: float, *, ar_order=20, fmax=5.0,
                              natural_frequencies: Mapping[str, float] | None = None,
                              title="Spectra of the mid-span displacement (mean removed)"):
    """Welch and Yule–Walker AR PSD [mm²/Hz] of lateral and vertical displacement (seed Fig. 8).

    The signals are first decimated to about 4·``fmax`` (:func:`postprocess.downsample`) so the
    AR model resolves the wire modes; ``natural_frequencies`` e.g. {"lateral": 0.9} [Hz] are
    marked."""
    fig, axes = _figure(2, 1, height=3.3)
    for ax, y, name in ((axes[0, 0], lateral, "lateral"), (axes[1, 0], vertical, "vertical")):
        y, fs_d = pp.downsample(1000.0 * np.asarray(y, float), fs, min(fs, 4.0 * fmax))
        f, S = pp.welch_spectrum(y - y.mean(), fs_d, nperseg=min(y.size, max(64, y.size // 8)))
        ax.semilogy(f[1:], S[1:], color="0.5", lw=0.8, label="Welch")
        fa, Sa, _, _ = pp.ar_spectrum(y, fs_d, order=ar_order, f=np.linspace(0, min(fmax, fs_d / 2), 800))
        ax.semilogy(fa[1:], Sa[1:], color="tab:blue", lw=1.4, label=f"Yule–Walker AR({ar_order})")
        _ylim_in(ax, [(f, S), (fa, Sa)], min(fmax, fs_d / 2))
        if natural_frequencies and name in natural_frequencies:
            ax.axvline(natural_frequencies[name], color="tab:red", ls="--", lw=1,
                       label=f"1st {name} mode {natural_frequencies[name]:.2f} Hz")
        ax.set_xlim(0, min(fmax, fs / 2))
        ax.set_ylabel(f"PSD {name} [mm²/Hz]")
        ax.legend(fontsize=8)
    axes[1, 0].set_xlabel("Frequency [Hz]")
    axes[0, 0].set_title(title)
    return _save(fig, path)


def plot_max_deviation(path, x, lateral_max_abs, vertical_max_abs, *, spans=None, span_length=None,
                       first_support_x=0.0, dropper_x=None, title="Maximum deviation of the contact wire"):
    """Maximum |deviation| [mm] at each wire point along the spans (seed Fig. 6)."""
    x = np.asarray(x, float)
    fig, axes = _figure(2, 1, height=3.2, sharex=True)
    for ax, d, name in ((axes[0, 0], lateral_max_abs, "lateral"), (axes[1, 0], vertical_max_abs, "vertical")):
        _span_lines(ax, None, span_length, first_support_x, x.min(), x.max())
        ax.plot(x, 1000.0 * np.asarray(d, float), "o-", ms=3, lw=1.2, color="tab:blue")
        for xd in dropper_x or ():
            ax.axvline(xd, color="tab:orange", lw=0.5, alpha=0.6)
        ax.set_ylabel(f"Max {name} deviation [mm]")
    axes[1, 0].set_xlabel("Position along the track X [m]")
    sub = f" (spans {list(spans)})" if spans else ""
    axes[0, 0].set_title(title + sub)
    return _save(fig, path)


def plot_b_indices(path, cases: Mapping[str, Mapping[str, float]], *, xlabel="Case",
                   title="Integrated displacement indices (seed eq. 16)"):
    """Grouped bars of b_p, b_v, b_g [m·s] per case ({case label: {"b_p":…, "b_v":…, "b_g":…}})."""
    labels = list(cases)
    keys = ("b_p", "b_v", "b_g")
    names = {"b_p": "$b_p$ lateral", "b_v": "$b_v$ vertical", "b_g": "$b_g$ global"}
    fig, ax = _figure(width=max(6.0, 1.2 * len(labels) + 3))
    ax = ax[0, 0]
    w = 0.8 / len(keys)
    pos = np.arange(len(labels))
    for i, k in enumerate(keys):
        vals = [cases[c][k] for c in labels]
        bars = ax.bar(pos + (i - 1) * w, vals, w, label=names[k])
        ax.bar_label(bars, fmt="%.3g", fontsize=7)
    ax.set_xticks(pos, labels)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("Index b [m·s]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_boxplots(path, cases: Mapping[str, Sequence[float]], *, ylabel, xlabel="Case",
                  title="Boxplots (whiskers: min and max)", scale=1000.0):
    """Boxplots per case (seed Figs. 9–10): median, quartiles, whiskers at min/max.

    Values are multiplied by ``scale`` (m → mm by default; say so in ``ylabel``)."""
    fig, ax = _figure(width=max(6.0, 0.9 * len(cases) + 3))
    ax = ax[0, 0]
    stats = []
    for label, samples in cases.items():
        s = pp.boxplot_stats(scale * np.asarray(samples, float))
        stats.append({"label": label, "med": s["median"], "q1": s["q1"], "q3": s["q3"],
                      "whislo": s["whislo"], "whishi": s["whishi"], "fliers": []})
    ax.bxp(stats, showfliers=False, medianprops={"color": "tab:red"})
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return _save(fig, path)


def report(run_dir, out_dir=None) -> list[Path]:
    """Write every plot the results of ``run_dir`` support; returns the PNG paths.

    Needs ``manifest.json`` and ``results.h5``/``results.csv``; uses ``summary.json`` if present
    (computed otherwise)."""
    from ..cosim.results import partial_run_note, read_results, results_file

    run_dir = Path(run_dir)
    out_dir = Path(out_dir) if out_dir else run_dir / "plots"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    post = manifest.get("postprocess") or {}
    dt = manifest["output_interval"]
    res = read_results(results_file(run_dir))
    token = _STAMP.set(partial_run_note(manifest))
    try:
        return _report(run_dir, out_dir, manifest, res, post, dt)
    finally:
        _STAMP.reset(token)


def _report(run_dir, out_dir, manifest, res, post, dt) -> list[Path]:
    from .summary import summarize

    fs = 1.0 / dt
    summary_path = run_dir / "summary.json"
    summary = (json.loads(summary_path.read_text()) if summary_path.exists()
               else summarize(res, post, dt))
    spans, L, x0 = post.get("spans"), post.get("span_length"), post.get("first_support_x", 0.0)
    written: list[Path] = []
    for p in post.get("pantographs", []):
        if f"{p}.contact_force" not in res or f"{p}.x" not in res:
            continue
        raw = np.asarray(res[f"{p}.contact_force"], float)
        filt = pp.filter_contact_force(raw, fs)
        stats = summary.get("pantographs", {}).get(p)
        written.append(plot_contact_force(out_dir / f"contact_force_{p}.png", res[f"{p}.x"], raw, filt,
                                          stats if stats and "mean" in stats else None, spans=spans,
                                          span_length=L, first_support_x=x0,
                                          title=f"Contact force, {p} — {manifest.get('title', '')}"))
        x = np.asarray(res[f"{p}.x"], float)
        speed = (x[-1] - x[0]) / (res.time[-1] - res.time[0]) if res.time.size > 1 else None
        written.append(plot_force_spectrum(out_dir / f"contact_force_spectrum_{p}.png", raw, filt, fs,
                                           speed=speed, span_length=L,
                                           title=f"Contact force spectrum, {p}"))
    cat = post.get("catenary")
    if cat:
        written += _catenary_plots(out_dir, res, cat, post, summary, fs,
                                   manifest.get("title", "run"))
    return written


def _catenary_plots(out_dir, res, cat, post, summary, fs: float, title: str) -> list[Path]:
    """The plots of the wire displacements a run recorded (support uplift, mid-span, maximum
    deviation along the spans)."""
    from .summary import displacements_along_line, midspan_series

    written: list[Path] = []
    spans, L, x0 = post.get("spans"), post.get("span_length"), post.get("first_support_x", 0.0)
    try:
        u, sup = res.matrix(cat, "support_uplift")
        evaluated = pp.span_supports(spans) if spans else ()
        written.append(plot_support_uplift(out_dir / "support_uplift.png", res.time, u, sup, evaluated))
    except KeyError:
        pass
    try:
        ly, lz, info = midspan_series(res, cat, post)
    except KeyError:
        ly = None
    if ly is not None:
        span = int(post.get("midspan_span", 5))
        where = f"X = {info['x']:.1f} m" if info.get("x") is not None else info["signal"]
        note = "" if info["exact_midspan"] else " (nearest monitor point)"
        written.append(plot_midspan_displacement(
            out_dir / "midspan_displacement.png", res.time, ly, lz,
            title=f"Contact wire at {where}, span {span}{note}"))
        written.append(plot_displacement_spectra(out_dir / "midspan_spectra.png", ly, lz, fs))
        b = summary.get("displacement_indices") or pp.displacement_indices(res.time, ly, lz)
        written.append(plot_b_indices(out_dir / "b_indices.png",
                                      {title: b}))
    try:  # the monitor points and, if recorded, the exact mid-span points (midspan_cw_d*[s])
        xs, dy, dz = displacements_along_line(res, cat, post)
    except KeyError:
        dy = None
    if dy is not None:
        lat = pp.max_deviation_along_spans(dy, xs, spans, L, x0)
        ver = pp.max_deviation_along_spans(dz, xs, spans, L, x0)
        written.append(plot_max_deviation(out_dir / "max_deviation.png", lat["x"], lat["max_abs"],
                                          ver["max_abs"], spans=spans, span_length=L,
                                          first_support_x=x0))
    return written


def run_state(run_dir) -> str:
    """``""`` for a completed run, else what is partial about it (see
    :func:`ocsim.cosim.results.partial_run_note`)."""
    from ..cosim.results import partial_run_note

    return partial_run_note(json.loads((Path(run_dir) / "manifest.json").read_text()))
