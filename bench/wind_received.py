"""The spectrum the catenary receives: the wind read at the communication step, against the
continuous target, closed form and simulation.

    python bench/wind_received.py [--variants ar4 ar32 spectral ar4:aliased ...] [--segments 16]
                                  [--segment 204.8] [--step 0.005] [--set name=value ...]
                                  [--out out/wind_received]

A variant is ``ar<p>`` or ``spectral``, optionally ``:<sample_target>`` (default: the
parameter's default).

The WindField generates samples every dt = ``sample_interval`` and interpolates linearly in
between; the catenary reads it every communication step h (5 ms in both wind scenarios: the
wind FMU's step, ``scenarios/wind_only.toml`` and ``wind_pantograph_300.toml``). With L = dt/h
an integer, the read series is the samples upsampled by L and filtered with the triangle
g[k] = 1 - |k|/L, so its (time-averaged) one-sided spectrum is, exactly,

    S_recv(f) = S_samples(f) * T(f),   T(f) = [ sin(pi f dt) / (L sin(pi f h)) ]^4

(T -> sinc^4(f dt) for h -> 0: 0.94 at 1 Hz, 0.77 at 2 Hz, 0.16 at 5 Hz for dt = 0.1 s), with
S_samples the spectrum of the samples, periodic in 1/dt: the AR(p) model's own spectrum
(``ARModel.spectrum``), or for ``spectral`` the design spectrum of the harmonics over (0, f_N)
(the continuous target, or what ``sample_target`` makes of it) folded about f_N.

Simulation: the model's ``WindField.velocity`` read every h (exactly what the FMU's
``fmi2DoStep`` returns), the fluctuation at the middle contact-wire point in wind axes, cut into
``--segments`` segments of ``--segment`` s, Welch per segment (scipy.signal.welch, Hann,
nperseg 2^14 = 81.9 s, df = 12.2 mHz); mean and standard error across segments. AR: one
realisation (seed 1) cut into consecutive segments (independent to the AR memory of p dt, as
in the statistics tests); spectral: one segment per seed 1..K (segments of one spectral
realisation share their harmonic amplitudes, so only seeds are independent). Ratios to the
continuous target by band: per segment the band mean of the simulated PSD over the band mean
of the target, then mean ± SE over segments.

Writes ``received.png`` (three components, PSD ratio to the continuous target against f, closed
form as lines, simulation as points with ±1 SE bars), ``received.json`` and prints the table.
Prints figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy import signal

from ocsim_wind import WindBuild, WindField, WindParams
from ocsim_wind.interpolation import sample_design
from ocsim_wind.spectra import SPECTRA

ROOT = Path(__file__).resolve().parents[1]
COMPONENTS = ("along", "cross", "vertical")
#: bands of the table [Hz] (choice: below, across and above the catenary's first modes,
#: 1.1-2.1 Hz, seed Tables 3-5; the top band reaches the Nyquist frequency 5 Hz)
BANDS = [(0.01, 0.1), (0.1, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 3.0), (3.0, 5.0)]


def _variant(v: str) -> dict:
    name, _, tgt = v.partition(":")
    out = {"method": "spectral"} if name == "spectral" else {"method": "ar", "ar_order": int(name[2:])}
    return {**out, "sample_target": tgt} if tgt else out


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def interpolation_transfer(f, dt: float, h: float) -> np.ndarray:
    """[-] spectrum of linear interpolation between samples dt apart, read every h (dt/h an
    integer L): |G(f)|^2 / L^2 with G the triangle filter's response, = T(f) above."""
    f = np.asarray(f, float)
    L = int(round(dt / h))
    x = np.pi * f * h
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(f == 0, 1.0, np.sin(L * x) / (L * np.sin(x)))
    return r**4


def _fold(f, dt):
    """f folded into [0, 1/(2 dt)]: the samples' spectrum is periodic and even."""
    fs = 1.0 / dt
    g = np.mod(f, fs)
    return np.where(g > fs / 2, fs - g, g)


def closed_form(field: WindField, f, h: float) -> np.ndarray:
    """[(m/s)^2/Hz] received PSD at the middle contact-wire point, shape (3, n_f)."""
    p, dt = field.params, field.dt
    i = field.build.points_per_wire // 2
    T = interpolation_transfer(f, dt, h)
    g = _fold(f, dt)
    _, weight = sample_design(p.sample_target, dt)
    out = []
    for c in range(3):
        if field.models:                      # the AR model's own spectrum (periodic)
            s = field.models[c].spectrum(g)[:, i, i]
        else:                                 # the harmonics' design spectrum below f_N
            s = target(field, g)[c] * (1.0 if weight is None else weight(g))
        out.append(s * T)
    return np.array(out)


