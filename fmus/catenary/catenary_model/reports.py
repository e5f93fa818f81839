"""Pure functions behind the CLI commands ``ocsim statics`` and ``ocsim modes``.

``ocsim modes`` (:func:`modes_table`, definitions in :mod:`.modal`): per direction the band of
first modes (lowest, highest, count), each mode's energy share per wire and its participation
at the evaluated mid-span, the mode of largest mid-span participation (what the seed's Tables
3–5 list: the peak of the mid-span spectrum) and a flag where two lateral families cross.

:func:`first_frequencies` (the former definition, kept for comparison): modal classification (seed Tables 3–5 give a "first-order lateral" and "vertical" frequency of
the contact line): each mode is split by the kinetic-energy share of its DOFs (mass-weighted
squared mode shape). A mode is *vertical* when Z carries more than half of it, *lateral* when Y
does; the *contact-wire lateral* frequency is the lowest lateral mode in which the contact wire
carries more than half of the lateral share (the seed studies the contact line's motion), and
the *messenger lateral* frequency the lowest lateral mode dominated by the messenger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .catenary import CatenaryModel
from .elements import shape_weights
from .formfinding import design_height
from .modal import family_summary, modes_at_point
from .parameters import CatenaryBuild, CatenaryParams, build_for, get_parameter_set

#: seed Table 3 [P]: (lateral, vertical) first natural frequency in Hz
SEED_TABLE_3 = (1.67, 1.32)
#: seed Table 4 [P]: contact wire tension ratio → (lateral, vertical) Hz
SEED_TABLE_4 = {0.8: (1.39, 1.27), 0.9: (1.48, 1.29), 1.0: (1.67, 1.32), 1.1: (1.69, 1.39),
                1.2: (1.82, 1.43)}
#: seed Table 5 [P]: span length (m) → (lateral, vertical) Hz
SEED_TABLE_5 = {40.0: (2.08, 1.56), 45.0: (1.89, 1.41), 50.0: (1.67, 1.32), 55.0: (1.54, 1.23),
                60.0: (1.33, 1.12)}


@dataclass(frozen=True)
class FirstFrequencies:
    """[Hz] first natural frequencies by direction."""

    lateral: float            # contact-wire dominated lateral mode
    vertical: float
    lateral_messenger: float  # messenger dominated lateral mode
    longitudinal: float


def classify_modes(model: CatenaryModel, freqs: np.ndarray, shapes: np.ndarray):
    """Per mode: (X, Y, Z) energy shares (n, 3) and the contact-wire share of the Y part (n,)."""
    e = model.structure.mass[:, None] * shapes ** 2            # (n_dof, n)
    e = e.reshape(-1, 2, 3, e.shape[1])                        # node pair, wire, comp, mode
    comp = e.sum(axis=(0, 1))                                  # (3, n)
    tot = comp.sum(axis=0)
    shares = (comp / tot).T
    y_cw = e[:, 0, 1, :].sum(axis=0) / np.maximum(comp[1], 1e-300)
    return shares, y_cw


def first_frequencies(model: CatenaryModel, n_modes: int = 60) -> FirstFrequencies:
    """First lateral (contact wire / messenger), vertical and longitudinal frequencies [Hz].

    Modes from ``scipy.sparse.linalg.eigsh`` in shift-invert mode about 0 on the tangent
    stiffness at the static equilibrium and the lumped mass matrix.
    """
    freqs, shapes = model.dynamics.modes(n_modes)
    shares, y_cw = classify_modes(model, freqs, shapes)

    def first(mask):
        idx = np.nonzero(mask)[0]
        return float(freqs[idx[0]]) if idx.size else float("nan")

    lateral = shares[:, 1] > 0.5
    return FirstFrequencies(
        lateral=first(lateral & (y_cw > 0.5)), vertical=first(shares[:, 2] > 0.5),
        lateral_messenger=first(lateral & (y_cw <= 0.5)), longitudinal=first(shares[:, 0] > 0.5))


def modes_report(model: CatenaryModel, n_modes: int = 80, midspan_span: int = 5) -> dict:
    """:func:`.modal.family_summary` of ``model`` at its static equilibrium without wind
    (the form-found configuration; tangent stiffness of the reference finite elements and the
    lumped mass), the participation taken at the contact wire's mid-span of span
    ``midspan_span`` (1-based, clipped to the line; the seed evaluates span 5, §4.1), in Y and
    Z. Adds ``midspan_x`` [m] and ``n_modes`` (computed)."""
    s = model.structure
    span = min(max(int(midspan_span), 1), model.build.spans)
    x_mid = (span - 0.5) * model.params.span_length
    i, xi = shape_weights(model.formfound.mesh.x, np.array([x_mid]))
    nodes = np.array([2 * i[0], 2 * (i[0] + 1)])             # contact wire nodes 2i
    w = np.array([1.0 - xi[0], xi[0]])
    point = {c: (3 * nodes + c, w) for c in (1, 2)}
    wire = (np.arange(s.n_dof) // 3) % 2                      # interleaved: messenger odd
    modes = modes_at_point(s.tangent(s.x0), s.mass, s.free, wire, point, n_modes)
    out = family_summary(modes)
    out["midspan_x"] = x_mid
    out["n_modes"] = int(modes.freq.size)
    return out


def modes_table(params: CatenaryParams | None = None, build: CatenaryBuild | None = None,
                n_modes: int = 80, midspan_span: int = 5) -> list[dict]:
    """Rows of seed Tables 3–5, ours beside the seed's.

    Table 4 scales the contact wire tension by r_t; Table 5 changes the span length with the
    5 droppers kept at the seed's pattern (first at L/10, interval L/5) [U: the seed does not say
    how the droppers move with the span]. Everything else is ``params`` (default seed Table 1).
    Each row: table, case; lateral, vertical [Hz]: the modes of largest participation at the
    contact wire's mid-span of span ``midspan_span`` in Y and Z (:func:`modes_report`, what
    the seed's tables list); seed_lateral, seed_vertical [Hz]; lateral_diff, vertical_diff
    (ours/seed − 1); ``report``: the whole :func:`modes_report` (bands, modes, crossing);
    lowest_lateral, lowest_vertical, lateral_messenger [Hz]: the former definition
    (:func:`first_frequencies`: the lowest mode with > 50 % of its energy in the direction, the
    contact wire's resp. the messenger's lateral one).
    """
    base = params if params is not None else CatenaryParams()
    cases = [("3", "seed", base)]
    for rt in SEED_TABLE_4:
        cases.append(("4", f"r_t={rt:g}", base.with_values(contact_tension=base.contact_tension * rt)))
    for span in SEED_TABLE_5:
        n_d = len(base.dropper_x)
        xs = tuple(span / (2 * n_d) + k * span / n_d for k in range(n_d))
        cases.append(("5", f"span={span:g} m", base.with_values(span_length=span, dropper_x=xs)))
    rows = []
    for table, case, p in cases:
        b = build if build is not None else build_for(p)
        model = CatenaryModel(p, b)
        ff = first_frequencies(model, n_modes)
        rep = modes_report(model, n_modes, midspan_span)
        if table == "3":
            seed = SEED_TABLE_3
        elif table == "4":
            seed = SEED_TABLE_4[float(case.split("=")[1])]
        else:
            seed = SEED_TABLE_5[p.span_length]
        lat, vert = rep["lateral"]["frequency"], rep["vertical"]["frequency"]
        rows.append({
            "table": table, "case": case, "lateral": lat, "vertical": vert,
            "seed_lateral": seed[0], "seed_vertical": seed[1],
            "lateral_diff": lat / seed[0] - 1.0, "vertical_diff": vert / seed[1] - 1.0,
            "lowest_lateral": ff.lateral, "lowest_vertical": ff.vertical,
            "lateral_messenger": ff.lateral_messenger, "report": rep})
    return rows


def statics_report(param_set_name: str = "seed-2018", build: CatenaryBuild | None = None) -> dict:
    """Static configuration of a named parameter set.

    Returns a dict with ``param_set``, ``dropper_x`` [m] (global X, S·D), ``dropper_length`` [m]
    (unstressed, what is cut), ``dropper_installed_length`` [m], ``dropper_force`` [N],
    ``contact_height`` [m] (static contact wire height at each dropper), ``design_height`` [m],
    ``height_error`` [m] and ``support_height`` [m] (contact wire at the S+1 supports).
    """
    p = get_parameter_set(param_set_name)
    b = build if build is not None else build_for(p)
    model = CatenaryModel(p, b)
    u = model.static_solution()
    ff = model.formfound
    dn = ff.mesh.dropper_node
    z = (model.structure.x0 + u)[3 * (2 * dn) + 2]
    zd = design_height(p, ff.mesh.dropper_span_x)
    x = model.structure.x0 + u
    return {
        "param_set": param_set_name, "dropper_x": ff.mesh.x[dn].copy(),
        "dropper_length": ff.dropper_length.copy(),
        "dropper_installed_length": ff.dropper_installed_length.copy(),
        "dropper_force": ff.dropper_force.copy(), "contact_height": z, "design_height": zd,
        "height_error": z - zd,
        "support_height": x[3 * (2 * ff.mesh.support_node) + 2].copy(),
    }


def statics_reports(names: list[str] | None = None) -> list[dict]:
    """:func:`statics_report` of each named parameter set (default: all of them), each with
    the set's ``span_length`` [m] added (``ocsim statics`` lists one central span)."""
    from .parameters import PARAMETER_SETS

    out = []
    for name in names or list(PARAMETER_SETS):
        report = statics_report(name)
        report["span_length"] = get_parameter_set(name).span_length
        out.append(report)
    return out
