"""Modal analysis of a discrete structure at its static equilibrium: the bands of first modes
(seed Tables 3–5 list one "first-order natural frequency" per direction) and what each mode
does at a monitored point.

Definitions (the catenary README §5 gives the measured consequences):

- **energy shares** of a mode φ (M-normalised, φᵀMφ = 1): the mass-weighted squared shape
  m_d φ_d² of its DOFs, summed by direction (X, Y, Z) and by wire (contact wire, messenger);
  every share is a fraction of the mode's kinetic energy at its peak velocity.
- **direction** of a mode: the direction that carries more than half of its energy (a mode
  without such a direction has none).
- **participation at a point** in direction c (a unit vector b of nodal weights, here the
  linear interpolation of the contact wire's c-DOF at the mid-span): the share of the static
  displacement bᵀK⁻¹b under a unit force b that mode j carries, (φ_jᵀb)²/ω_j² / bᵀK⁻¹b, so the
  shares of all modes sum to 1 (modal expansion of the flexibility K⁻¹ = Σ φφᵀ/ω²). A mode
  that does not move the point has 0; the mode with the largest share is the one whose peak
  dominates the spectrum of that point's response to a load there, which is how the seed
  reads its Tables 3–5 off the mid-span spectra (seed §4.1, §5.1, §5.3).
- **family** (a band of first modes): the modes of one direction, in ascending frequency, from
  the lowest one up to the first relative gap between neighbours larger than
  :data:`FAMILY_GAP`; a lateral family is taken per dominant wire (contact wire or messenger:
  the wire with more than half of the lateral energy), a vertical one for both wires together
  (the droppers couple them vertically). On an S-span line with one half-wave per span the
  first family holds S modes (one per phase pattern of the spans).
- **crossing**: two lateral families (contact wire, messenger) whose bands overlap or lie
  closer than :data:`FAMILY_GAP`, or a family that holds a mode whose dominant wire carries
  less than :data:`MIXED_SHARE` of the lateral energy: there the ">50 % in the contact wire"
  rule is a coin flip and the participation at the mid-span decides which mode is "first".

Eigenpairs from scipy (``scipy.sparse.linalg.eigsh``, shift-invert about 0,
:func:`.integrator.free_modes`); the flexibility from a sparse LU solve (``splu``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .integrator import free_modes

#: [1] relative gap f_{k+1}/f_k − 1 that ends a family. Choice: the spacing inside the first
#: families is at most 3.3 % on the seed set and its Table 4/5 variants (vertical 1.402 → 1.442
#: Hz at r_t = 1), the gaps after them 14 % (lateral messenger → contact wire) and 60 %
#: (vertical first → second family); 8 % lies between
FAMILY_GAP = 0.08
#: [1] the dominant wire's share of a lateral mode's lateral energy below which the mode is
#: "mixed". Choice: away from a crossing the dominant wire carries 0.90–0.91 on the seed set
MIXED_SHARE = 0.75
#: direction names by component
DIRECTIONS = ("longitudinal", "lateral", "vertical")


@dataclass(frozen=True)
class Modes:
    """Eigenpairs of a structure with their energy shares and mid-span participations.

    freq (n,) [Hz] ascending; shares (n, 3) [1] X, Y, Z; wire_share (n, 2, 3) [1]: energy of
    wire w (0 contact wire, 1 messenger) in component c over the mode's energy in c;
    participation (n, 3) [1]: the share of the point's static flexibility in X, Y, Z.
    """

    freq: np.ndarray
    shares: np.ndarray
    wire_share: np.ndarray
    participation: np.ndarray

    def direction(self) -> np.ndarray:
        """Component (0, 1, 2) carrying more than half of each mode's energy, −1 if none."""
        best = np.argmax(self.shares, axis=1)
        return np.where(self.shares[np.arange(best.size), best] > 0.5, best, -1)


def modes_at_point(k: sp.spmatrix, mass: np.ndarray, free: np.ndarray, wire_of_dof: np.ndarray,
                   point: dict, n_modes: int) -> Modes:
    """Modes of K φ = ω² M φ on the free DOFs with their shares and the participations.

    k : [N/m] stiffness on all DOFs (n_dof, n_dof); mass : [kg] lumped mass per DOF (n_dof,);
    free : boolean (n_dof,); wire_of_dof : wire index 0/1 per DOF (n_dof,); point : component
    (0, 1, 2) → (dof indices, weights) of the monitored point's displacement in it.
    """
    n_dof = mass.size
    idx = np.nonzero(free)[0]
    kf = sp.csr_matrix(k)[idx][:, idx]
    freq, shapes = free_modes(kf, sp.diags(mass[idx]), idx, n_dof, n_modes)
    e = mass[:, None] * shapes ** 2                       # (n_dof, n)
    comp = np.arange(n_dof) % 3
    by = np.zeros((2, 3, freq.size))
    for w in range(2):
        for c in range(3):
            by[w, c] = e[(wire_of_dof == w) & (comp == c)].sum(axis=0)
    per_comp = by.sum(axis=0)                              # (3, n)
    shares = (per_comp / per_comp.sum(axis=0)).T
    wire_share = np.transpose(by / np.maximum(per_comp, 1e-300)[None], (2, 0, 1))
    lu = spla.splu(kf.tocsc())
    where = np.full(n_dof, -1)
    where[idx] = np.arange(idx.size)
    omega2 = (2.0 * np.pi * freq) ** 2
    part = np.zeros((freq.size, 3))
    for c, (dofs, weights) in point.items():
        b = np.zeros(n_dof)
        np.add.at(b, dofs, weights)
        b[~free] = 0.0
        flex = float(b[idx] @ lu.solve(b[idx]))
        if flex > 0.0:
            part[:, c] = (shapes.T @ b) ** 2 / omega2 / flex
    return Modes(freq, shares, wire_share, part)