def target(field: WindField, f) -> np.ndarray:
    p = field.params
    i = field.build.points_per_wire // 2
    names = (p.spectrum_along, p.spectrum_cross, p.spectrum_vertical)
    return np.array([SPECTRA[n](f, field.points[i, 2], field.mean_speed[i], p.friction_velocity)
                     for n in names])


def simulate(params: dict, segments: int, segment: float, h: float, nperseg: int):
    """Welch PSD of each segment, (segments, 3, n_f), and the (first) field."""
    n = int(round(segment / h))
    spectral = params["method"] == "spectral"
    fields, P = [], []
    field = None
    for k in range(segments):
        if field is None or spectral:            # AR: one realisation, consecutive segments
            field = WindField(WindParams(**params, seed=1 + k if spectral else 1), WindBuild())
            fields.append(field)
            t0 = 0
        i = field.build.points_per_wire // 2
        x = np.empty((n, 3))
        for m in range(n):
            x[m] = field.velocity((t0 + m) * h)[i]
        t0 += n
        fluct = (x - field.mean_velocity[i]) @ field.axes    # wind axes: along, cross, vertical
        f, Pk = signal.welch(fluct.T, fs=1.0 / h, window="hann", nperseg=nperseg, axis=-1)
        P.append(Pk)
    return fields[0], f, np.array(P)


def band_ratio(f, P, S, band):
    sel = (f >= band[0]) & (f < band[1])
    return P[..., sel].mean(-1) / S[..., sel].mean(-1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=["ar4", "ar32", "spectral"])
    ap.add_argument("--segments", type=int, default=16, help="segments (spectral: seeds)")
    ap.add_argument("--segment", type=float, default=204.8, help="[s] per segment")
    ap.add_argument("--step", type=float, default=0.005, help="[s] communication step h")
    ap.add_argument("--nperseg", type=int, default=2**14)
    ap.add_argument("--set", dest="sets", action="append", default=[],
                    help="WindParams override name=value (all variants)")
    ap.add_argument("--out", type=Path, default=ROOT / "out/wind_received")
    ap.add_argument("--closed-form", action="store_true",
                    help="closed form only (no simulation): band means over 2000 log-spaced "
                         "frequencies of 0.01-5 Hz and the largest pointwise |ratio - 1| below 2 Hz")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    base = {"mean_speed": 20.0, "deflection_angle": 80.0, "attack_angle": 20.0}   # seed §4.1
    base.update({k: _value(v) for k, v in (s.split("=", 1) for s in a.sets)})
    if a.closed_form:
        return closed_form_table(a, base)
    fc = np.geomspace(0.01, 5.0, 400)
    res = {"args": {k: str(v) for k, v in vars(a).items()}, "bands": BANDS, "variants": {}}
    for v in a.variants:
        params = {**base, **_variant(v)}
        t0 = time.perf_counter()
        field, f, P = simulate(params, a.segments, a.segment, a.step, a.nperseg)  # (K, 3, n_f)
        S_t = target(field, f[1:])
        S_cf = closed_form(field, f[1:], a.step)
        r_sim = np.array([band_ratio(f[1:], P[k][:, 1:], S_t, b) for k in range(len(P))
                          for b in BANDS]).reshape(len(P), len(BANDS), 3)
        r_cf = np.array([band_ratio(f[1:], S_cf, S_t, b) for b in BANDS])   # (bands, 3)
        res["variants"][v] = {
            "params": {**params, "sample_target": field.params.sample_target},
            "wall_s": time.perf_counter() - t0,
            "closed_form_curve": {"f": fc.tolist(),
                                  "ratio": (closed_form(field, fc, a.step) / target(field, fc)).tolist()},
            "f": f[1:].tolist(), "psd_mean": P[:, :, 1:].mean(0).tolist(),
            "psd_se": (P[:, :, 1:].std(0, ddof=1) / np.sqrt(len(P))).tolist(),
            "target": S_t.tolist(),
            "band_closed_form": r_cf.tolist(),
            "band_sim_mean": r_sim.mean(0).tolist(),
            "band_sim_se": (r_sim.std(0, ddof=1) / np.sqrt(len(P))).tolist(),
        }
    (a.out / "received.json").write_text(json.dumps(res))
    print(f"received / continuous target at the middle contact-wire point, h = {a.step} s, "
          f"{a.segments} segments x {a.segment} s, overrides {a.sets}: closed form | simulation ± SE")
    for v, r in res["variants"].items():
        print(f"\n{v}  ({r['wall_s']:.0f} s)")
        print(f"{'band [Hz]':>12} " + " ".join(f"{c:>24}" for c in COMPONENTS))
        for b, band in enumerate(BANDS):
            cells = [f"{r['band_closed_form'][b][c]:.3f} | {r['band_sim_mean'][b][c]:.3f} ± "
                     f"{r['band_sim_se'][b][c]:.3f}" for c in range(3)]
            print(f"{band[0]:>5g}-{band[1]:<5g} " + " ".join(f"{x:>24}" for x in cells))
    plot(res, a.out / "received.png")


