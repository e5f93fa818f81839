"""Registry of pantograph presets (name → parameter set, with provenance).

Numbering everywhere in this package and in the FMU: index 1 is the head (collector strips, the
mass in contact with the wire), counting down to the frame; spring/damper i joins mass i to
mass i+1, and the last spring/damper joins the lowest mass (the frame) to the ground (the car
roof). A 2-mass preset therefore has mass[1] = head, mass[2] = frame, stiffness[2] = frame to
roof. The static force acts upward on the lowest mass (the frame), as in the DSA380 source.

Provenance tags follow docs/REFERENCE-DATA.md: [P] published, [D] derived, [U] commonly
quoted / unconfirmed, [C] chosen by this project (see fmus/pantograph/README.md).
"""

from __future__ import annotations

from dataclasses import dataclass

KMH = 1.0 / 3.6
"""[m/s] one km/h."""


@dataclass(frozen=True)
class Preset:
    """One named parameter set. Tuples are ordered head first (index 1 = head)."""

    name: str
    kind: str                      # "lumped" or "multibody"
    mass: tuple[float, ...]        # [kg]
    stiffness: tuple[float, ...]   # [N/m]
    damping: tuple[float, ...]     # [N·s/m]
    static_force: float            # [N] on the lowest mass (frame)
    aero_c0: float                 # [N]
    aero_c1: float                 # [N·s/m]
    aero_c2: float                 # [N·s²/m²]
    provenance: str

    @property
    def n_masses(self) -> int:
        return len(self.mass)


# DSA380, Wang et al. 2016 (IEEE Trans. Power Delivery) Table II [P]; aero law published in km/h,
# F = 0.00095 V² + 0.0017 V − 0.2 with V in km/h; V = 3.6·v with v in m/s gives
# c2 = 0.00095·3.6², c1 = 0.0017·3.6, c0 = −0.2 [D].
_DSA380 = dict(
    mass=(7.12, 6.0, 5.8),
    stiffness=(9430.0, 14100.0, 0.1),
    damping=(0.0, 0.0, 70.0),
    static_force=70.0,
    aero_c0=-0.2,
    aero_c1=0.0017 * 3.6,
    aero_c2=0.00095 * 3.6 ** 2,
)

PRESETS: dict[str, Preset] = {
    "en50318-2002": Preset(
        name="en50318-2002", kind="lumped",
        # REFERENCE-DATA §3 reference pantograph, 2-mass [U]: m1 head 7.2, m2 frame 15 kg;
        # k1 4200, k2 50 N/m; c1 10, c2 90 N·s/m.
        mass=(7.2, 15.0), stiffness=(4200.0, 50.0), damping=(10.0, 90.0),
        # [C] uplift chosen so the mean contact force is 120 N (REFERENCE-DATA §3: "≈ 120 N is
        # usual"); the aerodynamic part is included in it, so the aero coefficients are 0.
        static_force=120.0, aero_c0=0.0, aero_c1=0.0, aero_c2=0.0,
        provenance="masses/springs/dampers [U] REFERENCE-DATA §3; static force 120 N [C]",
    ),
    "dsa380": Preset(
        name="dsa380", kind="lumped", **_DSA380,
        provenance="Wang et al. 2016 Table II [P]; aero law converted km/h → m/s [D]",
    ),
    "benchmark-2015": Preset(
        name="benchmark-2015", kind="lumped",
        # REFERENCE-DATA §4 lists m = 6.0/9.0/7.5 kg, k = 160/15 500/7 000 N/m [U], numbered
        # from the frame up (k = 160 N/m is a frame-to-roof value, 7 000 N/m a head suspension);
        # reversed here to the head-first numbering [C].
        mass=(7.5, 9.0, 6.0), stiffness=(7000.0, 15500.0, 160.0),
        # [C] damping: 100 N·s/m on the frame only (as the benchmark is usually reproduced,
        # unconfirmed); static force = EN 50367 target mean force at the benchmark's 320 km/h,
        # 0.00097·320² + 70 = 169.3 N [D from P], aero part included in it.
        damping=(0.0, 0.0, 100.0),
        static_force=0.00097 * 320.0 ** 2 + 70.0, aero_c0=0.0, aero_c1=0.0, aero_c2=0.0,
        provenance="masses/springs [U] REFERENCE-DATA §4; damping and static force [C]",
    ),
    "dsa380-multibody": Preset(
        name="dsa380-multibody", kind="multibody", **_DSA380,
        # mass[3], stiffness[3], damping[3] are the frame's *equivalent* values at the head apex
        # at the design working height; the frame geometry is in multibody.py [C].
        provenance="head suspension and equivalent frame values as dsa380 [P]; frame geometry "
                   "and body masses [C] (multibody.DSA_FRAME)",
    ),
}