def families(modes: Modes) -> dict:
    """The first family of each direction: ``{"vertical", "lateral_contact",
    "lateral_messenger"}`` → list of mode indices (ascending frequency), empty if the direction
    has no mode among those computed. A family that reaches the last computed mode may be cut
    short (:func:`family_summary` says so)."""
    d = modes.direction()
    lat_cw = modes.wire_share[:, 0, 1] > 0.5
    groups = {"vertical": np.nonzero(d == 2)[0],
              "lateral_contact": np.nonzero((d == 1) & lat_cw)[0],
              "lateral_messenger": np.nonzero((d == 1) & ~lat_cw)[0]}
    out = {}
    for name, idx in groups.items():
        band = list(idx[:1])
        for a, b in zip(idx[:-1], idx[1:]):
            if modes.freq[b] > modes.freq[a] * (1.0 + FAMILY_GAP):
                break
            band.append(b)
        out[name] = [int(i) for i in band]
    return out


def _mode_row(modes: Modes, j: int) -> dict:
    c = int(modes.direction()[j])
    ws = modes.wire_share[j, :, c] if c >= 0 else (np.nan, np.nan)
    return {"frequency": float(modes.freq[j]), "direction": DIRECTIONS[c] if c >= 0 else "mixed",
            "direction_share": float(modes.shares[j, c]) if c >= 0 else float("nan"),
            "contact_share": float(ws[0]), "messenger_share": float(ws[1]),
            "participation_lateral": float(modes.participation[j, 1]),
            "participation_vertical": float(modes.participation[j, 2])}


def family_summary(modes: Modes) -> dict:
    """Per direction: the family's band and modes, the largest-participation mode, the
    crossing flag.

    Returns ``{"families": {name: {"lowest", "highest" [Hz], "count", "complete",
    "participation_lateral", "participation_vertical" (the family's sum: independent of the
    basis chosen inside a cluster of equal frequencies), "modes": [mode rows]}}, "lateral": row, "vertical": row (in the family of the direction with the
    largest participation at the point in Y / Z, its mode of largest participation: a cluster
    of equal frequencies mixes its modes arbitrarily, the family's sum does not),
    "lateral_family", "vertical_family": its name, "crossing": bool, "crossing_reason": str}``. A mode
    row: frequency [Hz], direction, direction_share, contact_share and messenger_share (of the
    direction's energy), participation_lateral / participation_vertical at the point.
    """
    fam = families(modes)
    n = modes.freq.size
    out = {}
    for name, idx in fam.items():
        out[name] = {
            "lowest": float(modes.freq[idx[0]]) if idx else float("nan"),
            "highest": float(modes.freq[idx[-1]]) if idx else float("nan"),
            "count": len(idx), "complete": bool(idx) and idx[-1] < n - 1,
            "participation_lateral": float(modes.participation[idx, 1].sum()),
            "participation_vertical": float(modes.participation[idx, 2].sum()),
            "modes": [_mode_row(modes, j) for j in idx]}
    reasons = []
    cw, mw = out["lateral_contact"], out["lateral_messenger"]
    if cw["count"] and mw["count"]:
        lo, hi = sorted((cw, mw), key=lambda f: f["lowest"])
        if hi["lowest"] <= lo["highest"] * (1.0 + FAMILY_GAP):
            reasons.append(f"the lateral bands {lo['lowest']:.3f}-{lo['highest']:.3f} Hz and "
                           f"{hi['lowest']:.3f}-{hi['highest']:.3f} Hz overlap or lie within "
                           f"{FAMILY_GAP:.0%}")
    for name in ("lateral_contact", "lateral_messenger"):
        mixed = [m for m in out[name]["modes"]
                 if max(m["contact_share"], m["messenger_share"]) < MIXED_SHARE]
        if mixed:
            reasons.append(f"{len(mixed)} mode(s) of {name} with a dominant wire below "
                           f"{MIXED_SHARE:.0%} of the lateral energy")
    picked = {}
    for key, c, names in (("lateral", 1, ("lateral_contact", "lateral_messenger")),
                          ("vertical", 2, ("vertical",))):
        names = [m for m in names if fam[m]]
        if not names:
            picked[key], picked[key + "_family"] = None, None
            continue
        best = max(names, key=lambda m: out[m]["participation_" + key])
        j = max(fam[best], key=lambda i: modes.participation[i, c])
        picked[key], picked[key + "_family"] = _mode_row(modes, j), best
    return {"families": out, **picked, "crossing": bool(reasons),
            "crossing_reason": "; ".join(reasons)}
