"""Draw frf_head.png: head frequency response 0.1–20 Hz of the multibody frame (three working
heights) against the 3-mass dsa380 model. Run: python fmus/pantograph/frf_figure.py"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ocsim_pantograph import (DSA_FRAME, PantographParams, apparent_mass,  # noqa: E402
                              contact_force_response, frame_kinematics, head_receptance,
                              resolve)


def main() -> None:
    f = np.geomspace(0.1, 20.0, 600)
    lumped = resolve(PantographParams(model="dsa380"))
    mb = resolve(PantographParams(model="dsa380-multibody"))
    k_c = lumped.contact_stiffness
    cases = [("3-mass dsa380", lumped, None, dict(color="k", lw=2.5, alpha=0.45))]
    for deg, style in ((8.0, dict(color="tab:blue", ls="--")),
                       (math.degrees(DSA_FRAME.design_angle), dict(color="tab:red", ls=":", lw=2)),
                       (40.0, dict(color="tab:green", ls="-."))):
        z = frame_kinematics(math.radians(deg))["C"][1]
        cases.append((f"multibody θ = {deg:.0f}° (apex {z:.2f} m)", mb, math.radians(deg), style))
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for label, model, angle, style in cases:
        h = head_receptance(model, f, angle)
        axes[0, 0].loglog(f, np.abs(1 / h), label=label, **style)
        axes[0, 1].semilogx(f, np.degrees(np.angle(h)), label=label, **style)
        axes[1, 0].semilogx(f, apparent_mass(model, f, angle).real, label=label, **style)
        axes[1, 1].loglog(f, np.abs(contact_force_response(model, f, k_c, 0.0, angle)),
                          label=label, **style)
    axes[0, 0].set_ylabel("|dynamic stiffness F/z| at head [N/m]")
    axes[0, 1].set_ylabel("phase of receptance z/F [deg]")
    axes[1, 0].set_ylabel("apparent mass Re(F/a) at head [kg]")
    axes[1, 0].set_ylim(-10, 45)
    axes[1, 1].set_ylabel("|contact force / wire displacement| [N/m]\n(in contact, k_c = 50 kN/m)")
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    for ax in axes.flat:
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Head frequency response: DSA-type multibody frame vs 3-mass dsa380 "
                 "(linearised at the static equilibrium)")
    fig.tight_layout()
    out = Path(__file__).with_name("frf_head.png")
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