def closed_form_table(a, base):
    fc = np.geomspace(0.01, 5.0, 2000)
    curves = {}
    print(f"closed form, received / continuous target, middle contact-wire point, h = {a.step} s; "
          "band means over log-spaced frequencies (along, cross, vertical)")
    for v in a.variants:
        field = WindField(WindParams(**base, **_variant(v), turbulence=v.startswith("ar")),
                          WindBuild())
        S, R = target(field, fc), closed_form(field, fc, a.step)
        below = fc < 2.0
        dev = np.abs(R[:, below] / S[:, below] - 1).max(1)
        curves[f"{v} ({field.params.sample_target})"] = R / S
        print(f"{v} (sample_target {field.params.sample_target}): max |ratio - 1| below 2 Hz "
              + " ".join(f"{d:.3f}" for d in dev))
        for band in BANDS:
            sel = (fc >= band[0]) & (fc < band[1])
            print(f"    {band[0]:>4g}-{band[1]:<4g} Hz: " + " ".join(
                f"{R[c, sel].mean() / S[c, sel].mean():.3f}" for c in range(3)))
        if not v.startswith("ar"):
            # above f_N: the images linear interpolation leaves (spectral only: its samples'
            # spectrum is the design, cheap to evaluate on a fine grid up to 1/(2h))
            f = np.linspace(1e-4, 0.5 / a.step, 2_000_001)
            R, S = closed_form(field, f, a.step), target(field, f)
            for lo, hi in ((5.0, 7.5), (7.5, 10.0), (10.0, 20.0)):
                sel = (f >= lo) & (f < hi)
                print(f"    {lo:>4g}-{hi:<4g} Hz: " + " ".join(
                    f"{R[c, sel].mean() / S[c, sel].mean():.3f}" for c in range(3)))
            print("    variance received / continuous (to 1/(2h)): " + " ".join(
                f"{R[c].sum() / S[c].sum():.3f}" for c in range(3)))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    for k, (label, ratio) in enumerate(curves.items()):
        for c, ax in enumerate(axs):
            ax.semilogx(fc, ratio[c], color=f"C{k}", lw=1.5,
                        ls="--" if "aliased" in label or "band-limited" in label else "-",
                        label=label)
    _decorate(axs)
    fig.suptitle("Closed form: wind the catenary reads every 5 ms (samples every 0.1 s, linear "
                 "interpolation) / continuous target (grey: ±5 %)")
    fig.tight_layout()
    fig.savefig(a.out / "received_closed_form.png", dpi=110)
    plt.close(fig)


def _decorate(axs):
    for c, ax in enumerate(axs):
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhspan(0.95, 1.05, color="0.9", zorder=0)
        ax.axvline(2.0, color="0.5", ls=":", lw=0.8)
        ax.set_title(f"{COMPONENTS[c]} component, middle contact-wire point")
        ax.set_xlabel("frequency f [Hz]")
        ax.set_xlim(0.01, 5.0)
        ax.grid(True, which="both", alpha=0.3)
    axs[0].set_ylabel("received PSD / continuous target PSD [-]")
    axs[0].set_ylim(0.0, 1.5)
    axs[0].legend(fontsize=7, loc="lower left")


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    colors = {"ar4": "C0", "ar32": "C1", "spectral": "C2"}
    for v, r in res["variants"].items():
        col = colors.get(v.split(":")[0], None)
        f = np.array(r["f"])
        cf = r["closed_form_curve"]
        m, se, S = (np.array(r[k]) for k in ("psd_mean", "psd_se", "target"))
        # simulated points averaged over log-spaced bins (for legibility; the table is exact)
        edges = np.geomspace(0.01, 5.0, 31)
        idx = np.digitize(f, edges)
        for c, ax in enumerate(axs):
            ax.semilogx(cf["f"], np.array(cf["ratio"])[c], color=col, lw=1.5,
                        label=f"{v}: closed form")
            xs, ys, es = [], [], []
            for b in range(1, len(edges)):
                sel = idx == b
                if sel.sum() == 0:
                    continue
                xs.append(np.sqrt(edges[b - 1] * edges[b]))
                ys.append(m[c, sel].mean() / S[c, sel].mean())
                es.append(np.sqrt((se[c, sel] ** 2).sum()) / sel.sum() / S[c, sel].mean())
            ax.errorbar(xs, ys, es, fmt="o", ms=3, color=col, label=f"{v}: simulation ± SE")
    _decorate(axs)
    fig.suptitle("Wind the catenary reads every 5 ms (samples every 0.1 s, linear interpolation) "
                 "against the continuous target (grey: ±5 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
