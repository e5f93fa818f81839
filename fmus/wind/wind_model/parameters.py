"""Parameters of the wind field: one source of truth for the model, the FMU and the docs.

Each field carries ``metadata = {"unit": ..., "description": ...}``; the FMU slave registers
its FMI parameters from these fields, so names, units, defaults and checks cannot drift.
Defaults are the seed's case (Song et al. 2018, §3.1 and §4.1): 10 spans of 50 m, 5 points
per span on each wire (102 points), U = 20 m/s, gamma = 80 deg, alpha0 = 20 deg.
Values the seed does not give are our choices, marked "choice" in the description.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields

import numpy as np

from . import ranges
from .errors import ParameterError
from .spectra import SPECTRA
from .interpolation import SAMPLE_TARGETS


def _f(default, unit, description):
    return field(default=default, metadata={"unit": unit, "description": description})


@dataclass(frozen=True)
class WindBuild:
    """Build-time counts: they fix the number of FMI variables."""

    spans: int = field(default=10, metadata={"unit": "1", "description": "Number of spans"})
    wind_points_per_span: int = field(
        default=5, metadata={"unit": "1", "description": "Wind points per span on each wire"})

    def __post_init__(self):
        for name in ("spans", "wind_points_per_span"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ParameterError(f"`{name}` must be an integer >= 1, got {value!r}")
        ranges.check_build(self)

    @property
    def points_per_wire(self) -> int:
        """W = S*P + 1 points on each wire."""
        return self.spans * self.wind_points_per_span + 1

    @property
    def n_points(self) -> int:
        """N = 2W wind points (1..W contact wire, W+1..2W messenger)."""
        return 2 * self.points_per_wire


@dataclass(frozen=True)
class WindParams:
    """Runtime parameters of the stochastic wind field (SI units, angles in degrees)."""

    mean_speed: float = _f(20.0, "m/s", "Mean wind speed at reference_height (seed §4.1)")
    reference_height: float = _f(
        5.3, "m", "Height at which mean_speed is given (choice: the contact-wire height)")
    roughness_length: float = _f(
        0.05, "m", "Terrain roughness length z0 of the log-law profile (choice: open terrain)")
    deflection_angle: float = _f(
        80.0, "deg", "Wind deflection angle gamma between the mean wind and the track X axis")
    attack_angle: float = _f(
        20.0, "deg", "Initial attack angle alpha0 of the mean wind in the wire cross-section")
    coherence_cx: float = _f(16.0, "1", "Davenport decay coefficient for separation along X")
    coherence_cy: float = _f(6.0, "1", "Davenport decay coefficient for separation along Y")
    coherence_cz: float = _f(10.0, "1", "Davenport decay coefficient for separation along Z")
    spectrum_along: str = _f("kaimal", "1", "Spectrum of the along-wind component")
    spectrum_cross: str = _f("tieleman", "1", "Spectrum of the cross-wind component")
    spectrum_vertical: str = _f("panofsky", "1", "Spectrum of the vertical-wind component")
    method: str = _f(
        "ar", "1", "Generator: 'ar' (seed eqs. 1-6, AR(ar_order)) or 'spectral' "
        "(spectral representation, Shinozuka-Deodatis, `harmonics` harmonics)")
    ar_order: int = _f(4, "1", "Order p of the multivariate autoregressive model (seed: 4)")
    harmonics: int = _f(
        4096, "1", "Harmonics of the spectral method between 0 and 1/(2 sample_interval) "
        "(choice: 1.22 mHz apart at the default sample_interval)")
    sample_interval: float = _f(0.1, "s", "Time between wind samples of the AR model")
    sample_target: str = _f(
        "received", "1", "Spectrum the samples carry below Nyquist: 'received' (the target "
        "divided by the linear interpolation's transfer sinc^4(f sample_interval), so the "
        "interpolated wind has the target), 'band-limited' (the target), 'aliased' (the "
        "continuous process sampled, the seed's AR fit; ar only)")
    max_frequency: float = _f(
        2.0, "Hz", "Highest frequency the field must resolve (Nyquist >= this)")
    turbulence: bool = _f(True, "1", "Add the stochastic fluctuation to the mean wind")
    seed: int = _f(1, "1", "Seed of the random generator")
    span_length: float = _f(50.0, "m", "Span length (seed Table 1)")
    contact_wire_height: float = _f(
        5.3, "m", "Contact-wire height above rail (choice: usual Chinese HSR value)")
    encumbrance: float = _f(1.6, "m", "System height, messenger above contact wire (seed Table 1)")
    stagger: float = _f(0.3, "m", "Contact-wire stagger, +/- at alternate supports (seed Table 1)")
    messenger_stagger_share: float = _f(
        1.0, "1", "Messenger offset at the supports as a share of stagger: 1 staggered with the "
        "contact wire, 0 on the track centre line")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("float", float):
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ParameterError(f"`{f.name}` must be a number, got {value!r}")
                if not math.isfinite(value):
                    raise ParameterError(f"`{f.name}` must be finite, got {value!r}")

        def rule(ok, name, text):
            if not ok:
                unit = _unit(name)
                raise ParameterError(
                    f"`{name}` {text}, got {getattr(self, name)!r}{' ' + unit if unit != '1' else ''}")

        rule(self.mean_speed > 0, "mean_speed", "must be > 0")
        rule(self.roughness_length > 0, "roughness_length", "must be > 0")
        rule(self.reference_height > self.roughness_length, "reference_height",
             f"must be above `roughness_length` = {self.roughness_length} m")
        rule(self.contact_wire_height > self.roughness_length, "contact_wire_height",
             f"must be above `roughness_length` = {self.roughness_length} m")
        rule(self.encumbrance > 0, "encumbrance", "must be > 0")
        rule(0.0 <= self.deflection_angle <= 180.0, "deflection_angle", "must be in [0, 180]")
        rule(-90.0 < self.attack_angle < 90.0, "attack_angle", "must be in (-90, 90)")
        for name in ("coherence_cx", "coherence_cy", "coherence_cz"):
            rule(getattr(self, name) >= 0, name, "must be >= 0")
        rule(self.span_length > 0, "span_length", "must be > 0")
        rule(abs(self.stagger) < self.span_length / 2, "stagger",
             "must be smaller in magnitude than half the `span_length`")
        rule(isinstance(self.ar_order, int) and not isinstance(self.ar_order, bool)
             and self.ar_order >= 1, "ar_order", "must be an integer >= 1")
        rule(isinstance(self.harmonics, int) and not isinstance(self.harmonics, bool)
             and self.harmonics >= 1, "harmonics", "must be an integer >= 1")
        def choice(name, choices, listed):
            value = getattr(self, name)
            if value not in choices:
                close = difflib.get_close_matches(str(value), list(choices), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ParameterError(
                    f"`{name}` must be one of {listed}, got {value!r}{hint}")

        choice("method", METHODS, list(METHODS))
        choice("sample_target", SAMPLE_TARGETS, list(SAMPLE_TARGETS))
        if self.method == "spectral" and self.sample_target == "aliased":
            raise ParameterError("`sample_target` = 'aliased' is for `method` = 'ar' only (the "
                                 "spectral method generates below Nyquist): use 'received' or "
                                 "'band-limited'")
        rule(isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
             "seed", "must be an integer >= 0")
        rule(self.max_frequency > 0, "max_frequency", "must be > 0")
        rule(self.sample_interval > 0, "sample_interval", "must be > 0")
        nyquist = 0.5 / self.sample_interval
        rule(nyquist >= self.max_frequency, "sample_interval",
             f"must resolve the spectra up to `max_frequency` = {self.max_frequency} Hz "
             f"(Nyquist 1/(2*sample_interval) = {nyquist:.4g} Hz is lower)")
        for name in ("spectrum_along", "spectrum_cross", "spectrum_vertical"):
            choice(name, SPECTRA, sorted(SPECTRA))
        ranges.check_params(self)

    @property
    def friction_velocity(self) -> float:
        """[m/s] u* = kappa * U_ref / ln(z_ref / z0), kappa = 0.4 (log law)."""
        return KARMAN * self.mean_speed / math.log(self.reference_height / self.roughness_length)

    def mean_speed_at(self, z):
        """[m/s] log-law mean speed U(z) = u*/kappa * ln(z / z0)."""
        return self.friction_velocity / KARMAN * np.log(np.asarray(z, dtype=float) / self.roughness_length)


KARMAN = 0.4

#: wind generators: the seed's multivariate AR model, the spectral representation
METHODS = ("ar", "spectral")


def _unit(name: str) -> str:
    for f in fields(WindParams):
        if f.name == name:
            return f.metadata["unit"]
    return "1"
