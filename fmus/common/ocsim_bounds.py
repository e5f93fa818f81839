"""Allowed ranges of model parameters and inputs, and size estimates before allocation.

Generic part only; each model package holds its own tables (``<package>/ranges.py``: name ->
:class:`Range`) and ships this file inside the package as ``<package>/bounds.py`` (a link to
this file in the source tree; the FMU build copies its content), so the three FMUs never share
a module name (FMI-NOTES.md point 1) and the models stay free of FMI.

Rules (issue 12):

- a number outside its range is refused at once, naming the variable, the value, the unit,
  the allowed range and the reason of the bound: "`mean_speed` = 5000.0 m/s is outside the
  allowed range (0, 70] m/s: ...";
- a table tolerates fields it does not list (other parameters keep their own checks), and
  values that are not finite real numbers are left to the existing type/finiteness checks;
- an allocation that grows with the parameters is estimated first and refused with the
  estimate and the limit (:func:`check_size`), never grown until the host runs out of memory;
- a time that must be a whole multiple of a step is one within one relative tolerance
  (:func:`whole_multiple`), the same in the catenary and pantograph models and in the master
  (which loads this file).
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

#: choice: a model may take at most this fraction of the machine's physical memory (the
#: master, the other FMUs and the operating system need the rest)
MEMORY_FRACTION = 0.5
#: choice: the memory assumed where the operating system does not tell (8 GiB)
FALLBACK_MEMORY = 8 * 2 ** 30


@dataclass(frozen=True)
class Range:
    """Allowed interval of one number: [low, high], ends open where stated."""

    low: float
    high: float
    reason: str
    low_open: bool = False
    high_open: bool = False

    def contains(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def text(self) -> str:
        """The interval in the usual notation: ``(0, 70]``."""
        return (f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                f"{')' if self.high_open else ']'}")


#: the line's geometry (``LINE_PARAMETERS`` of the scenario) and the wind-point layout
#: counts, carried by the wind field and the catenary alike: one table, so they agree
LINE_RANGES = {
    "span_length": Range(20.0, 100.0, "choice: seed Table 5 studies 40-60 m, EN 50318 60 m; "
                         "20-100 m covers short tramway spans to the longest high-speed ones"),
    "contact_wire_height": Range(3.0, 8.0, "choice: TSI ENE nominal contact-wire heights are "
                                 "5.0-5.75 m (tunnels and tramways lower); 3-8 m brackets "
                                 "every line"),
    "encumbrance": Range(0.2, 5.0, "choice: seed 1.6 m, EN 50318 1.2 m; 0.2-5 m brackets "
                         "every system height"),
    "stagger": Range(-1.0, 1.0, "choice: a pantograph head is 1.6-1.95 m wide, so a wire "
                     "beyond +-1 m would leave it (seed 0.3 m, EN 50318 0.2 m)"),
    "messenger_stagger_share": Range(0.0, 1.0, "the messenger's offset at the supports over "
                                     "`stagger`: 1 staggered with the contact wire (vertical "
                                     "droppers), 0 on the track centre line (droppers inclined "
                                     "in plan); between, partly staggered"),
}
LAYOUT_RANGES = {
    "spans": Range(1, 200, "choice: 200 spans (10-12 km) is 8x a tensioning section "
                   "(~1.5 km)"),
    "wind_points_per_span": Range(1, 50, "choice: the seed uses 5 (10 m apart); 50 puts "
                                  "points 1 m apart on a 50 m span"),
}
#: every build count of the FMUs (the catenary takes them all): ``ocsim build`` and a
#: scenario's ``[fmus.*.counts]`` are checked against this table before anything is built
#: (``orchestrator/line/build.py`` reads this file), the models again when used directly
COUNT_RANGES = {
    **LAYOUT_RANGES,
    "droppers_per_span": Range(1, 30, "choice: seed 5, EN 50318 and benchmark 9; 30 puts "
                               "droppers 2 m apart on a 60 m span"),
    "pantographs": Range(0, 8, "choice: trains run with 1-2 raised pantographs (TSI ENE), "
                         "8 is 4 double units"),
}


#: relative tolerance of "a whole multiple" (a communication step of a model's internal step;
#: the master's stop time, output interval and step multiples of its communication step):
#: times are decimals (0.00025 s, 4.6 s) that a binary float holds to ~1e-16 relative, so their
#: ratio misses its integer by a few ulp; 1e-9 accepts that rounding and refuses any real
#: mismatch, which is at least 1/n relative for n steps (n below 1e9)
WHOLE_MULTIPLE_RTOL = 1e-9


def whole_multiple(ratio: float) -> int | None:
    """The whole number n >= 1 that ``ratio`` (a time over a step) is, within
    :data:`WHOLE_MULTIPLE_RTOL` relative; ``None`` when it is none (not finite, below 1/2 or
    off its integer). The one rule of the models and the master: each caller raises its own
    error, naming the variable, its value and this rule."""
    if not math.isfinite(ratio):
        return None
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > WHOLE_MULTIPLE_RTOL * ratio:
        return None
    return n


def _is_real(value) -> bool:
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):
        return False


def refuse(name: str, value, unit: str, rng: Range, error) -> None:
    """Raise ``error`` naming the variable, value, unit, range and reason if out of range."""
    if _is_real(value) and not rng.contains(float(value)):
        u = f" {unit}" if unit and unit != "1" else ""
        raise error(f"`{name}` = {value!r}{u} is outside the allowed range {rng.text()}{u}: "
                    f"{rng.reason}")


def check_ranges(obj, table: dict, error) -> None:
    """Check every field of the dataclass instance ``obj`` that ``table`` lists; tuple fields
    entry by entry (``name[i]``, 1-based), ``None`` entries skipped (a preset's value)."""
    for f in dataclasses.fields(obj):
        rng = table.get(f.name)
        if rng is None:
            continue
        unit = f.metadata.get("unit", "")
        value = getattr(obj, f.name)
        if isinstance(value, (tuple, list)):
            for i, v in enumerate(value, start=1):
                refuse(f"{f.name}[{i}]", v, unit, rng, error)
        else:
            refuse(f.name, value, unit, rng, error)


def physical_memory() -> int:
    """[B] physical memory of this machine (``FALLBACK_MEMORY`` where unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return FALLBACK_MEMORY


def memory_limit() -> int:
    """[B] the most a model may allocate: ``MEMORY_FRACTION`` of the physical memory."""
    return int(MEMORY_FRACTION * physical_memory())


def gib(n_bytes: float) -> str:
    return f"{n_bytes / 2 ** 30:.3g} GiB"


def check_size(what: str, estimate: float, detail: str, advice: str, error,
               limit: float | None = None) -> None:
    """Refuse an allocation of about ``estimate`` bytes above ``limit`` (default
    :func:`memory_limit`) before it is made, with the estimate, how it was made and the
    limit."""
    limit = memory_limit() if limit is None else limit
    if estimate > limit:
        raise error(
            f"{what} would need about {gib(estimate)} of memory ({detail}), more than the "
            f"limit of {gib(limit)} (choice: {MEMORY_FRACTION:g} of this machine's "
            f"{gib(physical_memory())}); {advice}")
