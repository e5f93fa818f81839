"""Parameters of the pantograph model: one frozen dataclass, validated on construction, and
:func:`resolve` that fills in the preset's values.

Sentinel: ``None`` means "use the preset's value" — for `static_force`, `aero_c0..2`, and for
the whole `mass` / `stiffness` / `damping` tuple or any single entry of it
(``mass=(None, 8.0, None)`` overrides only the second mass). NaN is never a sentinel: a NaN
anywhere is a :class:`ParameterError`. (An FMI slave that uses NaN as the start value of an
unset Real maps it to ``None`` before building the dataclass.)

Unused entries: a 2-mass preset uses entries 1–2; entry 3 must stay ``None`` (setting it is an
error, so a value is never silently ignored).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields
from typing import Optional

from . import ranges
from .errors import ParameterError
from .presets import PRESETS, Preset

Triple = Optional[tuple]


def _meta(unit: str, description: str) -> dict:
    return {"unit": unit, "description": description}


@dataclass(frozen=True)
class PantographParams:
    """Parameters of one pantograph (SI units; see the README for the numbering)."""

    model: str = field(default="dsa380", metadata=_meta(
        "", "Pantograph model: one of en50318-2002, dsa380, benchmark-2015, dsa380-multibody"))
    speed: float = field(default=300.0 / 3.6, metadata=_meta(
        "m/s", "Train speed (along +X); also the speed of the aerodynamic uplift law"))
    x0: float = field(default=0.0, metadata=_meta(
        "m", "Position of the pantograph along the track at t = 0"))
    static_force: Optional[float] = field(default=None, metadata=_meta(
        "N", "Static uplift force on the lowest mass (frame); None: preset value"))
    aero_c0: Optional[float] = field(default=None, metadata=_meta(
        "N", "Aerodynamic uplift F = c0 + c1·v + c2·v², constant term; None: preset value"))
    aero_c1: Optional[float] = field(default=None, metadata=_meta(
        "N.s/m", "Aerodynamic uplift, linear coefficient (v in m/s); None: preset value"))
    aero_c2: Optional[float] = field(default=None, metadata=_meta(
        "N.s2/m2", "Aerodynamic uplift, quadratic coefficient (v in m/s); None: preset value"))
    contact_stiffness: float = field(default=50_000.0, metadata=_meta(
        "N/m", "Penalty contact stiffness between head and contact wire"))
    contact_damping: float = field(default=0.0, metadata=_meta(
        "N.s/m", "Contact damping (the contact force is clipped at 0, never negative)"))
    time_step: float = field(default=5e-4, metadata=_meta(
        "s", "Fixed internal step (RK4); the communication step must be an integer multiple"))
    mass: Triple = field(default=None, metadata=_meta(
        "kg", "Masses, index 1 = head ... lowest = frame; None (or a None entry): preset"))
    stiffness: Triple = field(default=None, metadata=_meta(
        "N/m", "Spring i joins mass i to mass i+1, the last one the frame to the roof"))
    damping: Triple = field(default=None, metadata=_meta(
        "N.s/m", "Damper i parallel to spring i"))

    def __post_init__(self) -> None:
        preset = preset_for(self.model)
        _finite("speed", self.speed, "m/s")
        if self.speed < 0.0:
            raise ParameterError(f"`speed` = {self.speed!r} m/s must be >= 0")
        _finite("x0", self.x0, "m")
        for name in ("static_force", "aero_c0", "aero_c1", "aero_c2"):
            value = getattr(self, name)
            if value is not None:
                _finite(name, value, self.unit(name))
        _finite("contact_stiffness", self.contact_stiffness, "N/m")
        if self.contact_stiffness <= 0.0:
            raise ParameterError(
                f"`contact_stiffness` = {self.contact_stiffness!r} N/m must be > 0")
        _finite("contact_damping", self.contact_damping, "N.s/m")
        if self.contact_damping < 0.0:
            raise ParameterError(
                f"`contact_damping` = {self.contact_damping!r} N.s/m must be >= 0")
        _finite("time_step", self.time_step, "s")
        if self.time_step <= 0.0:
            raise ParameterError(f"`time_step` = {self.time_step!r} s must be > 0")
        for name, strict in (("mass", True), ("stiffness", False), ("damping", False)):
            object.__setattr__(self, name, _check_triple(name, getattr(self, name), strict,
                                                         preset))
        ranges.check_params(self)

    @classmethod
    def unit(cls, name: str) -> str:
        """[str] unit of field `name` from its metadata."""
        return _FIELDS[name].metadata["unit"]

    @classmethod
    def description(cls, name: str) -> str:
        """[str] description of field `name` from its metadata."""
        return _FIELDS[name].metadata["description"]


_FIELDS = {f.name: f for f in fields(PantographParams)}


def preset_for(model: str) -> Preset:
    """The :class:`Preset` registered under `model`, or a ParameterError with suggestions."""
    try:
        return PRESETS[model]
    except (KeyError, TypeError):
        names = sorted(PRESETS)
        close = difflib.get_close_matches(str(model), names, n=2, cutoff=0.4)
        hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
        raise ParameterError(
            f"`model` must be one of {', '.join(repr(n) for n in names)}; got {model!r}{hint}"
        ) from None


def _finite(name: str, value, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"`{name}` = {value!r} must be a real number [{unit}]")
    if not math.isfinite(value):
        raise ParameterError(f"`{name}` = {value!r} {unit} must be finite")


def _check_triple(name: str, value, strict: bool, preset: Preset):
    if value is None:
        return None
    try:
        entries = tuple(value)
    except TypeError:
        raise ParameterError(
            f"`{name}` = {value!r} must be None or a sequence of 3 entries (float or None)"
        ) from None
    if len(entries) != 3:
        raise ParameterError(
            f"`{name}` must have 3 entries (index 1 = head); got {len(entries)}: {entries!r}")
    unit = PantographParams.unit(name)
    rule = "> 0" if strict else ">= 0"
    for i, v in enumerate(entries, start=1):
        label = f"{name}[{i}]"
        if v is None:
            continue
        if i > preset.n_masses:
            raise ParameterError(
                f"`{label}` = {v!r} {unit} is not used by the {preset.n_masses}-mass model "
                f"{preset.name!r}; leave it unset (None)")
        _finite(label, v, unit)
        if (v <= 0.0) if strict else (v < 0.0):
            raise ParameterError(f"`{label}` = {v!r} {unit} must be {rule}")
    return tuple(None if v is None else float(v) for v in entries)


@dataclass(frozen=True)
class ResolvedPantograph:
    """Concrete values of one pantograph, every sentinel replaced by the preset's value.

    The tuples have `n_masses` entries (2 or 3), index 0 ↔ FMI index 1 (head).
    For the multibody model, entry 3 is the frame's equivalent mass/stiffness/damping at the
    head apex at the design working height (see :mod:`ocsim_pantograph.multibody`).
    """

    model: str
    kind: str
    mass: tuple
    stiffness: tuple
    damping: tuple
    static_force: float
    aero_c0: float
    aero_c1: float
    aero_c2: float
    speed: float
    x0: float
    contact_stiffness: float
    contact_damping: float
    time_step: float

    @property
    def n_masses(self) -> int:
        return len(self.mass)

    @property
    def aero_force(self) -> float:
        """[N] aerodynamic uplift c0 + c1·v + c2·v² at `speed`."""
        v = self.speed
        return self.aero_c0 + self.aero_c1 * v + self.aero_c2 * v * v

    @property
    def uplift_force(self) -> float:
        """[N] static + aerodynamic force: the contact force in static equilibrium."""
        return self.static_force + self.aero_force


def resolve(params: PantographParams) -> ResolvedPantograph:
    """Replace every ``None`` of `params` by the preset's value and check the combination.

    Raises ParameterError if the static plus aerodynamic force is not > 0 (the head could not
    be held against the wire).
    """
    preset = preset_for(params.model)

    def pick(name):
        value = getattr(params, name)
        return float(getattr(preset, name)) if value is None else float(value)

    def pick_triple(name):
        given = getattr(params, name) or (None,) * 3
        base = getattr(preset, name)
        return tuple(float(base[i]) if given[i] is None else given[i]
                     for i in range(preset.n_masses))

    resolved = ResolvedPantograph(
        model=preset.name, kind=preset.kind,
        mass=pick_triple("mass"), stiffness=pick_triple("stiffness"),
        damping=pick_triple("damping"),
        static_force=pick("static_force"), aero_c0=pick("aero_c0"), aero_c1=pick("aero_c1"),
        aero_c2=pick("aero_c2"), speed=float(params.speed), x0=float(params.x0),
        contact_stiffness=float(params.contact_stiffness),
        contact_damping=float(params.contact_damping), time_step=float(params.time_step),
    )
    if not resolved.uplift_force > 0.0:
        raise ParameterError(
            f"`static_force` + aerodynamic uplift = {resolved.static_force!r} + "
            f"{resolved.aero_force!r} N at `speed` = {resolved.speed!r} m/s must be > 0 "
            "to hold the head against the wire")
    return resolved
