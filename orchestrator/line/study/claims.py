"""The seed's claims of a study file (``[[claims]]``) and our verdict on each, from the study's
aggregates.

A claim names a figure of the study (``figure``, a plot file name without ``.png``, or its
start: ``midspan_boxplots`` for every ``midspan_boxplots*.png``), the seed's words
(``seed``), and, where the claim is a trend that the aggregates can test, the quantity of the
study table (``quantity``, a column such as ``b_g`` or ``pantograph1.std``) and the ``trend``:

- ``"increasing"`` / ``"decreasing"``: the mean over seeds rises (falls) at every step of the x
  axis of the plots;
- ``"flat"``: every mean within ``tolerance`` (relative) of the mean at the first x value;
- ``"minimum"`` / ``"maximum"``: the smallest (largest) mean is at x = ``at``.

``x_range = [low, high]`` restricts the x values tested (inclusive); ``note`` is shown beside
the verdict (e.g. why a known disagreement is expected). The trend is tested in every series
(one per value of the other axes); the verdict is "agrees" when it holds in all of them,
"disagrees" when it fails in one (named), "not checked" when there is nothing to test (no
quantity, fewer than two x values in range, the extremum's x value not run, the column
missing). The evidence names every mean, with its 95 % confidence half-width where there are
two seeds or more, and says whether every step is larger than the two half-widths combined
(√(h₁² + h₂²)): a trend within the confidence intervals is reported as such, not hidden.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping, Sequence

from ...cosim.variables import suggest

__all__ = ["Claim", "Verdict", "CLAIM_KEYS", "TRENDS", "parse_claims", "judge"]

#: keys of a ``[[claims]]`` table
CLAIM_KEYS = {"figure", "seed", "quantity", "trend", "at", "x_range", "tolerance", "note"}
TRENDS = ("increasing", "decreasing", "flat", "minimum", "maximum")


@dataclasses.dataclass(frozen=True)
class Claim:
    figure: str
    seed: str
    quantity: str | None = None
    trend: str | None = None
    at: float | None = None
    x_range: tuple[float, float] | None = None
    tolerance: float | None = None
    note: str = ""

    def matches(self, plot_stem: str) -> bool:
        """Is the plot ``plot_stem`` (file name without ``.png``) one this claim is about?"""
        return plot_stem == self.figure or plot_stem.startswith(self.figure)


def _err(msg: str, key: str):
    from .spec import StudyError

    return StudyError(msg, key=key)


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_claims(rows, x_axis: str | None) -> list[Claim]:
    """Check the ``[[claims]]`` tables of a study (``x_axis``: the x axis of its plots)."""
    if not isinstance(rows, list):
        raise _err("`claims` must be an array of tables: `[[claims]]`", "claims")
    out = []
    for i, r in enumerate(rows):
        where = f"claims[{i}]"
        if not isinstance(r, Mapping):
            raise _err(f"`{where}` must be a table, got {r!r}", where)
        for k in r:
            if k not in CLAIM_KEYS:
                raise _err(f"unknown key `{k}` in `{where}`{suggest(k, CLAIM_KEYS)}; allowed: "
                           f"{sorted(CLAIM_KEYS)}", f"{where}.{k}")
        for k in ("figure", "seed"):
            if not isinstance(r.get(k), str) or not r.get(k):
                raise _err(f"`{where}.{k}` is required: a non-empty string", f"{where}.{k}")
        q, trend = r.get("quantity"), r.get("trend")
        if (q is None) != (trend is None):
            raise _err(f"`{where}`: `quantity` and `trend` go together (a claim the aggregates "
                       "test names both; a claim shown only names neither)", where)
        if q is not None and (not isinstance(q, str) or not q):
            raise _err(f"`{where}.quantity` = {q!r} must be a column of the study table, "
                       "e.g. \"b_g\" or \"pantograph1.std\"", f"{where}.quantity")
        if trend is not None and trend not in TRENDS:
            raise _err(f"`{where}.trend` = {trend!r} must be one of {TRENDS}"
                       f"{suggest(str(trend), TRENDS)}", f"{where}.trend")
        if trend is not None and x_axis is None:
            raise _err(f"`{where}.trend`: the study has no x axis of numbers to test a trend "
                       "along", f"{where}.trend")
        at = r.get("at")
        if trend in ("minimum", "maximum") and not _num(at):
            raise _err(f"`{where}.at` = {at!r}: a {trend} claim needs the x value where the seed "
                       "puts it (a number)", f"{where}.at")
        if at is not None and trend not in ("minimum", "maximum"):
            raise _err(f"`{where}.at` is only for `trend = \"minimum\"` or `\"maximum\"`",
                       f"{where}.at")
        tol = r.get("tolerance")
        if trend == "flat" and (not _num(tol) or tol <= 0):
            raise _err(f"`{where}.tolerance` = {tol!r}: a flat claim needs a relative tolerance "
                       "> 0 (e.g. 0.02 for 2 %)", f"{where}.tolerance")
        if tol is not None and trend != "flat":
            raise _err(f"`{where}.tolerance` is only for `trend = \"flat\"`", f"{where}.tolerance")
        xr = r.get("x_range")
        if xr is not None and not (isinstance(xr, list) and len(xr) == 2 and all(map(_num, xr))
                                   and xr[0] < xr[1]):
            raise _err(f"`{where}.x_range` = {xr!r} must be [low, high] with low < high",
                       f"{where}.x_range")
        note = r.get("note", "")
        if not isinstance(note, str):
            raise _err(f"`{where}.note` must be a string", f"{where}.note")
        out.append(Claim(figure=r["figure"], seed=r["seed"], quantity=q, trend=trend,
                         at=float(at) if at is not None else None,
                         x_range=tuple(map(float, xr)) if xr else None,
                         tolerance=float(tol) if tol is not None else None, note=note))
    return out


@dataclasses.dataclass(frozen=True)
class Verdict:
    verdict: str        # "agrees" | "disagrees" | "not checked"
    evidence: str
    #: a trend that holds only within the 95 % confidence intervals (some step smaller)
    within_ci: bool = False


def _fmt(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}g}"


def _series_verdict(claim: Claim, x_name: str, xs: Sequence[float], means: Sequence[float],
                    cis: Sequence[float]) -> tuple[bool | None, str, bool]:
    """(holds, evidence, within the CIs) of one series; holds None when it cannot be tested."""
    pts = [(x, m, h) for x, m, h in zip(xs, means, cis) if math.isfinite(m)]
    if claim.x_range:
        lo, hi = claim.x_range
        pts = [p for p in pts if lo <= p[0] <= hi]
    pts.sort()
    values = " → ".join(f"{_fmt(m)}" + (f" ± {_fmt(h, 2)}" if math.isfinite(h) else "")
                        + f" ({x_name} = {_fmt(x, 6)})" for x, m, h in pts)
    if len(pts) < 2:
        return None, f"fewer than two x values to compare ({values or 'none'})", False
    m = [p[1] for p in pts]
    steps = list(zip(pts, pts[1:]))
    wide = [abs(b[1] - a[1]) <= math.hypot(a[2], b[2]) for a, b in steps
            if math.isfinite(a[2]) and math.isfinite(b[2])]
    ci_text = ("" if not wide else "; some step within the 95 % CIs" if any(wide)
               else "; every step larger than the 95 % CIs")
    if claim.trend == "increasing":
        ok = all(b[1] > a[1] for a, b in steps)
    elif claim.trend == "decreasing":
        ok = all(b[1] < a[1] for a, b in steps)
    elif claim.trend == "flat":
        ref = m[0]
        dev = max(abs(v - ref) for v in m) / abs(ref) if ref else math.inf
        return dev <= claim.tolerance, (f"{values}: largest change {dev * 100:.2g} % of the first "
                                        f"(tolerance {claim.tolerance * 100:g} %)"), False
    else:
        xs_in = [p[0] for p in pts]
        if not any(math.isclose(x, claim.at, rel_tol=1e-12, abs_tol=1e-12) for x in xs_in):
            return None, f"{x_name} = {_fmt(claim.at, 6)} was not run ({values})", False
        pick = min if claim.trend == "minimum" else max
        best = pick(pts, key=lambda p: p[1])
        ok = math.isclose(best[0], claim.at, rel_tol=1e-12, abs_tol=1e-12)
        return ok, f"{values}: the {claim.trend} is at {x_name} = {_fmt(best[0], 6)}", False
    return ok, values + ci_text, any(wide)


def judge(claim: Claim, aggregates, x_axis: str, series_axes: Sequence[str]) -> Verdict:
    """Our verdict on ``claim`` from the study's aggregates (a DataFrame, one row per point)."""
    if claim.quantity is None:
        return Verdict("not checked", "a claim to read from the figure (no quantity to test)")
    col = f"{claim.quantity}.mean"
    if aggregates is None or col not in getattr(aggregates, "columns", ()):
        return Verdict("not checked", f"the study table has no quantity `{claim.quantity}` "
                                      "(no completed case recorded it)")
    groups = ([("", aggregates)] if not series_axes
              else list(aggregates.groupby(list(series_axes), sort=False)))
    verdicts, lines, within = [], [], False
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{a} = {_fmt(v) if _num(v) else v}" for a, v in zip(series_axes, key))
        ci = g[f"{claim.quantity}.ci95"] if f"{claim.quantity}.ci95" in g else [math.nan] * len(g)
        holds, text, wide = _series_verdict(claim, x_axis, [float(v) for v in g[x_axis]],
                                            [float(v) for v in g[col]], [float(v) for v in ci])
        verdicts.append(holds)
        within = within or (holds is True and wide)
        lines.append((f"{label}: " if label else "") + text)
    evidence = f"{claim.quantity}, mean over seeds ± 95 % CI: " + "; ".join(lines)
    if any(v is False for v in verdicts):
        return Verdict("disagrees", evidence)
    if verdicts and all(v is True for v in verdicts):
        return Verdict("agrees", evidence, within)
    if any(v is True for v in verdicts):
        return Verdict("agrees", evidence + " (not every series could be tested)", within)
    return Verdict("not checked", evidence)
