"""``ocsim wind-check``: run WindField.fmu in FMPy and compare its statistics with the targets.

The FMU is stepped at its sample interval for K independent segments (``method = "ar"``: K
consecutive segments of one run; ``"spectral"``: one run per segment, seeds seed..seed+K-1,
because the segments of one spectral realisation share their harmonic amplitudes and only seeds
are independent); the total velocities it outputs are turned back into wind-axis fluctuations
(mean removed, projected on the along/cross/vertical axes of gamma and alpha0) and compared with

- the spectrum the samples must carry (``sample_target``: the seed Table 2 target aliased at
  the sample interval, band-limited at Nyquist, or band-limited and divided by the linear
  interpolation's transfer), the continuous target, and the generator's own spectrum (the AR
  model's; the spectral method's is the target), over 0.02-2 Hz, with the standard error across
  segments;
- the Davenport coherence at 10 m and 50 m separation along the contact wire, and the
  generator's own (the AR model's; the spectral method's is Davenport exactly).

Writes ``spectra.png``, ``coherence.png``, ``timeseries.png`` and ``wind_check.json``.

The targets come from the wind model package, computed in a subprocess
(:mod:`ocsim.line.model_call`): this process hosts WindField.fmu, whose slave ships its
own ``ocsim_wind``, and must not import the source tree's.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from .model_call import call_model
from .estimators import band_means, segment_statistics

NPERSEG = 2048
BAND = (0.02, 2.0)
COMPONENT_LABELS = ("along-wind u_h (Kaimal)", "cross-wind u_p (Tieleman)",
                    "vertical u_v (Panofsky)")


#: frequency bins averaged into one band of the coherence estimate
BAND_BINS = 4
#: offsets (in points) of the coherence partners from the reference point: 10 m and 50 m
PARTNERS = (1, 5)


def _targets(params: dict, build: Optional[dict] = None) -> dict:
    """The model's targets, computed in a subprocess (see the module docstring)."""
    return call_model("ocsim_wind.validation:check_targets", params=params, nperseg=NPERSEG,
                      band_bins=BAND_BINS, partner_offsets=list(PARTNERS), build=build)


def run_fmu(path: Path, params: Dict[str, float], n_steps: int, dt: float, progress=True):
    """Step the FMU ``n_steps`` times by ``dt`` and return all outputs, shape (n+1, N, 3).

    Driven through :class:`ocsim.cosim.fmpy_slave.FMPySlave` (logging on; a failed call raises a
    SimulationError naming the call, the time and the FMU's messages)."""
    from tqdm import tqdm

    from ..cosim.fmpy_slave import FMPySlave

    slave = FMPySlave(path, "wind")
    v = slave.variables
    n_points = sum(1 for n in v if n.startswith("wind_vx["))
    vrs = [v[f"wind_v{a}[{i + 1}]"].vr for i in range(n_points) for a in "xyz"]
    try:
        slave.instantiate()
        slave.setup_experiment(0.0)
        for key, value in params.items():
            slave.set(v[key].type, [v[key].vr], [value])
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        out = np.empty((n_steps + 1, n_points * 3))
        out[0] = slave.get_real(vrs)
        for k in tqdm(range(n_steps), desc="WindField.fmu", unit="step", disable=not progress,
                      mininterval=0.5):
            slave.do_step(k * dt, dt)
            out[k + 1] = slave.get_real(vrs)
        slave.terminate()
    finally:
        slave.free()
    return out.reshape(n_steps + 1, n_points, 3)


