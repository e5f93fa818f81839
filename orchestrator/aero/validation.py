"""Validation cases of the CFD, each a preset case, its literature values and its figure
(``ocsim aero --validation NAME``; the tests run the same presets).

- ``cylinder-re100`` — the circular cylinder at Re = 100, laminar: time-mean C_D and the
  Strouhal number against the literature, C_D 1.33–1.35 (Park, Kwon & Choi 1998, KSME Int. J.
  12: 1.33; Henderson 1995, Phys. Fluids 7: 1.35) and St 0.164–0.166 (Williamson 1996, Annu.
  Rev. Fluid Mech. 28: the fit St = −3.3265/Re + 0.1816 + 1.6e-4 Re gives 0.164 at Re = 100).
  ≈ 8.8 k cells, 120 D/U, ≈ 3 core-min; the shedding is started by a short wall rotation
  (0.5 U until 5 D/U) instead of waiting for round-off to break the symmetry.
- ``cylinder-re100-ci`` — the same on a coarser wake (≈ 4.4 k cells, about a core-minute: the
  CI test); it lands just below the literature (C_D 1.325, St 0.161: the journal).
- ``cylinder-re1e4`` — the circular cylinder at Re = 1e4, k-ω SST URANS at 1 % inflow
  turbulence on the contact wire's medium mesh, against the subcritical measurements C_D ≈
  1.0–1.2 and St ≈ 0.19–0.21 (Norberg 2003, J. Fluids Struct. 17; Achenbach 1968, J. Fluid
  Mech. 34): 2D URANS is known to over-predict C_D there (the feasibility run: ≈ 1.65, still
  drifting); the preset states the gap, it is not a pass/fail test. Run on 23 020 cells:
  C_D 1.456, St 0.242 (+21…+46 % and +15…+27 % above the measured ranges;
  orchestrator/README.md §8).
- ``signs`` — a 3:1 ellipse at α = +10° in a wind blowing upward (Re = 100, laminar; a small
  domain, 12 D each way but 16 D downstream: only the signs are asserted): lift
  positive (the section meets the wind nose-up) and, about the wire axis t = y' × z, a negative
  moment (nose-up, the centre of pressure ahead of mid-chord: the Munk moment of an ellipse),
  the signs the catenary's eq. 15 and the table convention (:mod:`.table`) expect.
"""
from __future__ import annotations

from pathlib import Path

from .case import CaseSpec, run_case
from .coeffs import read_force_coeffs
from .foam import FlowSpec
from .mesh import MeshSpec
from .profiles import make_profile

__all__ = ["VALIDATIONS", "validation_spec", "run_validation", "plot_history"]

#: name -> (literature ranges, description)
VALIDATIONS = {
    "cylinder-re100": ({"cd": (1.33, 1.35), "strouhal": (0.164, 0.166)},
                       "circular cylinder, Re = 100, laminar"),
    "cylinder-re100-ci": ({"cd": (1.33, 1.35), "strouhal": (0.164, 0.166)},
                          "circular cylinder, Re = 100, laminar, CI mesh"),
    "signs": ({}, "3:1 ellipse at +10 deg, Re = 100, laminar"),
    "cylinder-re1e4": ({"cd": (1.0, 1.2), "strouhal": (0.19, 0.21)},
                       "circular cylinder, Re = 1e4, k-omega SST, 1 % inflow turbulence"),
}