def wind_check(out_dir: Path, fmu_path: Path, segments: int = 32, seed: int = 1,
               progress: bool = True, params: Optional[dict] = None,
               build: Optional[dict] = None) -> dict:
    """Run the check and write plots and a JSON summary into ``out_dir``; returns the summary.

    ``params``: WindParams values (default: the defaults with ``seed``); a value the model
    refuses raises :class:`~ocsim.line.model_call.ModelInputError` before the FMU runs.
    ``build``: the FMU's build counts (default: the default build, 102 points).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    params = dict(params or {"seed": seed})
    targets = _targets(params, build)
    tp = targets["params"]
    dt = tp["sample_interval"]
    points = np.asarray(targets["points"])
    out_dir.mkdir(parents=True, exist_ok=True)
    if tp["method"] == "spectral":   # only seeds give independent spectral segments
        runs = [run_fmu(fmu_path, {**tp, "seed": tp["seed"] + k}, NPERSEG, dt, progress)
                for k in range(segments)]
        v = np.concatenate([runs[0]] + [r[1:] for r in runs[1:]])
    else:
        v = run_fmu(fmu_path, tp, segments * NPERSEG, dt, progress)
    if v.shape[1] != points.shape[0]:
        raise ValueError(f"wind-check needs the build it was given ({points.shape[0]} points), "
                         f"the FMU has {v.shape[1]}: rebuild with `ocsim build`")
    fluct = (v[1:] - np.asarray(targets["mean_velocity"])[None]) @ np.asarray(targets["axes"])
    mid = targets["point"]                     # contact wire, mid-line point (x = 250 m)

    summary = {"fmu": str(fmu_path), "method": tp["method"], "sample_target": tp["sample_target"],
               "model": targets["model_label"], "segments": segments,
               "segment_length_s": NPERSEG * dt, "point": mid + 1,
               "segments_from": (f"seeds {tp['seed']}..{tp['seed'] + segments - 1}, one each"
                                 if tp["method"] == "spectral" else f"one run, seed {tp['seed']}")}
    summary["components"] = _spectra_figure(out_dir / "spectra.png", fluct, targets, plt)
    summary["coherence"] = _coherence_figure(out_dir / "coherence.png", fluct, targets, plt)
    _timeseries_figure(out_dir / "timeseries.png", v, targets, plt)
    (out_dir / "wind_check.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return summary


def _spectra_figure(path, fluct, targets, plt) -> dict:
    """Auto-spectra at the mid point against target and AR model; per-component summary."""
    tp, dt, mid = targets["params"], targets["params"]["sample_interval"], targets["point"]
    segments = fluct.shape[0] // NPERSEG
    components = {}
    edges = np.geomspace(BAND[0], BAND[1], 13)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=False)
    for c, ax in enumerate(axes):
        f, auto, _ = segment_statistics(fluct[:, mid, c][:, None], dt, NPERSEG)
        if not np.array_equal(f, targets["f"]):
            raise ValueError("the model's target frequencies differ from the segment spectra's "
                             "(rule: both from scipy.signal.welch with the same nperseg and dt)")
        P = auto[:, :, 0]
        mean, se = P.mean(0), P.std(0, ddof=1) / np.sqrt(segments)
        sel = f > 0
        target = np.asarray(targets["target_psd"][c])
        model = np.asarray(targets["model_psd"][c])
        continuous = np.asarray(targets["continuous_psd"][c])
        ax.fill_between(f[sel], np.maximum(mean - 2 * se, 1e-6)[sel], (mean + 2 * se)[sel],
                        color="C0", alpha=0.25, label="simulated ±2 SE")
        ax.loglog(f[sel], mean[sel], color="C0", lw=1, label=f"simulated, {segments} segments")
        ax.loglog(f[sel], target, "k--", lw=1.5,
                  label=f"target of the samples (seed Table 2, {tp['sample_target']})")
        ax.loglog(f[sel], continuous, color="0.5", lw=1, label="continuous target")
        if tp["method"] != "spectral":
            ax.loglog(f[sel], model, color="C3", lw=1, label=targets["model_label"])
        ax.axvspan(*BAND, color="0.92", zorder=-1)
        ax.set_xlim(f[1], 0.5 / dt)
        ax.set_xlabel("frequency n [Hz]")
        ax.set_ylabel("one-sided PSD [(m/s)²/Hz]")
        ax.set_title(f"{COMPONENT_LABELS[c]}, point {mid + 1}")
        ax.grid(True, which="both", alpha=0.3)
        fc, sim_b = band_means(f, P, edges)
        _, tgt_b = band_means(f[sel], target, edges)
        z = (sim_b.mean(0) - tgt_b) / (sim_b.std(0, ddof=1) / np.sqrt(segments))
        components[COMPONENT_LABELS[c]] = {
            "band_centres_hz": np.round(fc, 4).tolist(),
            "simulated_over_target": np.round(sim_b.mean(0) / tgt_b, 4).tolist(),
            "z_scores": np.round(z, 2).tolist(),
            "bands_within_4_se": int(np.sum(np.abs(z) < 4)),
            "variance_simulated": float(fluct[:, mid, c].var()),
            "variance_target": targets["variance_target"][c],
        }
    axes[0].legend(fontsize=8, loc="lower left")
    _finish(fig, path, plt, f"WindField.fmu: auto-spectra at the contact wire, U = {tp['mean_speed']} m/s, "
                 f"γ = {tp['deflection_angle']}°, α0 = {tp['attack_angle']}° "
                 f"(grey: 0.02–2 Hz band checked)")
    return components


def _coherence_figure(path, fluct, targets, plt) -> dict:
    """Co-coherence at 10 m and 50 m along the contact wire against Davenport and the AR model."""
    tp, dt, mid = targets["params"], targets["params"]["sample_interval"], targets["point"]
    points, mean_speed = np.asarray(targets["points"]), np.asarray(targets["mean_speed"])
    segments = fluct.shape[0] // NPERSEG
    coherence: dict = {}
    # coherence at 10 m and 50 m along the contact wire, starting at the mid point;
    # cross- and auto-spectra averaged over segments and over 4-bin frequency bands
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for c, ax in enumerate(axes):
        for j, sep, color in ((mid + 1, 10.0, "C0"), (mid + 5, 50.0, "C1")):
            f, auto, cross = segment_statistics(fluct[:, :, c], dt, NPERSEG, pairs=[(mid, j)])
            nb = (len(f) - 1) // 4
            idx = 1 + np.arange(nb * 4).reshape(nb, 4)
            fb = f[idx].mean(1)
            cr = cross[(mid, j)].real[:, idx].mean(2)          # (K, nb)
            ai, aj = auto[:, idx, mid].mean(2), auto[:, idx, j].mean(2)

            def est(sel):
                return cr[sel].mean(0) / np.sqrt(ai[sel].mean(0) * aj[sel].mean(0))
            coh = est(np.ones(segments, bool))
            loo = np.stack([est(np.arange(segments) != k) for k in range(segments)])
            se = np.sqrt((segments - 1) / segments * ((loo - loo.mean(0))**2).sum(0))
            d = points[mid] - points[j]
            D = np.sqrt((tp["coherence_cx"] * d[0])**2 + (tp["coherence_cy"] * d[1])**2 +
                        (tp["coherence_cz"] * d[2])**2)
            Ubar = 0.5 * (mean_speed[mid] + mean_speed[j])
            target = np.exp(-fb * D / Ubar)
            model = np.asarray(targets["model_coherence"][c][PARTNERS.index(j - mid)])
            keep = fb <= 1.0
            ax.fill_between(fb[keep], (coh - 2 * se)[keep], (coh + 2 * se)[keep], color=color,
                            alpha=0.2)
            ax.semilogx(fb[keep], coh[keep], color=color, lw=1,
                        label=f"simulated ±2 SE, Δx = {sep:.0f} m")
            ax.semilogx(fb[keep], target[keep], color=color, ls="--", lw=1.5,
                        label=f"Davenport target, Δx = {sep:.0f} m")
            ax.semilogx(fb[keep], model[keep], color=color, ls=":", lw=1.5,
                        label=f"{targets['model_label']}, band-averaged, Δx = {sep:.0f} m")
            band = (fb >= BAND[0]) & (fb <= BAND[1]) & (target > 0.05)
            coherence.setdefault(COMPONENT_LABELS[c], {})[f"{sep:.0f} m"] = {
                "max_abs_simulated_minus_davenport": float(np.max(np.abs(coh[band] - target[band]))),
                "max_abs_model_minus_davenport": float(np.max(np.abs(model[band] - target[band]))),
                "max_abs_z_simulated_vs_model": float(np.max(np.abs((coh[band] - model[band]) /
                                                                    se[band]))),
            }
        ax.set_xlabel("frequency n [Hz]")
        ax.set_ylabel("co-coherence [-]")
        ax.set_title(COMPONENT_LABELS[c])
        ax.set_ylim(-0.2, 1.05)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    _finish(fig, path, plt, "WindField.fmu: spatial coherence along the contact wire versus Davenport "
                 f"(Cx = {tp['coherence_cx']}, Cy = {tp['coherence_cy']}, "
                 f"Cz = {tp['coherence_cz']})")
    return coherence


def _timeseries_figure(path, v, targets, plt) -> None:
    """Seed Fig. 3: total wind velocity at the 5th and 59th points."""
    dt, W = targets["params"]["sample_interval"], targets["points_per_wire"]
    points = np.asarray(targets["points"])
    n = v.shape[0] - 1
    # seed Fig. 3: velocities at the 5th and 59th points
    t = dt * np.arange(1, n + 1)
    show = t <= 200.0
    fig, axes = plt.subplots(3, 1, figsize=(12, 7), sharex=True)
    for a, ax in enumerate(axes):
        # (a smaller build than the seed's: its 5th point and its last messenger point)
        for point, color in ((min(5, W), "C0"), (min(59, len(points)), "C1")):
            ax.plot(t[show], v[1:][show, point - 1, a], color=color, lw=0.8,
                    label=f"point {point} ({'contact wire' if point <= W else 'messenger'}, "
                          f"x = {points[point - 1, 0]:.0f} m)")
        ax.set_ylabel(f"wind v{'xyz'[a]} [m/s]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    _finish(fig, path, plt, "WindField.fmu: total wind velocity in the global frame (seed Fig. 3)")


def _finish(fig, path, plt, title: str) -> None:
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