def validation_spec(name: str) -> CaseSpec:
    """The preset case of validation ``name``."""
    if name in ("cylinder-re100", "cylinder-re100-ci"):
        mesh = MeshSpec(wall_size=0.05, first_layer=0.015, bl_thickness=0.075, wake_size=0.12,
                        far_size=2.0, wake_length=10.0) if name == "cylinder-re100" else \
            MeshSpec(wall_size=0.06, first_layer=0.02, bl_thickness=0.1, wake_size=0.25,
                     far_size=2.0, wake_length=10.0)
        flow = FlowSpec(reynolds=100.0, turbulence="laminar", end_time=120.0, max_dt=0.1,
                        write_interval=10.0, spin=0.5, spin_time=5.0)
        return CaseSpec(make_profile("cylinder"), mesh, flow, 0.0, None, discard=40.0)
    if name == "cylinder-re1e4":
        flow = FlowSpec(reynolds=1e4, turbulence="kOmegaSST", intensity=0.01, end_time=100.0)
        return CaseSpec(make_profile("cylinder"), MeshSpec(), flow, 0.0, None, discard=40.0)
    if name == "signs":
        mesh = MeshSpec(wall_size=0.04, first_layer=0.008, bl_thickness=0.024, wake_size=0.2,
                        far_size=2.0, wake_length=8.0, upstream=12.0, downstream=16.0,
                        half_height=12.0)
        flow = FlowSpec(reynolds=100.0, turbulence="laminar", end_time=50.0, max_dt=0.1,
                        write_interval=10.0)
        return CaseSpec(make_profile("ellipse3"), mesh, flow, 10.0, None, discard=25.0,
                        min_periods=4)
    raise ValueError(f"`--validation` = {name!r} must be one of {', '.join(VALIDATIONS)}")


def run_validation(name: str, out: Path, nice: int = 0) -> dict:
    """Run validation ``name`` in ``out/cases/<case id>`` (resumable), write its figure
    ``out/<name>.png``; the record, with ``"literature"`` and ``"within"`` (per quantity)."""
    import dataclasses

    spec = dataclasses.replace(validation_spec(name), nice=nice)
    case_dir = Path(out) / "cases" / spec.id
    rec = run_case(spec, case_dir)
    lit = VALIDATIONS[name][0]
    av = rec.get("average") or {}
    rec["literature"] = lit
    rec["within"] = {k: (av.get(k) is not None and lo <= av[k] <= hi) for k, (lo, hi) in lit.items()}
    if rec.get("status") in ("ok", "not settled"):
        plot_history(case_dir, Path(out) / f"{name}.png", rec, VALIDATIONS[name][1])
    return rec


def plot_history(case_dir: Path, path: Path, rec: dict, title: str) -> None:
    """C_D(t), C_L(t) (and C_M) with the averaging window, the mean and the literature band."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = read_force_coeffs(case_dir)
    av = rec.get("average") or {}
    lit = rec.get("literature", {})
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    late = h.time > 0.1 * h.time[-1] if h.time.size else h.time > 0   # not the impulsive start
    for ax, y, label in zip(axes, (h.cd, h.cl, h.cm), ("$C_D$", "$C_L$", "$C_M$")):
        ax.plot(h.time, y, lw=0.7)
        ax.set_ylabel(label)
        if av.get("window"):
            ax.axvspan(*av["window"], color="0.9", zorder=0)
        if late.any():
            lo, hi = float(y[late].min()), float(y[late].max())
            pad = 0.15 * max(hi - lo, 0.05 * max(abs(lo), abs(hi)), 1e-3)
            ax.set_ylim(lo - pad, hi + 3 * pad)
    if av.get("cd") is not None:
        how = (f"± {av['se_cd']:.1g} (St {av['strouhal']:.4g}, {av['periods']} periods)"
               if av.get("periods") else "(a steady flow: the second half of the window)")
        axes[0].axhline(av["cd"], color="C1", lw=1, label=f"mean {av['cd']:.4g} {how}")
        for ax, key in zip(axes[1:], ("cl", "cm")):
            ax.axhline(av[key], color="C1", lw=1, label=f"mean {av[key]:+.4g}")
            ax.legend(fontsize=8, loc="lower right")
    if "cd" in lit:
        axes[0].axhspan(*lit["cd"], color="C2", alpha=0.3,
                        label=f"literature {lit['cd'][0]:g}–{lit['cd'][1]:g} "
                              f"(St {lit['strouhal'][0]:g}–{lit['strouhal'][1]:g})")
    axes[0].legend(fontsize=8, loc="lower right")
    axes[2].set_xlabel("time [D/U]")
    cells = (rec.get("mesh_stats") or {}).get("cells")
    axes[0].set_title(f"{title}\n{cells} cells, {rec.get('cpu_time_s', 0):.0f} core-s; shaded: "
                      "averaging window", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
